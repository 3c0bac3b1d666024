"""Fleet planning (PROBLEM.md section 7): trips from a single-UAV planner, scheduled on UAVs and pads.

1. Trips: any `Planner` plans the points as one UAV would (within a share of the budget). With
   UAVs of different ranges the points are planned in tiers: the shortest-range UAV type plans
   every point it can serve, the next type the points only it (or longer-range types) can serve...
   so every trip fits at least one UAV; a trip goes only to UAVs whose range it fits.
2. Schedule: longest-processing-time list scheduling (each trip, longest first, to the UAV whose
   finish would be earliest), and round-robin as a second start; the pads are simulated first
   come, first served (`service.core.fleet.simulate_pads`), each UAV flies its longest-recharge
   trip last (that recharge is free).
3. Local search to the deadline: move a trip to another UAV, swap two trips, split a trip in two
   for an idle UAV, and fly a trip straight from a UAV's start; first improvement, critical UAV
   (the one finishing last) first; then kicks (random trip moves) and search again, keeping the
   best (iterated local search, seeded by `options.seed`). The objective is the fleet's (makespan, flight time) or
   (total time, makespan).

`round_robin_plan` is the naive baseline: one route, its trips dealt out in turn.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet, simulate_pads
from service.core.instance import FEASIBILITY_RTOL, Instance, InstanceError
from service.core.start import START_NODE
from service.core.trips import route_to_trips
from service.planning.classical import ClassicalPlanner
from service.planning.options import PlanOptions
from service.planning.planner import Planner
from service.planning.result import Stage
from service.timing import TIMING, Budget

CAP_FACTORS = (0.5, 0.7)  # trip ranges of the extra Clarke-Wright trip sets (fleets of 2 and more)
CAP_MIN_LEFT_S = 0.02  # the budget left over two expected runs to try one (the search's share)
CAP_SAFETY = 4.0  # the timing model's Clarke-Wright estimate times this (measured 3-4x under load)
TRIP_SHARE = (0.8, 0.6)  # of the budget for the planner's trips (2 UAVs, more); the rest schedules, searches
SEARCH_RESERVE_S = 0.002  # kept after the search for building the routes and their final check
UNBOUNDED_SEARCH_S = 10.0  # the search's time without a deadline


@dataclass
class FleetPlan:
    """One route per UAV (global indices, `fleet.uavs` order) and how they were found."""

    routes: list[list[int]]
    cost: tuple[float, float]
    strategy: str
    compute_ms: float
    budget_ms: float | None
    stages: list[Stage] = field(default_factory=list)
    model: object = None

    def report(self) -> dict:
        return {
            "strategy": self.strategy,
            "compute_ms": self.compute_ms,
            "budget_ms": self.budget_ms,
            "stages": [s.to_dict() for s in self.stages],
        }


# ---------------------------------------------------------------------------------------- trips


def _type_key(uav) -> tuple:
    return (uav.speed_mps, uav.battery_wh, uav.soc_min, uav.flight_power_w, uav.hover_power_w)


def plan_trips(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget
) -> list[list[int]]:
    """Trips (global point indices, each flown in the listed direction) covering every point once."""
    reach = fleet.reach()
    types: dict[tuple, int] = {}
    for i, u in enumerate(fleet.uavs):
        types.setdefault(_type_key(u.uav), i)
    order = sorted(types.values(), key=lambda i: fleet.energy(i).max_trip_distance_m)
    left = np.ones(fleet.n_points + 1, dtype=bool)
    left[0] = False
    tiers = []
    for i in order:
        mine = np.flatnonzero(left & reach[i])
        if len(mine):
            tiers.append((i, mine))
            left[mine] = False
    trips: list[list[int]] = []
    total = fleet.n_points
    for k, (i, points) in enumerate(tiers):
        share = len(points) / max(1, total)
        total -= len(points)
        sub = budget.split(min(1.0, max(share, 1e-3))) if k + 1 < len(tiers) else budget
        instance = _tier_instance(fleet, i, points)
        result = planner.plan(instance, options, sub)
        for trip in route_to_trips(result.route):
            trips.append([int(points[p - 1]) for p in trip])
    return trips


def _tier_instance(fleet: FleetInstance, i: int, points) -> Instance:
    instance = fleet.uav_instance(i, points)
    instance = Instance(
        instance.coords_m,
        instance.uav,
        instance.charger,
        instance.recharge_after_last_trip,
        instance.hover_s,
        None,
    )
    instance.validate()
    return instance


# -------------------------------------------------------------------------------------- timings


class _Timings:
    """Per UAV and trip: can it fly the trip, time away, recharge after it (plain floats, cached)."""

    def __init__(self, fleet: FleetInstance):
        self.fleet = fleet
        self.xy = fleet.coords_m
        self.energies = [fleet.energy(i) for i in range(fleet.n_uavs)]
        self.rates = [e.hover_charge_rate_w for e in self.energies]
        self.hover_s = fleet.hover_s
        self.cache: dict[tuple, tuple[bool, float, float]] = {}

    def path_m(self, origin, trip) -> tuple[float, float]:
        pts = np.vstack([origin[None, :], self.xy[list(trip)], self.xy[:1]])
        legs = np.hypot(*(pts[1:] - pts[:-1]).T)
        return float(legs.sum()), float(legs[-1])

    def orient(self, trip: list[int]) -> list[int]:
        """The direction with the longer final leg (more in-flight harvest, section 4)."""
        d = np.hypot(*(self.xy[[trip[0], trip[-1]]] - self.xy[0]).T)
        return list(trip) if d[1] >= d[0] else list(reversed(trip))

    def get(self, u: int, trip: tuple[int, ...], from_start: bool = False) -> tuple[bool, float, float]:
        key = (u, trip, from_start)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        energy = self.energies[u]
        start = self.fleet.uavs[u].start
        origin = start.position_m if from_start else self.xy[0]
        soc = start.soc if from_start else 1.0
        dist, final = self.path_m(origin, trip)
        hover = 0.0 if self.hover_s is None or not trip else float(self.hover_s[list(trip)].sum())
        hover_m = float(energy.hover_equivalent_m(hover))
        ok = dist + hover_m <= energy.trip_range_m(soc) * (1.0 + FEASIBILITY_RTOL)
        spent = energy.joules_per_m * (dist + hover_m)
        harvest = float(energy.approach_harvest_j(np.array([final]))[0])
        missing = min(energy.battery_j, max(0.0, energy.battery_j * (1.0 - soc) + spent - harvest))
        value = (ok, dist / energy.speed_mps + hover, missing / self.rates[u])
        self.cache[key] = value
        return value


@dataclass
class _State:
    trips: list[tuple[int, ...]]  # every trip (oriented), by id
    assign: list[list[int]]  # per UAV: trip ids flown from the base (ordered when costed)
    first: list[int | None]  # per UAV with a start: the trip id flown from the start (None: home)

    def copy(self) -> _State:
        return _State(list(self.trips), [list(a) for a in self.assign], list(self.first))


class _Scheduler:
    def __init__(self, fleet: FleetInstance):
        self.fleet = fleet
        self.t = _Timings(fleet)
        self.has_start = [u.start is not None for u in fleet.uavs]
        self.task_hover_s = 0.0 if fleet.hover_s is None else float(fleet.hover_s.sum())
        self.evaluations = 0

    def can(self, u: int, trip, from_start=False) -> bool:
        return self.t.get(u, trip, from_start)[0]

    def sequence(self, s: _State, u: int) -> tuple[list[tuple[int, ...]], list[float], list[float]]:
        """UAV u's trips in flight order (longest recharge last), time away and counted recharge."""
        base = [s.trips[k] for k in s.assign[u]]
        timed = [(self.t.get(u, trip), trip) for trip in base]
        timed.sort(key=lambda x: x[0][2])
        seq, away, charge = [], [], []
        if self.has_start[u]:
            trip = s.trips[s.first[u]] if s.first[u] is not None else ()
            _, a, c = self.t.get(u, trip, True)
            seq.append(trip)
            away.append(a)
            charge.append(c)
        for (_, a, c), trip in timed:
            seq.append(trip)
            away.append(a)
            charge.append(c)
        if charge and not self.fleet.recharge_after_last_trip:
            charge[-1] = 0.0
        return seq, away, charge

    def cost(self, s: _State) -> tuple[tuple[float, float], list[float]]:
        self.evaluations += 1
        away, charge, flight = [], [], 0.0
        for u in range(self.fleet.n_uavs):
            _, a, c = self.sequence(s, u)
            away.append(a)
            charge.append(c)
            flight += sum(a)
        _, _, _, finish = simulate_pads(self.fleet.pads, away, charge)
        makespan = max(finish) if finish else 0.0
        if self.fleet.objective == "total_time":
            return (sum(finish), makespan), finish
        return (makespan, flight - self.task_hover_s), finish

    def key(self, s: _State) -> tuple[float, ...]:
        """What the search minimises: the objective, with the makespan's ties also broken by how
        many UAVs finish at the makespan (so that a plateau of several critical UAVs is left one
        UAV at a time), then the flight time."""
        cost, finish = self.cost(s)
        if self.fleet.objective == "total_time":
            return cost
        critical = sum(1 for f in finish if f >= cost[0] * (1.0 - 1e-9))
        return (cost[0], float(critical), cost[1])

    def routes(self, s: _State) -> list[list[int]]:
        out = []
        for u in range(self.fleet.n_uavs):
            seq, _, _ = self.sequence(s, u)
            route = [START_NODE] if self.has_start[u] else [0]
            for k, trip in enumerate(seq):
                route.extend(trip)
                if trip or (k == 0 and self.has_start[u]):
                    route.append(0)
            out.append(route)
        return out

    # ---------------------------------------------------------------------------- starts

    def lpt(self, trips: list[tuple[int, ...]]) -> _State:
        n_uavs = self.fleet.n_uavs
        state = _State(list(trips), [[] for _ in range(n_uavs)], [None] * n_uavs)
        load = [
            self.t.get(u, (), True)[1] + self.t.get(u, (), True)[2] if self.has_start[u] else 0.0
            for u in range(n_uavs)
        ]
        ref = [
            min((self.t.get(u, t)[1] + self.t.get(u, t)[2]) for u in range(n_uavs) if self.can(u, t))
            for t in trips
        ]
        for k in sorted(range(len(trips)), key=lambda k: -ref[k]):
            trip = trips[k]
            best = min(
                (u for u in range(n_uavs) if self.can(u, trip)),
                key=lambda u: (load[u] + sum(self.t.get(u, trip)[1:]), u),
            )
            state.assign[best].append(k)
            load[best] += sum(self.t.get(best, trip)[1:])
        return state

    def round_robin(self, trips: list[tuple[int, ...]]) -> _State:
        n_uavs = self.fleet.n_uavs
        state = _State(list(trips), [[] for _ in range(n_uavs)], [None] * n_uavs)
        u = 0
        for k, trip in enumerate(trips):
            for step in range(n_uavs):
                v = (u + step) % n_uavs
                if self.can(v, trip):
                    state.assign[v].append(k)
                    u = v + 1
                    break
        return state

    # ----------------------------------------------------------------------- local search

    def search(self, s: _State, deadline: float) -> _State:
        best = self.key(s)
        improved = True
        while improved and time.perf_counter() < deadline:
            improved = False
            _, finish = self.cost(s)
            order = sorted(range(self.fleet.n_uavs), key=lambda u: -finish[u])
            for move in (self._moves, self._swaps, self._splits, self._points, self._starts):
                found = move(s, best, order, deadline)
                if found is not None:
                    s, best = found
                    improved = True
                    break
        return s

    def iterated_search(self, s: _State, deadline: float, rng: np.random.Generator) -> _State:
        """`search`, then kicks (one or two trips, mostly the critical UAV's, to random UAVs that can
        fly them) each followed by `search`, to the deadline; the best state found."""
        best_s = self.search(s, deadline)
        best_c = self.key(best_s)
        n_uavs = self.fleet.n_uavs
        while time.perf_counter() < deadline and n_uavs > 1:
            t = best_s.copy()
            _, finish = self.cost(t)
            critical = max(range(n_uavs), key=lambda u: finish[u])
            for _ in range(int(rng.integers(1, 3))):
                src = critical if rng.random() < 0.7 else int(rng.integers(n_uavs))
                if not t.assign[src]:
                    continue
                pos = int(rng.integers(len(t.assign[src])))
                k = t.assign[src][pos]
                targets = [u for u in range(n_uavs) if u != src and self.can(u, t.trips[k])]
                if targets:
                    t.assign[src].pop(pos)
                    t.assign[targets[int(rng.integers(len(targets)))]].append(k)
            t = self.search(t, deadline)
            c = self.key(t)
            if _better(c, best_c):
                best_s, best_c = t, c
        return best_s

    def _try(self, s: _State, best, deadline):
        if time.perf_counter() >= deadline:
            raise TimeoutError
        c = self.key(s)
        return c if _better(c, best) else None

    def _moves(self, s, best, order, deadline):
        try:
            for a in order:
                for pos, k in enumerate(s.assign[a]):
                    for b in reversed(order):
                        if b == a or not self.can(b, s.trips[k]):
                            continue
                        t = s.copy()
                        t.assign[a].pop(pos)
                        t.assign[b].append(k)
                        c = self._try(t, best, deadline)
                        if c is not None:
                            return t, c
                if self.fleet.objective == "makespan":
                    break  # only the critical UAV's trips move
        except TimeoutError:
            return None
        return None

    def _swaps(self, s, best, order, deadline):
        try:
            a = order[0]
            for pa, ka in enumerate(s.assign[a]):
                for b in order[1:]:
                    for pb, kb in enumerate(s.assign[b]):
                        if not (self.can(b, s.trips[ka]) and self.can(a, s.trips[kb])):
                            continue
                        t = s.copy()
                        t.assign[a][pa], t.assign[b][pb] = kb, ka
                        c = self._try(t, best, deadline)
                        if c is not None:
                            return t, c
        except TimeoutError:
            return None
        return None

    def _insert_at(self, trip: tuple[int, ...], point: int) -> int:
        """The cheapest position to insert `point` into `trip` (base at both ends)."""
        xy = self.t.xy
        nodes = np.array([0, *trip, 0])
        a, b = xy[nodes[:-1]], xy[nodes[1:]]
        p = xy[point]
        delta = np.hypot(*(a - p).T) + np.hypot(*(b - p).T) - np.hypot(*(a - b).T)
        return int(np.argmin(delta))

    def _points(self, s, best, order, deadline):
        """Move one point of the critical UAV's trips into another UAV's trip (cheapest position)."""
        try:
            a = order[0]
            for k in s.assign[a]:
                trip = s.trips[k]
                if len(trip) < 2:
                    continue
                for idx, point in enumerate(trip):
                    rest = tuple(self.t.orient(list(trip[:idx] + trip[idx + 1 :])))
                    for b in order[1:]:
                        for kb in s.assign[b]:
                            target = s.trips[kb]
                            pos = self._insert_at(target, point)
                            grown = tuple(self.t.orient([*target[:pos], point, *target[pos:]]))
                            if not self.can(b, grown):
                                continue
                            t = s.copy()
                            t.trips[k], t.trips[kb] = rest, grown
                            c = self._try(t, best, deadline)
                            if c is not None:
                                return t, c
        except TimeoutError:
            return None
        return None

    def _splits(self, s, best, order, deadline):
        try:
            a = order[0]
            ids = sorted(s.assign[a], key=lambda k: -self.t.get(a, s.trips[k])[1])
            for k in ids[:3]:
                trip = s.trips[k]
                for cut in range(1, len(trip)):
                    head, tail = self.t.orient(list(trip[:cut])), self.t.orient(list(trip[cut:]))
                    for b in order[::-1]:
                        if not (self.can(a, tuple(head)) and self.can(b, tuple(tail))):
                            continue
                        t = s.copy()
                        t.trips[k] = tuple(head)
                        t.trips.append(tuple(tail))
                        t.assign[b].append(len(t.trips) - 1)
                        c = self._try(t, best, deadline)
                        if c is not None:
                            return t, c
        except TimeoutError:
            return None
        return None

    def _starts(self, s, best, order, deadline):
        try:
            for u in order:
                if not self.has_start[u]:
                    continue
                current = s.first[u]
                for v in order:
                    for pos, k in enumerate(s.assign[v]):
                        for trip in (s.trips[k], s.trips[k][::-1]):
                            if not self.can(u, trip, True):
                                continue
                            t = s.copy()
                            t.assign[v].pop(pos)
                            if current is not None:
                                t.trips[current] = tuple(self.t.orient(list(t.trips[current])))
                                t.assign[u].append(current)
                            t.trips[k] = trip
                            t.first[u] = k
                            c = self._try(t, best, deadline)
                            if c is not None:
                                return t, c
                if current is not None:
                    t = s.copy()
                    t.trips[current] = tuple(self.t.orient(list(t.trips[current])))
                    t.first[u] = None
                    t.assign[u].append(current)
                    c = self._try(t, best, deadline)
                    if c is not None:
                        return t, c
        except TimeoutError:
            return None
        return None


