"""Fleet planning (PROBLEM.md section 7): trips from a single-UAV planner, scheduled on UAVs and pads.

1. Trips: any `Planner` plans the points as one UAV would (within a share of the budget). With
   UAVs of different ranges the points are planned in tiers: the shortest-range UAV type plans
   every point it can serve, the next type the points only it (or longer-range types) can serve...
   so every trip fits at least one UAV; a trip goes only to UAVs whose range it fits.
2. Schedule: longest-processing-time list scheduling (each trip, longest first, to the UAV whose
   finish would be earliest), and round-robin as a second start; more starts while the budget
   allows: Clarke-Wright trips with capped ranges (the even share of the trips' length among the
   UAVs, 0.5 and 0.7 of the range) and sweep trips (one angular sector per UAV), each scheduled
   longest first. The pads are simulated first come, first served
   (`service.core.fleet.simulate_pads`), each UAV flies its longest-recharge trip last (that
   recharge is free).
3. Local search to the deadline (`fleet_search`) from the best start, or with 0.1 s or more to go
   from the best two starts of different kinds, half the time each: move a trip to another UAV,
   swap two trips, split a trip in two for an idle UAV, move a point between trips, merge two
   trips, fly a trip straight from a UAV's start, shorten a trip's order; first improvement,
   critical UAV (the one finishing last) first; then kicks (random trip moves) and search again,
   keeping the best (iterated local search, seeded by `options.seed`). The objective is the
   fleet's (makespan, flight time) or (total time, makespan).

`round_robin_plan` is the naive baseline: one route, its trips dealt out in turn.

With several charging sites (section 8) `plan_fleet` is `fleet_sites.plan_fleet_sites`: trips per
site, a dynamic programme over the sites per UAV (landing sites, ferries), the same search.

Trips live in `fleet_trips`, the scheduling in `fleet_schedule`, the local search in
`fleet_search`; this module is the planner entry (and re-exports `plan_trips`, `capped_fleet`).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from service.core.fleet import FleetInstance, evaluate_fleet
from service.core.instance import InstanceError
from service.planning.classical import ClassicalPlanner
from service.planning.fleet_schedule import Scheduler, State, better, dealt_routes
from service.planning.fleet_search import LocalSearch
from service.planning.fleet_sites import SiteSearch, plan_fleet_sites, plan_site_trips
from service.planning.fleet_trips import capped_fleet, plan_trips, sweep_trips, type_key
from service.planning.options import PlanOptions
from service.planning.planner import Planner
from service.planning.result import Stage
from service.timing import TIMING, Budget

__all__ = ["FleetPlan", "capped_fleet", "plan_fleet", "plan_trips", "round_robin_plan"]

CAP_FACTORS = (0.5, 0.7)  # trip ranges of the extra Clarke-Wright trip sets (fleets of 2 and more)
EVEN_CAPS, EVEN_CAP_STEP = 4, 1.5  # extra trip ranges below CAP_FACTORS: even_cap_factor x 1.5^k
CAP_MIN_LEFT_S = 0.02  # the budget left over two expected runs to try one (the search's share)
CAP_SAFETY = 4.0  # the timing model's Clarke-Wright estimate times this (measured 3-4x under load)
SWEEP_OFFSETS = (0.0, 0.5)  # sweep starts, as fractions of one sector's angle
TWO_STARTS_MIN_S = 0.1  # search time from which the best two starts of different kinds are searched
TWO_STARTS_TRIPS_PER_UAV = 2  # ... when the best start has at most this many trips per UAV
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


def _stage(name: str, t0: float, cost) -> Stage:
    return Stage(name, (time.perf_counter() - t0) * 1000.0, float(cost[0]))


def even_cap_factor(fleet: FleetInstance, scheduler: Scheduler, trips) -> float:
    """The trip range, as a fraction of the shortest-range UAV's, at which the trips' summed length
    would be shared evenly by the fleet's UAVs, one trip each: for fleets with more UAVs than
    full-range trips."""
    summed_m = sum(scheduler.t.path_m(scheduler.t.xy[0], trip)[0] for trip in trips)
    shortest_m = min(fleet.energy(i).max_trip_distance_m for i in range(fleet.n_uavs))
    return summed_m / (fleet.n_uavs * shortest_m)


def _extra_starts(
    fleet: FleetInstance, scheduler: Scheduler, budget: Budget, trips
) -> list[tuple[str, State]]:
    """More starts for fleets of 2 and more, while the budget leaves time for the search, each an
    LPT schedule: Clarke-Wright trips with shorter ranges (`CAP_FACTORS`, and first
    `even_cap_factor` of the planner's `trips` times `EVEN_CAP_STEP`^k, k < `EVEN_CAPS`, where below
    them: capped trips return to the base more often, so the even share itself is often too short;
    a mixed fleet's longest-range trips), then sweep trips (`fleet_trips.sweep_trips`: one sector
    per UAV, at `SWEEP_OFFSETS` of a sector's angle; about two Clarke-Wright runs each)."""
    if fleet.n_uavs < 2:
        return []
    classical, options = ClassicalPlanner(reason=None), PlanOptions(refine=False)
    even = even_cap_factor(fleet, scheduler, trips)
    factors = [even * EVEN_CAP_STEP**k for k in range(EVEN_CAPS)]
    factors = [round(f, 3) for f in factors if f < min(CAP_FACTORS)] + list(CAP_FACTORS)
    variants = [(f"lpt-cap{factor:g}", capped_fleet(fleet, factor)) for factor in factors]
    strongest = max(range(fleet.n_uavs), key=lambda i: fleet.energy(i).max_trip_distance_m)
    if len({type_key(u.uav) for u in fleet.uavs}) > 1:  # mixed fleet: also the longest range's trips
        alike = tuple(dataclasses.replace(u, uav=fleet.uavs[strongest].uav) for u in fleet.uavs)
        variants.append(("lpt-longest", dataclasses.replace(fleet, uavs=alike)))
    makers = [
        (name, 1.0, partial(plan_trips, variant, classical, options, Budget.unlimited()))
        for name, variant in variants
    ]
    angle = 2.0 * np.pi / fleet.n_uavs
    makers += [
        (f"sweep{shift:g}", 2.0, partial(sweep_trips, fleet, fleet.n_uavs, shift * angle))
        for shift in SWEEP_OFFSETS
    ]
    c0, c1 = TIMING.cost_model_defaults.clarke_wright_ms
    run_s = CAP_SAFETY * (c0 + c1 * fleet.n_points) / 1000.0  # a busy machine's Clarke-Wright
    out = []
    for name, runs, make in makers:
        t0 = time.perf_counter()
        if not budget.unbounded and budget.left_s() < 2.0 * runs * run_s + CAP_MIN_LEFT_S:
            break
        try:
            made = make()
        except InstanceError:  # a cap the planner's instance checks refuse: skip it
            continue
        oriented = [tuple(scheduler.t.orient(t)) for t in made]
        if all(any(scheduler.can(u, t) for u in range(fleet.n_uavs)) for t in oriented):
            out.append((name, scheduler.lpt(oriented)))
        run_s = max(run_s, (time.perf_counter() - t0) / runs)
    return out


def _kind(name: str) -> str:
    """A start's kind: its name without the parameter (`lpt-cap0.5` and `lpt-cap0.7` are one kind)."""
    return name.rstrip("0123456789.")


def _search(scheduler: LocalSearch, ranked: list[tuple], deadline: float, seed: int) -> tuple[str, State]:
    """The iterated search from the best start, or, with `TWO_STARTS_MIN_S` or more to go and at most
    `TWO_STARTS_TRIPS_PER_UAV` trips per UAV in it, from the best two starts of different kinds with
    half the time each (with many trips per UAV the search gains with time; with few, the start's
    partition of the points decides); the better end and its start's name."""
    rng = np.random.default_rng(seed)
    firsts = [ranked[0]]
    kind = _kind(ranked[0][1])
    other = next((c for c in ranked[1:] if _kind(c[1]) != kind), None)
    flown = sum(1 for trip in ranked[0][2].trips if trip)
    few = flown <= TWO_STARTS_TRIPS_PER_UAV * scheduler.fleet.n_uavs  # the UAVs' partition is the question
    if other is not None and few and deadline - time.perf_counter() >= TWO_STARTS_MIN_S:
        firsts.append(other)
    ends = []
    for k, (_, name, state) in enumerate(firsts):
        share = (
            deadline if k + 1 == len(firsts) else time.perf_counter() + (deadline - time.perf_counter()) / 2
        )
        found = scheduler.iterated_search(state, share, rng)
        ends.append((scheduler.key(found), name, found))
    key, name, found = ends[0]
    for other_key, other_name, other_found in ends[1:]:
        if better(other_key, key):
            key, name, found = other_key, other_name, other_found
    return name, found


def plan_fleet(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget, search: bool = True
) -> FleetPlan:
    """Routes for every UAV within `budget`; every answer passes `evaluate_fleet`. With several
    charging sites (PROBLEM.md section 8) the plan is `fleet_sites.plan_fleet_sites`."""
    started = time.perf_counter()
    if fleet.sites:

        def base_plan(alone: FleetInstance, share: Budget) -> FleetPlan:
            return plan_fleet(alone, planner, options, share, search=True)

        routes, cost, strategy, timed, _ = plan_fleet_sites(
            fleet, planner, options, budget, search, base_plan
        )
        return FleetPlan(
            routes,
            cost,
            strategy,
            (time.perf_counter() - started) * 1000.0,
            budget.total_ms,
            [Stage(name, ms, float(value)) for name, ms, value in timed],
            getattr(planner, "model", None),
        )
    t0 = started
    trips = plan_trips(fleet, planner, options, budget.split(TRIP_SHARE[0 if fleet.n_uavs <= 2 else 1]))
    scheduler = LocalSearch(fleet)
    oriented = [tuple(scheduler.t.orient(t)) for t in trips]
    trips_ms = (time.perf_counter() - t0) * 1000.0
    t0 = time.perf_counter()
    candidates = [("lpt", scheduler.lpt(oriented)), ("round-robin", scheduler.round_robin(oriented))]
    candidates += _extra_starts(fleet, scheduler, budget, oriented)
    ranked = sorted(((scheduler.cost(s)[0], name, s) for name, s in candidates), key=lambda x: x[0])
    cost, name, state = ranked[0]
    stages = [Stage("trips", trips_ms, float(cost[0])), _stage(name, t0, cost)]
    strategy = f"trips+{name}"
    t_eval = time.perf_counter()
    naive = dealt_routes(scheduler, oriented)
    naive_cost = evaluate_fleet(fleet, naive).cost
    t_eval = time.perf_counter() - t_eval
    if search and not budget.expired():
        t0 = time.perf_counter()
        deadline = budget.deadline if not budget.unbounded else time.perf_counter() + UNBOUNDED_SEARCH_S
        deadline -= 1.5 * t_eval + SEARCH_RESERVE_S  # the final check below
        name, state = _search(scheduler, ranked, deadline, options.seed)
        cost = scheduler.cost(state)[0]
        stages.append(_stage("search", t0, cost))
        strategy = f"trips+{name}+search"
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


def round_robin_plan(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget
) -> FleetPlan:
    """The naive split: plan one route, deal its trips out to the UAVs in turn (each UAV flies its
    trips in the order dealt, a UAV with a start goes home first)."""
    started = time.perf_counter()
    if fleet.sites:
        trips = plan_site_trips(fleet, planner, options, budget)
        scheduler = SiteSearch(fleet)
        routes = scheduler.routes(scheduler.round_robin(trips))
    else:
        trips = plan_trips(fleet, planner, options, budget)
        routes = dealt_routes(Scheduler(fleet), [tuple(t) for t in trips])
    cost = evaluate_fleet(fleet, routes).cost
    return FleetPlan(
        routes,
        cost,
        "round-robin",
        (time.perf_counter() - started) * 1000.0,
        budget.total_ms,
        model=getattr(planner, "model", None),
    )
