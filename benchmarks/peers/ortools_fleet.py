"""An OR-Tools routing model of the fleet problem (PROBLEM.md section 7): the fleet benchmark's peer.

For the benchmarks only, never the serving path (issue #32). What it models:

- **Vehicles** are the UAVs, each with its own battery, speed, flight and hover power (transit
  matrices per distinct UAV type, capacities per vehicle). All start and end at the base.
- **Multi-trip with a per-trip range.** `S` optional recharge stops at the base (`AddDisjunction`,
  penalty 0), two nodes each, an arrival then at once its departure. An `energy` dimension holds
  the energy left, in integer millimetres of flight (`integer_metric`: legs rounded up, task hovers
  in the legs as distance): every arc's transit is minus its leg, the cumul stays in [0, R_u] (the
  UAV's safe range rounded down) and starts at R_u, and only at a stop's arrival may its slack
  refill it; the departure's cumul, what the UAV leaves with, is bounded by R_u too. So a trip's
  flight plus task hovers never exceeds R_u, with no credit for harvest (section 4).
- **Time** (ms, a dimension with no slack): flight time plus the task hover at the node left,
  plus an estimate of the recharge after each trip. The true recharge, max(0, spent - E_fly of
  the final leg) / r_h, depends on the whole trip and an OR-Tools transit depends on one arc, so
  the model counts each leg's energy (flight plus the hover of the point it leaves) over r_h, and
  on a trip's final leg from point i subtracts a credit c_i = min(E_fly(d(i, 0)), 2 P d(i, 0) / V
  + P0 hover_s(i)). Every trip through i spends at least 2 P d(i, 0) / V + P0 hover_s(i), so the
  counted recharge is never negative, and c_i <= E_fly, so it is never below the true recharge: a
  conservative upper bound, exact when the harvest is at most twice the final leg's flight energy
  (`limited` preset, r_h = 87.6 W: c_i falls short of E_fly by at most 2.5 J per metre of final
  leg, about 30 s of recharge a trip at most; `paper`: r_h is about 1.6 MW, so the estimate is
  under 0.1 s a trip).
- **The last trip's recharge is free** (section 4; unless `recharge_after_last_trip`): each point
  has a twin node for "on the vehicle's first trip in the model's order", a trip that counts no
  recharge; a `stops` dimension (departures from stops so far) is 0 at every twin and at least 1
  at every other point node, so the first trip is all twins and no other trip has any. The routes
  are then flown in the reverse of the model's trip order, so that trip is the last one flown.
- **Makespan**: the time dimension's global span cost (`SPAN_COEF` per ms) plus each UAV's
  flight time in ms as the arc cost (the tie-break, total flight time).

Not modelled: **the pads** (a resource shared over time; neither OR-Tools routing nor PyVRP has
one): the model schedules as if every UAV had its own pad, and `service.core.fleet.evaluate_fleet`
then adds the waits for the pads; the makespan the benchmark reports is the evaluator's. Nor
start states or committed points, nor further charging sites (a ValueError; the benchmark
fleets start at the base, which is their one site).

Search: a sweep start (per range tier, points by angle around the base, each inserted where it
lengthens the trip least, a new trip when it no longer fits; trips dealt longest first to the
least-loaded UAV whose range fits) read in as the first solution (OR-Tools' own first-solution
strategies found nothing or worse here: PATH_CHEAPEST_ARC dead-ends once a route's energy runs
out), then GUIDED_LOCAL_SEARCH until the time limit, measured from the call, so building the model
counts inside it; when the build takes the whole budget the start is the answer. OR-Tools'
search is deterministic for a given model, but where it stops depends on the clock; `seed` is
accepted for a uniform interface. Its answer is then oriented and ordered per UAV
(`order_trips`, as the single-UAV peers' trips are) when the fleet evaluator scores that better.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from service.core.evaluate import InfeasibleRouteError
from service.core.fleet import FleetInstance, evaluate_fleet
from service.core.trips import order_trips, trips_to_route
from service.solvers.integer_metric import distance_units, leg_matrix_of

SPAN_COEF = 100  # global span cost per ms of makespan; the arc cost is 1 per ms of flight
MIN_SEARCH_MS = 1.0
READ_MS = 1000.0  # the time limit while the start is read in (a shorter one can refuse it)
COPY_MARGIN = 0.25  # base copies beyond the sweep's recharge stops, as a share of its trips
HORIZON_MS = 10**12


@dataclass
class FleetPeerRun:
    """One peer solve: a route per UAV (global indices, `fleet.uavs` order), None when OR-Tools
    found no solution; the model's own makespan estimate (no pads), and where the time went."""

    routes: list[list[int]] | None
    model_makespan_s: float | None
    build_s: float
    total_s: float
    copies: int
    ordered: bool = False  # the routes are the per-UAV `order_trips` ones (the evaluator preferred them)


