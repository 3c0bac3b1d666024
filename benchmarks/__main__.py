"""`python -m benchmarks`: the same as `uav-route bench`."""

import sys

from benchmarks.cli import main

sys.exit(main())
