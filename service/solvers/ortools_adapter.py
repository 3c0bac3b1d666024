"""OR-Tools routing on our instance: a fleet of vehicles, a distance dimension capped at R each.

Integer millimetres with legs rounded up and R down (`integer_metric`; task hovers are in
the legs, d'(i, j) = d(i, j) + (hover_m[i] + hover_m[j]) / 2, so the dimension bounds a
trip's flight plus its hovers as distance), the matrix registered natively (`RegisterTransitMatrix`, no Python callback per arc),
PATH_CHEAPEST_ARC then GUIDED_LOCAL_SEARCH until the time limit. The time limit is
measured from the call, so building the model counts inside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import ordered_route, trips_to_route
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.errors import SolverTimeout
from service.solvers.integer_metric import leg_matrix, range_units

DEFAULT_TIME_LIMIT_MS = 1000.0
MIN_SEARCH_MS = 1.0


@dataclass
class OrtoolsRun:
    trips: list[list[int]] | None
    build_s: float
    total_s: float


def fleet_size(instance: Instance) -> int:
    """Vehicles to offer: twice the Clarke-Wright trip count plus 5, at most n.

    Any count at least that of a known feasible solution keeps the model feasible;
    n vehicles (one per point) make PATH_CHEAPEST_ARC ~6x slower at n = 1000
    (about 1 s to a first solution) for the same answer.
    """
    return min(instance.n_points, 2 * len(clarke_wright_trips(instance)) + 5)


def run_ortools(
    instance: Instance, time_limit_ms: float, seed: int = 0, num_vehicles: int | None = None
) -> OrtoolsRun:
    """One OR-Tools solve; trips is None when no feasible solution was found in time.

    `num_vehicles` defaults to `fleet_size`. OR-Tools' search is deterministic for a
    given model and time limit; `seed` is accepted for a uniform solver interface.
    """
    start = time.perf_counter()
    n = instance.n_points
    vehicles = num_vehicles or fleet_size(instance)
    manager = pywrapcp.RoutingIndexManager(n + 1, vehicles, 0)
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(leg_matrix(instance).tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    routing.AddDimension(transit, 0, range_units(instance), True, "distance")

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    build_s = time.perf_counter() - start
    remaining_ms = max(MIN_SEARCH_MS, time_limit_ms - 1000.0 * build_s)
    params.time_limit.FromMilliseconds(int(remaining_ms))

    solution = routing.SolveWithParameters(params)
    trips = None if solution is None else _solution_trips(manager, routing, solution, vehicles)
    if trips is not None and route_problems(instance, trips_to_route(trips)):
        trips = None
    return OrtoolsRun(trips, build_s, time.perf_counter() - start)


def _solution_trips(manager, routing, solution, vehicles: int) -> list[list[int]]:
    trips = []
    for v in range(vehicles):
        index = solution.Value(routing.NextVar(routing.Start(v)))
        trip = []
        while not routing.IsEnd(index):
            trip.append(manager.IndexToNode(index))
            index = solution.Value(routing.NextVar(index))
        if trip:
            trips.append(trip)
    return trips


def solve_ortools(instance: Instance, time_limit_ms: float | None = None, seed: int = 0) -> list[int]:
    """Best route OR-Tools finds in the time limit (default 1 s), ordered for mission time.

    Raises SolverTimeout when it found no feasible route in time.
    """
    limit_ms = DEFAULT_TIME_LIMIT_MS if time_limit_ms is None else float(time_limit_ms)
    run = run_ortools(instance, limit_ms, seed)
    if run.trips is None:
        raise SolverTimeout("ortools", limit_ms, instance.n_points)
    return ordered_route(instance, trips_to_route(run.trips))