@dataclass
class _Type:
    """The transit matrices shared by UAVs with the same physics (battery and soc_min aside)."""

    energy: int  # registered transit index: minus the leg in mm
    time: int  # ms, flight + task hover + recharge estimate
    cost: int  # ms of flight


def _type_key(fleet: FleetInstance, u: int) -> tuple:
    e = fleet.energy(u)
    return (e.speed_mps, e.flight_power_w, e.hover_power_w, e.hover_charge_rate_w)


@dataclass(frozen=True)
class Layout:
    """The model's nodes: 0 the base (every vehicle's start and end), 1..n the task points on a
    counted trip, then (`first`) n+1..2n the same points on a vehicle's first trip in the model's
    order, which is its last trip flown (its recharge is free), then `copies` recharge stops at the
    base, two nodes each: the arrival (where the energy dimension's slack refills) and the departure
    (whose cumul, the energy it leaves with, the vehicle's capacity bounds)."""

    n: int
    first: bool
    copies: int

    @property
    def first_nodes(self) -> np.ndarray:
        return np.arange(self.n + 1, 2 * self.n + 1) if self.first else np.zeros(0, dtype=np.int64)

    @property
    def copy_nodes(self) -> np.ndarray:
        """Every recharge stop's arrival and departure nodes (arrival k, departure k, ...)."""
        lo = (2 if self.first else 1) * self.n + 1
        return np.arange(lo, lo + 2 * self.copies)

    @property
    def arrivals(self) -> np.ndarray:
        return self.copy_nodes[0::2]

    @property
    def departures(self) -> np.ndarray:
        return self.copy_nodes[1::2]

    @property
    def size(self) -> int:
        return (2 if self.first else 1) * self.n + 1 + 2 * self.copies

    def points(self) -> np.ndarray:
        """(size,) the task point at each node, 0 for the base and its copies."""
        pts = np.arange(1, self.n + 1)
        return np.r_[0, pts, pts if self.first else [], np.zeros(2 * self.copies)].astype(np.int64)


