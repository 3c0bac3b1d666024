"""PyVRP from a start state (PROBLEM.md section 6) natively: a second depot where the first trip
goes on from (the start, or the last committed point) and a vehicle of its own from there to
the base with the range left; the other vehicles fly base to base with R. The first vehicle's
fixed cost is minus its way home, so PyVRP's objective is real distance less a constant.
Measured at 1 s: within about +/-1.5 % of "refine the base problem, then attach the first trip"
(`service.solvers.first_trip`), so planning does not call it yet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pyvrp import (
    Activity,
    ActivityType,
    Client,
    Depot,
    Location,
    ProblemData,
    RandomNumberGenerator,
    Route,
    Solution,
    VehicleType,
)
from pyvrp.IteratedLocalSearch import IteratedLocalSearch, IteratedLocalSearchParams
from pyvrp.PenaltyManager import PenaltyManager
from pyvrp.search import LocalSearch, PerturbationManager
from pyvrp.solve import SolveParams

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import order_trips, trips_mission_time_s, trips_to_route
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.integer_metric import distance_units, leg_matrix_of, range_units
from service.solvers.neighbours import nearest_neighbours
from service.solvers.pyvrp_adapter import NUM_NEIGHBOURS, DeadlineAwareSearch, DeadlineStop


@dataclass
class StartProblem:
    """PyVRP data for a start state: depot 0 the base, depot 1 where the first trip goes on from
    (the start, or the last committed point), clients the points not committed.

    Vehicle type 0 is the first trip: one vehicle from depot 1 to the base with the range the
    start's charge leaves after the committed points; type 1 the base trips, range R. Legs are
    d' (hovers included, `integer_metric`) with the origin's hover 0 (the committed points'
    hovers are in `committed_path_m`). An empty route costs PyVRP nothing, but the UAV flies home
    anyway: the first vehicle's fixed cost is minus its straight way home, so that its
    objective is the real distance less that constant."""

    data: ProblemData
    free: list[int]  # client c is point free[c]
    committed: list[int]


def start_problem(instance: Instance) -> StartProblem | None:
    """`StartProblem` of an instance with a start state; None when every point is committed."""
    start = instance.start
    if start is None:
        raise ValueError("the instance has no start state")
    committed = list(start.committed)
    free = [p for p in range(1, instance.n_points + 1) if p not in set(committed)]
    if not free:
        return None
    origin = instance.coords_m[committed[-1]] if committed else start.position_m
    coords = np.vstack([instance.coords_m[:1], origin[None, :], instance.coords_m[free]])
    hover = np.concatenate([[0.0, 0.0], instance.hover_m[free]])
    distances = leg_matrix_of(coords, hover if instance.hover_s is not None else None)
    first_range = distance_units(instance.first_trip_range_m - instance.committed_path_m)
    home = int(distances[1, 0])
    vehicle_types = [
        VehicleType(1, start_depot=1, end_depot=0, max_distance=first_range, fixed_cost=-home, name="first"),
        VehicleType(len(free), max_distance=range_units(instance), name="base"),
    ]
    data = ProblemData(
        [Location(x, y) for x, y in coords.tolist()],
        [Client(location=i) for i in range(2, len(free) + 2)],
        [Depot(location=0), Depot(location=1)],
        vehicle_types,
        [distances],
        [np.zeros_like(distances)],
    )
    return StartProblem(data, free, committed)


def _start_solution(problem: StartProblem, trips) -> Solution:
    """Trips in the start convention (trips[0] from the start, committed points first) as a solution."""
    client = {p: c for c, p in enumerate(problem.free)}
    first = [client[p] for p in trips[0][len(problem.committed) :]] if len(trips) else []
    routes = [Route(problem.data, first, 0)] if first else []
    routes += [Route(problem.data, [client[p] for p in t], 1) for t in trips[1:] if len(t)]
    return Solution(problem.data, routes)


def _start_trips(problem: StartProblem, solution: Solution) -> list[list[int]]:
    """A solution as trips in the start convention."""
    first: list[int] = []
    rest = []
    for route in solution.routes():
        points = [problem.free[a.idx] for a in route if a.is_client()]
        if route.vehicle_type() == 0:
            first = points
        elif points:
            rest.append(points)
    return [problem.committed + first, *rest]


def pyvrp_trips_from_start(
    instance: Instance,
    deadline: float,
    seed: int = 0,
    initial_trips=None,
    patience_s: float | None = None,
    num_neighbours: int = NUM_NEIGHBOURS,
) -> list[list[int]] | None:
    """PyVRP's best trips from the instance's start state until `deadline` (time.perf_counter()),
    in the start convention of `service.core.trips` (trips[0]: the committed points and the rest
    of the first trip), ordered by `order_trips`; never worse in mission time than
    `initial_trips` (same convention; default: Clarke-Wright on the free points with the first
    trip attached, `service.solvers.first_trip`). None when nothing feasible was found.
    """
    from service.solvers.first_trip import attach_first_trip, base_problem

    problem = start_problem(instance)
    if problem is None:
        return [list(instance.start.committed)]
    if initial_trips is None:
        base = base_problem(instance)
        initial_trips = attach_first_trip(instance, base.to_original(clarke_wright_trips(base.instance)))
    initial_trips = [list(map(int, t)) for t in initial_trips]
    data = problem.data
    rng = RandomNumberGenerator(seed=seed)
    params = SolveParams()
    near = nearest_neighbours(instance.coords_m[problem.free], num_neighbours)
    acts = [Activity(ActivityType.CLIENT, c) for c in range(len(problem.free))]
    neighbours = {acts[c]: [acts[j] for j in row] for c, row in enumerate(near.tolist())}
    ls = LocalSearch(data, rng, neighbours, PerturbationManager())
    for op in params.operators:
        if op.supports(data):
            ls.add_operator(op(data))
    pm = PenaltyManager(params.penalty.midpoint_penalties(data), params.penalty)
    search = DeadlineAwareSearch(ls, deadline, instance.n_points)
    stop = DeadlineStop(deadline, patience_s=patience_s, look_ahead=search)
    initial = _start_solution(problem, initial_trips)
    result = IteratedLocalSearch(data, pm, search, initial, IteratedLocalSearchParams()).run(
        stop, collect_stats=False
    )
    candidates = []
    best = result.best
    if best.is_feasible() and best.num_clients() == len(problem.free):
        candidates.append(order_trips(instance, _start_trips(problem, best)))
    candidates.append(order_trips(instance, initial_trips))
    feasible = [t for t in candidates if not route_problems(instance, trips_to_route(t, from_start=True))]
    if not feasible:
        return None
    return min(feasible, key=lambda trips: trips_mission_time_s(instance, trips))
