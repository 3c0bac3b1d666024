"""Peer solvers for the benchmarks only (never the serving path): HGS-CVRP, VROOM and ALNS.

Each adapter models the per-trip battery limit as the PyVRP and OR-Tools adapters do: one
vehicle per trip, every vehicle's route bounded by the safe range R
(`instance.max_trip_distance_m`), total distance the objective. Its trips then go through
our orientation and ordering (`service.core.trips.order_trips`) and, in the harness, the
core evaluator. Each takes a time limit that includes building its model and returns a
route, or raises `SolverTimeout` when it has no feasible route (the harness counts that
as unsolved); wall time is measured around the call by the harness, so an overrun shows.

- `hgs`: HGS-CVRP (Vidal 2022) through `hygese`: a duration limit of R per route, legs in
  millimetres rounded up (given in metres: HGS refuses distances above 1e5), R rounded
  down less 0.1 mm, unit demands under a capacity of n, a fleet of n vehicles. Its time
  limit is CPU time (C `clock()`), so on a loaded machine its wall time runs over.
- `vroom`: VROOM through `pyvroom`: vehicles with `max_distance` R, legs in centimetres
  rounded up and R down (millimetres overflow VROOM's cost bound at n = 200), exploration
  level 5 (VROOM's default), one thread, `timeout` the time left; its constructions run
  before the timeout is checked, so short budgets overrun. Fleet: twice the
  Clarke-Wright trip count plus 5, as the OR-Tools adapter offers.
- `alns`: adaptive large neighbourhood search on the `alns` library (`alns_search`):
  random, worst and string removal; greedy and regret-2 insertion that only inserts where
  the trip stays within R (else opens a trip); roulette-wheel operator selection and
  simulated annealing acceptance; a state class holding the trips.

PSO and ACO (the paper's other baselines) are not here: see benchmarks/notes.md.
"""

from __future__ import annotations

import importlib.util

# family: (module to import, package to install, the adapter's module)
PEERS = {
    "hgs": ("hygese", "hygese", "benchmarks.peers.hgs"),
    "vroom": ("vroom", "pyvroom", "benchmarks.peers.vroom_peer"),
    "alns": ("alns", "alns", "benchmarks.peers.alns_search"),
}
PEER_FAMILIES = tuple(PEERS)


def missing_package(family: str) -> str | None:
    """Why `family` cannot run here (its package is not installed), or None when it can."""
    module, package, _ = PEERS[family]
    if importlib.util.find_spec(module) is None:
        return f"{family}: the package `{package}` is not installed (pip install {package}, or .[bench])"
    return None


def solve_peer(family: str, instance, time_limit_ms: float, seed: int = 0) -> list[int]:
    """The route peer `family` finds within `time_limit_ms`, ordered for mission time."""
    import importlib

    adapter = importlib.import_module(PEERS[family][2])
    return adapter.solve(instance, time_limit_ms=time_limit_ms, seed=seed)
