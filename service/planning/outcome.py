"""What a planner's stages build up before it becomes a `PlanResult`: trips and their report."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import order_trips, trips_mission_time_s, trips_to_route
from service.inference.decoding import Decoded, best_order_mission_time_s
from service.inference.problems import RoutingBatch
from service.planning.result import CLASSICAL_MODEL, DecodingReport, ModelInfo, PlanResult, Stage
from service.timing import Budget

log = logging.getLogger("uav_route.planning")


def stage(name: str, t0: float, instance: Instance, trips, mission_s: float | None = None) -> Stage:
    """One stage that started at `t0` (perf_counter) and reached `trips`."""
    ms = (time.perf_counter() - t0) * 1000.0
    if mission_s is None:
        mission_s = best_order_mission_time_s(instance, trips_to_route(trips))
    return Stage(name, ms, mission_s)


@dataclass
class Outcome:
    """Trips found so far and how; `refined` trips are already ordered (refine orders them)."""

    trips: list[list[int]]
    strategy: str
    width: int | None = None
    truncated: bool = False
    refined: bool = False
    fallback: bool = False
    fallback_reason: str | None = None
    sectors: int | None = None
    reason: str | None = None  # why this route was chosen, when not the obvious answer
    stages: list[Stage] = field(default_factory=list)

    def refine(
        self, instance: Instance, refine_fn, budget: Budget, method: str, patience_s: float
    ) -> Outcome:
        """Refine the trips to the budget's deadline with `refine_fn` (the solvers' `refine`)."""
        if refine_fn is None or budget.expired():
            return self
        t0 = time.perf_counter()
        try:
            self.trips = refine_fn(
                instance, self.trips, budget.deadline, method=method, patience_s=patience_s
            )
        except (ArithmeticError, ValueError, RuntimeError) as err:
            # refinement only improves feasible trips: when a solver cannot take this instance
            # (extreme parameters overflow PyVRP's integer data), the unrefined trips stand
            log.warning("refinement failed, keeping the unrefined trips: %s: %s", type(err).__name__, err)
            self.reason = f"refinement was skipped: {type(err).__name__}"
            return self
        self.refined = True
        self.stages.append(
            stage("refine", t0, instance, self.trips, trips_mission_time_s(instance, self.trips))
        )
        return self

    def result(
        self, instance: Instance, started: float, budget: Budget, requested: str, model: ModelInfo, rescue
    ) -> PlanResult:
        """The ordered route and its report; `rescue()` gives classical trips should the route be
        infeasible (never expected: every stage keeps routes feasible)."""
        outcome = self
        trips = self.trips if self.refined else order_trips(instance, self.trips)
        route = trips_to_route(trips)
        problems = route_problems(instance, route)
        if problems:
            outcome = rescue(f"the planned route was infeasible: {'; '.join(problems)}")
            route = trips_to_route(order_trips(instance, outcome.trips))
        report = DecodingReport(
            strategy=outcome.strategy + ("+refine" if outcome.refined else ""),
            width=outcome.width,
            compute_ms=(time.perf_counter() - started) * 1000.0,
            budget_ms=budget.total_ms,
            refined=outcome.refined,
            fallback=outcome.fallback,
            fallback_reason=outcome.fallback_reason,
            requested=requested,
            truncated=outcome.truncated,
            stages=tuple(outcome.stages),
            sectors=outcome.sectors,
            reason=outcome.reason,
        )
        return PlanResult(route, report, CLASSICAL_MODEL if outcome.fallback else model)


def decoded_outcome(decoded: Decoded, batch: RoutingBatch) -> Outcome:
    """The outcome of a policy decoding of `batch` (its sectors counted when there are several)."""
    sectors = batch.groups if batch.groups > 1 else None
    return Outcome(decoded.trips, decoded.strategy, decoded.width, decoded.truncated, sectors=sectors)


def decoded_label(decoded: Decoded) -> str:
    return f"{decoded.strategy}:{decoded.width}" + (":truncated" if decoded.truncated else "")