def point_matrices(fleet: FleetInstance, u: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """UAV u's matrices over the base (0) and the points: legs in mm, time in ms on a counted trip
    (flight, the task hover at the node left and the recharge estimate; column 0 is a final leg),
    time in ms on the last trip flown (flight and hover only), flight in ms."""
    e = fleet.energy(u)
    coords = fleet.coords_m
    hover_s = np.zeros(len(coords)) if fleet.hover_s is None else np.asarray(fleet.hover_s, dtype=np.float64)
    d = np.hypot(*(coords[:, None, :] - coords[None, :, :]).transpose(2, 0, 1))
    legs = leg_matrix_of(coords, e.hover_equivalent_m(hover_s) if hover_s.any() else None)
    flight_s = d / e.speed_mps
    hover_j = e.hover_power_w * hover_s
    debt_j = e.joules_per_m * d + hover_j[:, None]  # the leg's flight + the hover at the node left
    home_m = d[1:, 0]
    least_trip_j = 2.0 * e.joules_per_m * home_m + hover_j[1:]  # any trip whose last point is this one
    debt_j[1:, 0] -= np.minimum(np.asarray(e.approach_harvest_j(home_m), dtype=np.float64), least_trip_j)
    plain_s = flight_s + hover_s[:, None]
    counted_s = plain_s + debt_j / e.hover_charge_rate_w
    for m in (plain_s, counted_s):
        np.fill_diagonal(m, 0.0)
    counted_ms = np.ceil(np.maximum(counted_s, 0.0) * 1000.0).astype(np.int64)
    plain_ms = np.ceil(plain_s * 1000.0).astype(np.int64)
    flight_ms = np.ceil(flight_s * 1000.0).astype(np.int64)
    return legs, counted_ms, plain_ms, flight_ms


def type_matrices(fleet: FleetInstance, u: int, layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UAV u's (legs in mm, time in ms with the recharge estimate, flight in ms) between the nodes
    of `layout`: a base copy is the base (the arcs between base nodes cost nothing), a final leg
    into a stop or the end gets the harvest credit, and an arc at a last-trip node no recharge."""
    legs, counted_ms, plain_ms, flight_ms = point_matrices(fleet, u)
    points = layout.points()
    grid = np.ix_(points, points)
    time_ms = counted_ms[grid]
    first = layout.first_nodes
    if len(first):
        time_ms[first, :] = plain_ms[np.ix_(points[first], points)]
        time_ms[:, first] = plain_ms[np.ix_(points, points[first])]
    return legs[grid], time_ms, flight_ms[grid]


def sweep_trips(fleet: FleetInstance, legs_mm: np.ndarray, range_mm: int, points=None) -> list[list[int]]:
    """`points` (default all) by angle around the base, each inserted where it lengthens the
    current trip least (cheapest insertion), a new trip when it would no longer fit `range_mm`."""
    pts = np.arange(1, fleet.n_points + 1) if points is None else np.asarray(points, dtype=np.int64)
    rel = fleet.coords_m[pts] - fleet.coords_m[0]
    order = pts[np.lexsort((np.hypot(rel[:, 0], rel[:, 1]), np.arctan2(rel[:, 1], rel[:, 0])))]
    trips: list[list[int]] = []
    tour: list[int] = [0, 0]
    length = 0
    for p in order.tolist():
        a, b = np.array(tour[:-1]), np.array(tour[1:])
        delta = legs_mm[a, p] + legs_mm[p, b] - legs_mm[a, b]
        k = int(np.argmin(delta))
        if len(tour) > 2 and length + int(delta[k]) > range_mm:
            trips.append(tour[1:-1])
            tour, length = [0, p, 0], int(legs_mm[0, p] + legs_mm[p, 0])
        else:
            tour.insert(k + 1, p)
            length += int(delta[k])
    if len(tour) > 2:
        trips.append(tour[1:-1])
    return trips


def sweep_start(fleet: FleetInstance, legs_mm: np.ndarray, caps: list[int]) -> list[list[list[int]]]:
    """The first solution: per range tier (the points the shortest-range UAVs can serve, then those
    only longer ranges can), sweep trips that fit the tier's range (or, when that makes fewer trips
    than there are UAVs for them, about 1/m of the sweep's length each), dealt longest first to the
    least-loaded UAV (ties: the first) whose range fits them."""

    def length(t):
        return int(legs_mm[0, t[0]] + sum(legs_mm[a, b] for a, b in zip(t, t[1:])) + legs_mm[t[-1], 0])

    tiers = sorted(set(caps))
    out_and_back = legs_mm[0, 1:] + legs_mm[1:, 0]
    tier_of = np.searchsorted(tiers, out_and_back)  # the smallest range that reaches each point
    loads = [0] * len(caps)
    dealt: list[list[list[int]]] = [[] for _ in caps]
    for k, cap in enumerate(tiers):
        points = np.flatnonzero(tier_of == k) + 1
        if not len(points):
            continue
        able = [u for u, c in enumerate(caps) if c >= cap]
        trips = sweep_trips(fleet, legs_mm, cap, points)
        if len(trips) < len(able):  # fewer trips than UAVs: shorter ones, about one per UAV
            share = sum(map(length, trips)) // len(able)
            trips = sweep_trips(fleet, legs_mm, max(share, int(out_and_back[points - 1].max())), points)
        for t in sorted(trips, key=length, reverse=True):
            u = min(able, key=lambda j: (loads[j], j))
            dealt[u].append(t)
            loads[u] += length(t)
    return dealt


def run_fleet_ortools(fleet: FleetInstance, time_limit_ms: float, seed: int = 0) -> FleetPeerRun:
    """One OR-Tools solve of `fleet` within `time_limit_ms` (wall clock from the call)."""
    start = time.perf_counter()
    if any(u.start is not None for u in fleet.uavs):
        raise ValueError("the OR-Tools fleet peer models UAVs that start at the base, full")
    if getattr(fleet, "sites", ()):
        raise ValueError("the OR-Tools fleet peer models one charging site, the base")
    n, m = fleet.n_points, fleet.n_uavs
    caps = [distance_units(fleet.energy(u).max_trip_distance_m) for u in range(m)]
    keys = [_type_key(fleet, u) for u in range(m)]

    # the sweep start, on the longest legs of any UAV type and the shortest range (any UAV flies it)
    legs_max = np.max(
        [point_matrices(fleet, u)[0] for u in {k: u for u, k in enumerate(keys)}.values()], axis=0
    )
    dealt = sweep_start(fleet, legs_max, caps)
    n_trips = sum(map(len, dealt))
    copies = n_trips - sum(1 for d in dealt if d) + m + math.ceil(COPY_MARGIN * n_trips)
    layout = Layout(n, not fleet.recharge_after_last_trip, copies)

    manager = pywrapcp.RoutingIndexManager(layout.size, m, 0)
    routing = pywrapcp.RoutingModel(manager)
    types: dict[tuple, _Type] = {}
    for u in range(m):
        if keys[u] not in types:
            legs, time_ms, flight_ms = type_matrices(fleet, u, layout)
            types[keys[u]] = _Type(
                routing.RegisterTransitMatrix((-legs).tolist()),
                routing.RegisterTransitMatrix(time_ms.tolist()),
                routing.RegisterTransitMatrix(flight_ms.tolist()),
            )
        routing.SetArcCostEvaluatorOfVehicle(types[keys[u]].cost, u)
    vehicle_types = [types[k] for k in keys]
    routing.AddDimensionWithVehicleTransitAndCapacity(
        [t.energy for t in vehicle_types], max(caps), caps, False, "energy"
    )
    routing.AddDimensionWithVehicleTransits([t.time for t in vehicle_types], 0, HORIZON_MS, True, "time")
    energy = routing.GetDimensionOrDie("energy")
    time_dim = routing.GetDimensionOrDie("time")
    free = iter(layout.copy_nodes.tolist())  # arrival, departure, arrival, ...
    start_nodes = []
    for u_trips in dealt:
        nodes: list[int] = []
        for k, t in enumerate(u_trips):
            if k:
                nodes += [next(free), next(free)]
            nodes.extend(p + n if k == 0 and layout.first else p for p in t)
        start_nodes.append(nodes)
    time_dim.SetGlobalSpanCostCoefficient(SPAN_COEF)
    for u in range(m):
        energy.CumulVar(routing.Start(u)).SetValue(caps[u])
        energy.SlackVar(routing.Start(u)).SetValue(0)
    for node in [*range(1, layout.size - 2 * copies), *layout.departures.tolist()]:
        energy.SlackVar(manager.NodeToIndex(node)).SetValue(0)
    solver = routing.solver()
    for a, b in zip(layout.arrivals.tolist(), layout.departures.tolist()):
        # a stop is its arrival, then at once its departure, or neither
        ia, ib = manager.NodeToIndex(a), manager.NodeToIndex(b)
        routing.AddDisjunction([ia], 0)
        routing.AddDisjunction([ib], 0)
        routing.NextVar(ia).SetValues([ia, ib])
        solver.Add(routing.ActiveVar(ia) == routing.ActiveVar(ib))
    if layout.first:
        # each point once, on a counted trip or on the first trip of the model's order: the stops
        # so far (a dimension counting departures from base copies) are 0 at a first-trip node
        for p in range(1, n + 1):
            routing.AddDisjunction([manager.NodeToIndex(p), manager.NodeToIndex(n + p)])
        leaving_copy = np.zeros(layout.size, dtype=np.int64)
        leaving_copy[layout.arrivals] = 1
        routing.AddDimension(
            routing.RegisterUnaryTransitVector(leaving_copy.tolist()), 0, copies, True, "stops"
        )
        stops = routing.GetDimensionOrDie("stops")
        for node in layout.first_nodes.tolist():
            stops.CumulVar(manager.NodeToIndex(node)).SetMax(0)
        for node in range(1, n + 1):  # and at least 1 at a counted node: no trip mixes the two
            stops.CumulVar(manager.NodeToIndex(node)).SetMin(1)

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(max(READ_MS, time_limit_ms)))  # reading the start in
    routing.CloseModelWithParameters(params)
    initial_routes = [[manager.NodeToIndex(x) for x in nodes] for nodes in start_nodes]
    initial = routing.ReadAssignmentFromRoutes(initial_routes, True)
    build_s = time.perf_counter() - start
    params.time_limit.FromMilliseconds(int(max(MIN_SEARCH_MS, time_limit_ms - 1000.0 * build_s)))
    solution = (
        routing.SolveFromAssignmentWithParameters(initial, params)
        if initial is not None
        else routing.SolveWithParameters(params)
    )
    model_ms = None
    if solution is None and initial is not None:
        solution = initial  # no search step in time (the build took the budget): the start stands
    elif solution is not None:
        model_ms = max(solution.Value(time_dim.CumulVar(routing.End(u))) for u in range(m))
    if solution is None:
        return FleetPeerRun(None, None, build_s, time.perf_counter() - start, copies)
    point_of = layout.points()
    routes = []
    for u in range(m):
        u_trips, trip = [], []
        index = solution.Value(routing.NextVar(routing.Start(u)))
        while not routing.IsEnd(index):
            node = manager.IndexToNode(index)
            if point_of[node] == 0:
                u_trips.append(trip)
                trip = []
            else:
                trip.append(int(point_of[node]))
            index = solution.Value(routing.NextVar(index))
        u_trips.append(trip)
        # the model's first trip is the last one flown (its recharge is free): fly them in reverse
        routes.append([t for t in reversed(u_trips) if t])
    chosen, ordered = _best_order(fleet, routes)
    model_s = None if model_ms is None else model_ms / 1000.0
    return FleetPeerRun(chosen, model_s, build_s, time.perf_counter() - start, copies, ordered)


def _as_route(trips) -> list[int]:
    return trips_to_route(trips) if trips else [0]


def _best_order(fleet: FleetInstance, trips_per_uav) -> tuple[list[list[int]], bool]:
    """The routes as OR-Tools flies them, or with each UAV's trips oriented and ordered by
    `order_trips` (on that UAV's own instance) when the fleet evaluator scores that better."""
    raw = [_as_route(t) for t in trips_per_uav]
    ordered = []
    for u, trips in enumerate(trips_per_uav):
        if not trips:
            ordered.append([0])
            continue
        points = [p for t in trips for p in t]
        local = {p: k + 1 for k, p in enumerate(points)}
        instance = fleet.uav_instance(u, points)
        best = order_trips(instance, [[local[p] for p in t] for t in trips])
        ordered.append(_as_route([[points[q - 1] for q in t] for t in best]))
    try:
        raw_cost = evaluate_fleet(fleet, raw).cost
    except InfeasibleRouteError:
        return raw, False  # the benchmark's own check reports it
    try:
        if evaluate_fleet(fleet, ordered).cost < raw_cost:
            return ordered, True
    except InfeasibleRouteError:
        pass
    return raw, False