def _better(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """a < b lexicographically, each element with a relative slack of 1e-9 (summation order)."""
    for x, y in zip(a, b):
        eps = 1e-9 * max(1.0, abs(y))
        if x < y - eps:
            return True
        if x > y + eps:
            return False
    return False


def _stage(name: str, t0: float, cost) -> Stage:
    return Stage(name, (time.perf_counter() - t0) * 1000.0, float(cost[0]))


def capped_fleet(fleet: FleetInstance, factor: float) -> FleetInstance:
    """The fleet with every UAV's trip range cut to `factor` of its own (soc_min raised), never below
    what its farthest servable point needs: shorter trips, more of them, to balance many UAVs."""
    reach = fleet.reach()
    depot = np.hypot(*(fleet.coords_m - fleet.coords_m[0]).T)
    uavs = []
    for i, u in enumerate(fleet.uavs):
        need = 2.0 * depot + fleet.hover_m(i)
        served = reach[i].copy()
        served[0] = False
        range_m = fleet.energy(i).max_trip_distance_m
        floor = float(need[served].max()) / range_m if served.any() else 0.0
        f = min(1.0, max(factor, floor * (1.0 + 1e-6)))
        soc_min = 1.0 - f * (1.0 - u.uav.soc_min)
        uavs.append(FleetUav(u.id, dataclasses.replace(u.uav, soc_min=soc_min), u.start))
    return dataclasses.replace(fleet, uavs=tuple(uavs))


def _capped_candidates(
    fleet: FleetInstance, scheduler: _Scheduler, budget: Budget
) -> list[tuple[str, _State]]:
    """LPT schedules of Clarke-Wright trips planned with shorter ranges (`CAP_FACTORS`), while the
    budget leaves time for the search (each costs about one Clarke-Wright run)."""
    if fleet.n_uavs < 2:
        return []
    out = []
    classical, options = ClassicalPlanner(reason=None), PlanOptions(refine=False)
    c0, c1 = TIMING.cost_model_defaults.clarke_wright_ms
    expected_s = CAP_SAFETY * (c0 + c1 * fleet.n_points) / 1000.0  # a busy machine's Clarke-Wright
    variants = [(f"lpt-cap{factor:g}", capped_fleet(fleet, factor)) for factor in CAP_FACTORS]
    strongest = max(range(fleet.n_uavs), key=lambda i: fleet.energy(i).max_trip_distance_m)
    if len({_type_key(u.uav) for u in fleet.uavs}) > 1:  # mixed fleet: also the longest range's trips
        alike = tuple(dataclasses.replace(u, uav=fleet.uavs[strongest].uav) for u in fleet.uavs)
        variants.append(("lpt-longest", dataclasses.replace(fleet, uavs=alike)))
    for name, variant in variants:
        t0 = time.perf_counter()
        if not budget.unbounded and budget.left_s() < 2.0 * expected_s + CAP_MIN_LEFT_S:
            break
        try:
            trips = plan_trips(variant, classical, options, Budget.unlimited())
        except InstanceError:  # a cap the planner's instance checks refuse: skip it
            continue
        oriented = [tuple(scheduler.t.orient(t)) for t in trips]
        if all(any(scheduler.can(u, t) for u in range(fleet.n_uavs)) for t in oriented):
            out.append((name, scheduler.lpt(oriented)))
        expected_s = max(expected_s, time.perf_counter() - t0)
    return out


def plan_fleet(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget, search: bool = True
) -> FleetPlan:
    """Routes for every UAV within `budget`; every answer passes `evaluate_fleet`."""
    started = time.perf_counter()
    t0 = started
    trips = plan_trips(fleet, planner, options, budget.split(TRIP_SHARE[0 if fleet.n_uavs <= 2 else 1]))
    scheduler = _Scheduler(fleet)
    oriented = [tuple(scheduler.t.orient(t)) for t in trips]
    trips_ms = (time.perf_counter() - t0) * 1000.0
    t0 = time.perf_counter()
    candidates = [("lpt", scheduler.lpt(oriented)), ("round-robin", scheduler.round_robin(oriented))]
    candidates += _capped_candidates(fleet, scheduler, budget)
    scored = [(scheduler.cost(s)[0], name, s) for name, s in candidates]
    cost, name, state = min(scored, key=lambda x: x[0])
    stages = [Stage("trips", trips_ms, float(cost[0])), _stage(name, t0, cost)]
    strategy = f"trips+{name}"
    t_eval = time.perf_counter()
    naive = _dealt_routes(scheduler, oriented)
    naive_cost = evaluate_fleet(fleet, naive).cost
    t_eval = time.perf_counter() - t_eval
    if search and not budget.expired():
        t0 = time.perf_counter()
        deadline = budget.deadline if not budget.unbounded else time.perf_counter() + UNBOUNDED_SEARCH_S
        deadline -= 1.5 * t_eval + SEARCH_RESERVE_S  # the final check below
        state = scheduler.iterated_search(state, deadline, np.random.default_rng(options.seed))
        cost = scheduler.cost(state)[0]
        stages.append(_stage("search", t0, cost))
        strategy += "+search"
    routes = scheduler.routes(state)
    evaluation = evaluate_fleet(fleet, routes)  # raises on any broken rule: never expected
    if naive_cost < evaluation.cost:  # the trips dealt in turn, each UAV in the order dealt
        routes, cost, strategy = naive, naive_cost, "trips+round-robin"
    return FleetPlan(
        routes,
        cost,
        strategy,
        (time.perf_counter() - started) * 1000.0,
        budget.total_ms,
        stages,
        getattr(planner, "model", None),
    )


def _dealt_routes(scheduler: _Scheduler, trips) -> list[list[int]]:
    state = scheduler.round_robin(list(trips))
    routes = []
    for u in range(scheduler.fleet.n_uavs):
        route = [START_NODE, 0] if scheduler.has_start[u] else [0]
        for k in state.assign[u]:
            route.extend(state.trips[k])
            route.append(0)
        routes.append(route)
    return routes


def round_robin_plan(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget
) -> FleetPlan:
    """The naive split: plan one route, deal its trips out to the UAVs in turn (each UAV flies its
    trips in the order dealt, a UAV with a start goes home first)."""
    started = time.perf_counter()
    trips = plan_trips(fleet, planner, options, budget)
    routes = _dealt_routes(_Scheduler(fleet), [tuple(t) for t in trips])
    cost = evaluate_fleet(fleet, routes).cost
    return FleetPlan(
        routes,
        cost,
        "round-robin",
        (time.perf_counter() - started) * 1000.0,
        budget.total_ms,
        model=getattr(planner, "model", None),
    )
