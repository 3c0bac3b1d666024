"""VROOM (Coupey et al.) through `pyvroom`, on our instance.

The battery limit is VROOM's per-vehicle `max_distance`: every vehicle flies one trip from
the base and back, at most R. Legs are centimetres rounded up and R centimetres rounded
down (`integer_metric`; millimetres overflow VROOM's cost bound from n = 200), the same
matrix for durations (hence costs) and distances. The fleet is twice the Clarke-Wright
trip count plus 5, as the OR-Tools adapter offers: enough for any good route, and VROOM's
constructions slow down with the fleet (n vehicles take seconds at n = 1000).
Exploration level 5 (VROOM's default) on one thread, with the time left as its `timeout`:
VROOM builds its start solutions before it checks the timeout, so short budgets overrun,
and the harness reports it. Jobs VROOM leaves unassigned make the call unsolved.
"""

from __future__ import annotations

import datetime
import time

import vroom

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import ordered_route, trips_to_route
from service.solvers.errors import SolverTimeout
from service.solvers.integer_metric import leg_matrix, range_units
from service.solvers.ortools_adapter import fleet_size

UNIT_M = 0.01  # centimetres
EXPLORATION_LEVEL = 5  # VROOM's default
MIN_TIMEOUT_MS = 1.0


def run_vroom(instance: Instance, time_limit_ms: float, seed: int = 0) -> list[list[int]] | None:
    """VROOM's trips within the time limit (from the call), or None when it left points out.

    VROOM is deterministic for a given input and timeout; `seed` is accepted for a uniform
    interface."""
    start = time.perf_counter()
    if instance.hover_s is not None or instance.start is not None:
        raise ValueError("the VROOM adapter models plain instances (no task hovers, no start state)")
    n = instance.n_points
    legs = leg_matrix(instance, UNIT_M)
    problem = vroom.Input()
    problem.set_durations_matrix("car", legs)
    problem.set_distances_matrix("car", legs)
    limit = range_units(instance, UNIT_M)
    problem.add_vehicle(
        [vroom.Vehicle(k, start=0, end=0, max_distance=limit) for k in range(fleet_size(instance))]
    )
    problem.add_job([vroom.Job(i, location=i) for i in range(1, n + 1)])
    left_ms = max(MIN_TIMEOUT_MS, time_limit_ms - 1000.0 * (time.perf_counter() - start))
    solution = problem.solve(
        exploration_level=EXPLORATION_LEVEL,
        nb_threads=1,
        timeout=datetime.timedelta(milliseconds=left_ms),
    )
    steps = solution.routes
    jobs = steps[steps["type"] == "job"]
    trips = [[int(i) for i in group["id"]] for _, group in jobs.groupby("vehicle_id", sort=False)]
    if sum(map(len, trips)) != n or route_problems(instance, trips_to_route(trips)):
        return None
    return trips


def solve(instance: Instance, time_limit_ms: float, seed: int = 0) -> list[int]:
    """VROOM's route within `time_limit_ms`, ordered for mission time; SolverTimeout when none."""
    trips = run_vroom(instance, time_limit_ms, seed)
    if trips is None:
        raise SolverTimeout("vroom", time_limit_ms, instance.n_points)
    return ordered_route(instance, trips_to_route(trips))
