"""PyVRP (iterated local search, 0.14) on our instance: one vehicle type, n vehicles, max distance R.

The problem data are built straight from numpy matrices (`ProblemData`, no `Model`
edges) and the granular neighbourhood from our grid k-NN, so setting up n = 1000
takes ~30 ms instead of ~250 ms. Distances are integer millimetres,
legs rounded up and R down (`integer_metric`), and every returned route is checked
again in real metres. Task hovers (PROBLEM.md section 6) are in the legs (`integer_metric`:
d'(i, j) = d(i, j) + (hover_m[i] + hover_m[j]) / 2), so `max_distance` bounds a trip's
flight plus its hovers as distance and PyVRP's distance is ours plus a constant.
`service.solvers.pyvrp_start` plans from a start state (section 6) natively with the same
machinery. The deadline is absolute and includes building the data, so
a caller's budget is respected; only PyVRP's own construction (random solution plus
one exhaustive local search, used when no initial routes are given) cannot be cut short.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pyvrp import (
    Activity,
    ActivityType,
    Client,
    Depot,
    Location,
    ProblemData,
    RandomNumberGenerator,
    Solution,
    VehicleType,
)
from pyvrp.IteratedLocalSearch import (
    IteratedLocalSearch,
    IteratedLocalSearchCallbacks,
    IteratedLocalSearchParams,
)
from pyvrp.PenaltyManager import PenaltyManager
from pyvrp.search import LocalSearch, PerturbationManager
from pyvrp.solve import SolveParams

from service.cancellation import cancelled
from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import (
    order_trips,
    ordered_route,
    route_to_trips,
    trips_mission_time_s,
    trips_to_route,
)
from service.solvers.errors import SolverTimeout
from service.solvers.integer_metric import leg_matrix, range_units
from service.solvers.neighbours import point_neighbours
from service.solvers.uncut_pace import UNCUT_PACE, pass_predicted_s, setup_predicted_s
from service.timing import TIMING

DEFAULT_TIME_LIMIT_MS = 1000.0
NUM_NEIGHBOURS = 50  # PyVRP's default granular neighbourhood
_INT_MAX = np.iinfo(np.int64).max


def problem_data(instance: Instance, num_vehicles: int | None = None) -> ProblemData:
    """PyVRP data: depot at location 0, client c at location c + 1, `num_vehicles` (default n) of range R."""
    n = instance.n_points
    distances = leg_matrix(instance)
    locations = [Location(x, y) for x, y in instance.coords_m.tolist()]
    vehicle = VehicleType(num_available=num_vehicles or n, max_distance=range_units(instance))
    return ProblemData(
        locations,
        [Client(location=i) for i in range(1, n + 1)],
        [Depot(location=0)],
        [vehicle],
        [distances],
        [np.zeros_like(distances)],
    )


def solution_trips(solution: Solution) -> list[list[int]]:
    """The non-empty routes of a PyVRP solution as our trips (PyVRP's client c is our point c + 1)."""
    return [[a.idx + 1 for a in r if a.is_client()] for r in solution.routes() if r.num_clients()]


def trips_solution(data: ProblemData, trips) -> Solution:
    """Our trips as a PyVRP solution."""
    return Solution(data, [[int(p) - 1 for p in t] for t in trips if len(t)])


class DeadlineStop:
    """Stops at an absolute perf_counter() deadline, or `patience_s` after the best last
    improved (None: no early stop); records when the best first became feasible.

    With a `look_ahead` search (a `DeadlineAwareSearch`) it also stops when the slowest
    local-search pass seen so far would not end before the deadline: PyVRP checks its stop
    only between iterations, and at n = 200 one pass takes 3-13 ms on a 2 GHz core."""

    def __init__(
        self,
        deadline: float,
        stop_at_first_feasible: bool = False,
        patience_s: float | None = None,
        look_ahead: DeadlineAwareSearch | None = None,
    ):
        self.deadline = deadline
        self.stop_at_first_feasible = stop_at_first_feasible
        self.patience_s = patience_s
        self.look_ahead = look_ahead
        self.first_feasible_at: float | None = None
        self.best_cost: int | None = None
        self.improved_at = time.perf_counter()

    def __call__(self, best_cost: int) -> bool:
        now = time.perf_counter()
        if self.first_feasible_at is None and best_cost < _INT_MAX:
            self.first_feasible_at = now
            if self.stop_at_first_feasible:
                return True
        if self.best_cost is None or best_cost < self.best_cost:
            self.best_cost, self.improved_at = best_cost, now
        elif self.patience_s is not None and now - self.improved_at >= self.patience_s:
            return True
        next_pass_s = 0.0 if self.look_ahead is None else self.look_ahead.slowest_pass_s
        return now + next_pass_s >= self.deadline or cancelled()


class _BestTrace(IteratedLocalSearchCallbacks):
    """(seconds since start, distance in m) each time the best feasible solution improves;
    `hover_m` (the task hovers as distance, in PyVRP's legs) is taken off."""

    def __init__(self, start: float, hover_m: float = 0.0):
        self.start = start
        self.hover_m = hover_m
        self.trace: list[tuple[float, float]] = []

    def on_best(self, best: Solution) -> None:
        if best.is_feasible():
            self.trace.append((time.perf_counter() - self.start, best.distance() * 1e-3 - self.hover_m))


class DeadlineAwareSearch:
    """PyVRP's local search, but the exhaustive pass the ILS runs on every new best (0.1 ms
    per point or more) only when it is likely to end before the deadline; otherwise the new
    best is kept as it is (a normal pass would perturb it, and the ILS would take that as best)."""

    def __init__(self, ls: LocalSearch, deadline: float, n_points: int):
        self.ls = ls
        self.deadline = deadline
        self.exhaustive_s = TIMING.pyvrp_exhaustive_pass.s(n_points)  # raised to the slowest pass seen
        self.slowest_pass_s = 0.0  # the slowest normal pass so far

    def __call__(self, solution: Solution, cost_evaluator, exhaustive: bool = False) -> Solution:
        began = time.perf_counter()
        if exhaustive:
            if self.deadline - began < self.exhaustive_s:
                return solution
            found = self.ls(solution, cost_evaluator, exhaustive=True)
            self.exhaustive_s = max(self.exhaustive_s, time.perf_counter() - began)
            return found
        found = self.ls(solution, cost_evaluator, exhaustive=False)
        self.slowest_pass_s = max(self.slowest_pass_s, time.perf_counter() - began)
        return found


def granular_neighbours(instance: Instance, k: int = NUM_NEIGHBOURS) -> dict[Activity, list[Activity]]:
    """Each client's k nearest clients, as PyVRP's compute_neighbours gives them for this
    problem (no time windows: proximity is distance), but from the grid k-NN: ~10 ms
    instead of ~170 ms at n = 1000, and nothing when Clarke-Wright or our local search
    already computed the instance's lists (`point_neighbours`)."""
    nearest = point_neighbours(instance, k)
    acts = [Activity(ActivityType.CLIENT, c) for c in range(instance.n_points)]
    return {acts[c]: [acts[j] for j in row] for c, row in enumerate(nearest.tolist())}


@dataclass
class PyvrpRun:
    """A PyVRP run: the best trips (None when nothing feasible) and where the time went."""

    trips: list[list[int]] | None
    build_s: float
    total_s: float
    first_feasible_s: float | None
    iterations: int
    improvements: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class PyvrpSetup:
    """PyVRP's problem data, random number generator, local search (neighbours and
    operators) and parameters for one instance: built once, reusable by several runs."""

    data: ProblemData
    rng: RandomNumberGenerator
    ls: LocalSearch
    params: SolveParams
    num_neighbours: int = NUM_NEIGHBOURS  # each client's granular neighbours


def pyvrp_setup(instance: Instance, seed: int = 0, num_neighbours: int = NUM_NEIGHBOURS) -> PyvrpSetup:
    """Build PyVRP's data and local search for `instance` (~35 ms at n = 1000); its wall time
    is told to `UNCUT_PACE` against the timing model's prediction."""
    began = time.perf_counter()
    data = problem_data(instance)
    rng = RandomNumberGenerator(seed=seed)
    params = SolveParams()
    ls = LocalSearch(data, rng, granular_neighbours(instance, num_neighbours), PerturbationManager())
    for op in params.operators:
        if op.supports(data):
            ls.add_operator(op(data))
    UNCUT_PACE.observe(time.perf_counter() - began, setup_predicted_s(instance.n_points))
    return PyvrpSetup(data, rng, ls, params, num_neighbours)


def local_search_pass(setup: PyvrpSetup, instance: Instance, trips) -> list[list[int]]:
    """One exhaustive pass of PyVRP's local search (the set-up's neighbours and operators, only
    feasible moves) from `trips`: its trips when they are feasible in metres, else `trips`.
    It cannot be cut short; its time is predicted by `uncut_pace.pass_predicted_s` and, for
    the neighbourhood sizes the timing model has measured, told to `UNCUT_PACE`."""
    began = time.perf_counter()
    penalties = PenaltyManager(setup.params.penalty.midpoint_penalties(setup.data), setup.params.penalty)
    found = setup.ls(trips_solution(setup.data, trips), penalties.max_cost_evaluator(), exhaustive=True)
    if setup.num_neighbours in TIMING.pyvrp_pass_first_per_point_trip_ms:
        predicted_s = pass_predicted_s(instance.n_points, len(trips), setup.num_neighbours)
        UNCUT_PACE.observe(time.perf_counter() - began, predicted_s)
    if not found.is_feasible() or found.num_clients() != instance.n_points:
        return [list(t) for t in trips]
    passed = solution_trips(found)
    return [list(t) for t in trips] if route_problems(instance, trips_to_route(passed)) else passed


def with_vehicles(setup: PyvrpSetup, instance: Instance, num_vehicles: int) -> PyvrpSetup:
    """`setup` with a fleet of `num_vehicles` (one trip each): the same data otherwise, its own
    local search (the same neighbours and operators); 10-27 ms at n = 1000 (2026-12-18: a third
    to most of a set-up; it cannot be cut short)."""
    vehicle = VehicleType(num_available=num_vehicles, max_distance=range_units(instance))
    data = setup.data.replace(vehicle_types=[vehicle])
    neighbours = granular_neighbours(instance, setup.num_neighbours)
    ls = LocalSearch(data, setup.rng, neighbours, PerturbationManager())
    for op in setup.params.operators:
        if op.supports(data):
            ls.add_operator(op(data))
    return PyvrpSetup(data, setup.rng, ls, setup.params, setup.num_neighbours)


def run_pyvrp(
    instance: Instance,
    deadline: float,
    seed: int = 0,
    initial_routes=None,
    stop_at_first_feasible: bool = False,
    start: float | None = None,
    num_neighbours: int = NUM_NEIGHBOURS,
    patience_s: float | None = None,
    setup: PyvrpSetup | None = None,
    look_ahead: bool = False,
) -> PyvrpRun:
    """Run PyVRP's iterated local search until `deadline` (a time.perf_counter() value).

    As `pyvrp.solve`, but with our neighbour lists and a deadline-aware search. Without
    `initial_routes` PyVRP builds its own start (random + one exhaustive local search),
    which cannot be interrupted. `patience_s` stops the search that long after the best
    last improved. `setup` (from `pyvrp_setup`) reuses an earlier run's data and local
    search instead of building them (`seed` and `num_neighbours` are then the setup's).
    `look_ahead` also stops when the slowest pass seen would end after the deadline (the
    planner's refinement; the PyVRP baseline runs as PyVRP does, to the deadline). All
    reported times are from `start` (default now).
    """
    start = time.perf_counter() if start is None else start
    trips = _as_trips(initial_routes)
    setup = pyvrp_setup(instance, seed, num_neighbours) if setup is None else setup
    data, rng, ls = setup.data, setup.rng, setup.ls
    pm = PenaltyManager(setup.params.penalty.midpoint_penalties(data), setup.params.penalty)
    build_s = time.perf_counter() - start
    if trips:
        initial = trips_solution(data, trips)
    else:
        initial = ls(Solution.make_random(data, rng), pm.max_cost_evaluator(), exhaustive=True)
    search = DeadlineAwareSearch(ls, deadline, instance.n_points)
    stop = DeadlineStop(deadline, stop_at_first_feasible, patience_s, search if look_ahead else None)
    callbacks = _BestTrace(start, float(instance.hover_m.sum()))
    ils_params = IteratedLocalSearchParams(callbacks=callbacks)
    result = IteratedLocalSearch(data, pm, search, initial, ils_params).run(stop, collect_stats=False)
    best = result.best
    found = solution_trips(best) if best.num_clients() == instance.n_points else None
    if found is not None and route_problems(instance, trips_to_route(found)):
        found = None
    total_s = time.perf_counter() - start
    first = None if stop.first_feasible_at is None else stop.first_feasible_at - start
    if found is not None and first is None:  # feasible in metres although not in PyVRP's integers
        first = total_s
    return PyvrpRun(found, build_s, total_s, first, result.num_iterations, callbacks.trace)


def solve_pyvrp(
    instance: Instance, time_limit_ms: float | None = None, seed: int = 0, initial_routes=None
) -> list[int]:
    """Best route PyVRP finds in the time limit (default 1 s), ordered for mission time.

    `initial_routes` (a list of trips, or a route with 0s) warm-starts the search; the
    answer is then never worse in mission time than those routes, when they are feasible.
    Raises SolverTimeout when no feasible route was found in time.
    """
    start = time.perf_counter()
    limit_ms = DEFAULT_TIME_LIMIT_MS if time_limit_ms is None else float(time_limit_ms)
    seed_trips = _as_trips(initial_routes)
    run = run_pyvrp(instance, start + limit_ms / 1000.0, seed, seed_trips, start=start)
    candidates = [] if run.trips is None else [order_trips(instance, run.trips)]
    if seed_trips and not route_problems(instance, trips_to_route(seed_trips)):
        candidates.append(order_trips(instance, seed_trips))
    if not candidates:
        raise SolverTimeout("pyvrp", limit_ms, instance.n_points)
    return trips_to_route(min(candidates, key=lambda trips: trips_mission_time_s(instance, trips)))


def _as_trips(routes) -> list[list[int]]:
    """Trips from a list of trips or from a route with 0s between trips."""
    if routes is None or len(routes) == 0:
        return []
    if np.isscalar(routes[0]):
        return route_to_trips(routes)
    return [[int(p) for p in trip] for trip in routes if len(trip)]


def pyvrp_first_answer(instance: Instance, seed: int = 0, max_s: float = 60.0) -> tuple[list[int], float]:
    """PyVRP's first feasible route from its own construction, and the seconds it took (build included)."""
    start = time.perf_counter()
    run = run_pyvrp(instance, start + max_s, seed, stop_at_first_feasible=True, start=start)
    if run.trips is None or run.first_feasible_s is None:
        raise SolverTimeout("pyvrp", max_s * 1000.0, instance.n_points)
    return ordered_route(instance, trips_to_route(run.trips)), run.first_feasible_s
