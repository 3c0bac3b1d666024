"""`uav-route serve` with a stand-in learned planner, for the fault tests (tests/test_faults.py).

    python tests/fault_server.py --port 8123 [other serve flags]

The stand-in spins on the CPU for the whole planner budget it is given, checking
`service.cancellation.cancelled()` between slices as the real decoding loop does, then answers
one trip per point (always feasible). So a request's duration is its `latency_budget_ms`,
whatever the machine, and a cancelled request stops spinning at once.
"""

from __future__ import annotations

import sys
import time
import types
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from service.cancellation import cancelled  # noqa: E402
from service.core.trips import trips_to_route  # noqa: E402


class SpinningPlanner:
    model_info = {"name": "spinning-test-planner", "version": "1", "sha256": None}

    @classmethod
    def load(cls, model_dir, threads=1):
        return cls()

    def warm_up(self) -> None:
        pass

    def plan(self, parsed, request, budget_ms):
        start = time.perf_counter()
        deadline = start + budget_ms / 1000.0
        while time.perf_counter() < deadline and not cancelled():
            sum(i * i for i in range(2000))  # ~0.1 ms of pure-Python work
        n = parsed.instance.n_points
        decoding = {
            "strategy": "greedy",
            "width": 1,
            "compute_ms": (time.perf_counter() - start) * 1000.0,
            "budget_ms": budget_ms,
        }
        return SimpleNamespace(
            route=trips_to_route([[i] for i in range(1, n + 1)]), decoding=decoding, model=self.model_info
        )


def main() -> int:
    module = types.ModuleType("service.inference.planner")
    module.RoutePlanner = SpinningPlanner
    sys.modules["service.inference.planner"] = module
    from service.cli import main as cli_main

    return cli_main(["serve", *sys.argv[1:]])


if __name__ == "__main__":
    sys.exit(main())
