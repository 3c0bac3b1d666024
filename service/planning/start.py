"""Planning from a start state: any planner plans the free points from the base, then the first
trip is chosen from where the UAV is (`service.solvers.first_trip`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import order_trips, route_to_trips, trips_mission_time_s, trips_to_route
from service.planning.result import DecodingReport, PlanResult, Stage
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.first_trip import attach_first_trip, base_problem
from service.timing import TIMING, Budget

BasePlan = Callable[[Instance, Budget], PlanResult]


def plan_from_start(plan_base: BasePlan, instance: Instance, budget: Budget, requested: str) -> PlanResult:
    """`plan_base` routes the uncommitted points at the base within what `budget` leaves after the
    first trip's choice; the result flies the committed points, the chosen first trip, the rest."""
    started = time.perf_counter()
    base = base_problem(instance)
    if base is None:  # every point is committed: fly them and go home
        route = trips_to_route([list(instance.start.committed)], from_start=True)
        report = DecodingReport("committed", (time.perf_counter() - started) * 1000.0, budget.total_ms)
        return PlanResult(route, replace(report, requested=requested))
    result = plan_base(base.instance, budget.less_ms(TIMING.first_trip_attach.ms(instance.n_points)))
    t0 = time.perf_counter()
    trips = order_trips(instance, attach_first_trip(instance, base.to_original(route_to_trips(result.route))))
    route = trips_to_route(trips, from_start=True)
    problems = route_problems(instance, route)
    reason = None
    if problems:  # never expected: the first trip is checked as it is built
        reason = (
            f"the planned route from the start was infeasible ({'; '.join(problems)[:200]}): Clarke-Wright"
        )
        trips = order_trips(
            instance, attach_first_trip(instance, base.to_original(clarke_wright_trips(base.instance)))
        )
        route = trips_to_route(trips, from_start=True)
    stage = Stage("first-trip", (time.perf_counter() - t0) * 1000.0, trips_mission_time_s(instance, trips))
    decoding = replace(
        result.decoding,
        compute_ms=(time.perf_counter() - started) * 1000.0,
        budget_ms=budget.total_ms,
        stages=(*result.decoding.stages, stage),
        reason=reason or result.decoding.reason,
    )
    return PlanResult(route, decoding, result.model)
