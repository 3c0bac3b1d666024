"""Benchmarks: the policy against classical solvers on seeded instances, and service load.

`uav-route bench` (benchmarks.cli), `python benchmarks/load.py` (HTTP load), results
and plots in benchmarks/results/, write-up in BENCHMARKS.md.
"""
