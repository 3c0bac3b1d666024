"""Re-planning against the plan the UAV already flies: the answer is never worse than it, repaired.

A client re-planning in flight can send its current route (`PlanOptions.incumbent`, over this
request's indices: from -1 when the request has a start). The points it does not cover are
inserted at their cheapest feasible places (`service.solvers.insertion`), its trips ordered for
mission time; when that is shorter than the new plan, it is the answer (`strategy` "incumbent",
`reason` says so). Measured in the online benchmark: re-planning from scratch at every event
lost to "finish the plan, then plan the new points" on 14 of 20 missions, keeping the better of
the two won 19 of 20 (benchmarks/results/online).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.start import START_NODE
from service.core.trips import instance_route, order_trips, route_to_trips, trips_mission_time_s
from service.planning.result import PlanResult
from service.solvers.insertion import insert_missing
from service.timing import TIMING, Budget


def repaired_incumbent(instance: Instance, route) -> list[list[int]] | None:
    """The incumbent's trips with the missing points inserted and ordered; None when it cannot serve
    this request (it starts elsewhere, or its first trip does not begin with the committed points)."""
    route = [int(i) for i in route]
    if not route or (route[0] == START_NODE) != (instance.start is not None):
        return None
    trips = route_to_trips(route)
    if instance.start is not None:
        committed = list(instance.start.committed)
        if trips[0][: len(committed)] != committed:
            return None
    present = {p for trip in trips for p in trip}
    missing = [p for p in range(1, instance.n_points + 1) if p not in present]
    trips = order_trips(instance, insert_missing(instance, trips, missing))
    return trips if not route_problems(instance, instance_route(instance, trips)) else None


def keep_the_better(instance: Instance, result: PlanResult, incumbent) -> PlanResult:
    """`result`, or the repaired incumbent when that is shorter (with the reason)."""
    trips = repaired_incumbent(instance, incumbent)
    if trips is None:
        reason = "the incumbent route could not serve this request (another start or committed points)"
        return replace(result, decoding=replace(result.decoding, reason=result.decoding.reason or reason))
    planned_s = trips_mission_time_s(instance, route_to_trips(result.route))
    kept_s = trips_mission_time_s(instance, trips)
    if kept_s >= planned_s:
        return result
    reason = (
        f"the incumbent route, repaired ({kept_s:.1f} s), is shorter than the new plan ({planned_s:.1f} s)"
    )
    decoding = replace(result.decoding, strategy="incumbent", reason=reason)
    return PlanResult(instance_route(instance, trips), decoding, result.model)


def plan_against_incumbent(
    plan: Callable[[Budget], PlanResult], instance: Instance, budget: Budget, incumbent
) -> PlanResult:
    """`plan` within `budget` less the incumbent's repair time, then `keep_the_better`."""
    result = plan(budget.less_ms(TIMING.incumbent_repair.ms(instance.n_points)))
    return keep_the_better(instance, result, incumbent)
