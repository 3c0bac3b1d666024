"""HGS-CVRP (hybrid genetic search, Vidal 2022) through `hygese`, on our instance.

The battery limit is HGS's route duration limit: each vehicle (one per trip, n of them)
may fly at most R. Legs are millimetres rounded up and R millimetres rounded down, less
0.1 mm (HGS accepts a route up to 1e-5 over its limit), passed in metres because HGS
refuses distances above 1e5; demands are 1 under a capacity of n, so only R binds. HGS
runs until its time limit (the time left after building the data; `nbIter`, its
iterations without improvement, is set out of reach). That limit is CPU time, checked
between iterations, so the wall time of a call can exceed the budget on a loaded machine.
"""

from __future__ import annotations

import time

import numpy as np
from hygese import AlgorithmParameters, Solver

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import ordered_route, trips_to_route
from service.solvers.errors import SolverTimeout
from service.solvers.integer_metric import leg_matrix, range_units

MIN_LIMIT_S = 1e-4  # HGS reads 0 as "no time limit"
SLACK_M = 1e-4  # under R: more than HGS's feasibility tolerance (1e-5)
MAX_SCALE = 1e5  # HGS refuses (and crashes on) larger distances


def run_hgs(instance: Instance, time_limit_ms: float, seed: int = 0) -> list[list[int]] | None:
    """HGS's best feasible trips within the time limit (from the call), or None."""
    start = time.perf_counter()
    if instance.hover_s is not None or instance.start is not None:
        raise ValueError("the HGS adapter models plain instances (no task hovers, no start state)")
    n = instance.n_points
    unit = 1.0 if instance.distance_matrix_m.max() <= MAX_SCALE else 1000.0  # metres, or km
    legs = leg_matrix(instance) * (1e-3 / unit)
    coords = instance.coords_m - instance.coords_m.min(axis=0)  # HGS wants x, y >= 0 (sectors only)
    data = {
        "distance_matrix": legs,
        "x_coordinates": coords[:, 0],
        "y_coordinates": coords[:, 1],
        "demands": np.r_[0.0, np.ones(n)],
        "vehicle_capacity": float(n),
        "num_vehicles": n,
        "duration_limit": range_units(instance) * (1e-3 / unit) - SLACK_M / unit,
    }
    left_s = time_limit_ms / 1000.0 - (time.perf_counter() - start)
    params = AlgorithmParameters(timeLimit=max(MIN_LIMIT_S, left_s), nbIter=2**30, seed=int(seed) % 2**31)
    result = Solver(params, verbose=False).solve_cvrp(data)
    trips = [[int(p) for p in route] for route in result.routes if len(route)]
    if sum(map(len, trips)) != n or route_problems(instance, trips_to_route(trips)):
        return None  # no feasible solution in time (HGS then returns its best infeasible one, or none)
    return trips


def solve(instance: Instance, time_limit_ms: float, seed: int = 0) -> list[int]:
    """HGS's route within `time_limit_ms`, ordered for mission time; SolverTimeout when none."""
    trips = run_hgs(instance, time_limit_ms, seed)
    if trips is None:
        raise SolverTimeout("hgs", time_limit_ms, instance.n_points)
    return ordered_route(instance, trips_to_route(trips))
