"""Planning with an independent re-check: the route is evaluated by the core evaluator, and a
planner that fails, or returns a route the evaluator rejects, is replaced by the classical one."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from service.core.evaluate import InfeasibleRouteError, RouteEvaluation, evaluate_route
from service.core.instance import Instance, InstanceError
from service.planning.classical import ClassicalPlanner
from service.planning.options import PlanOptions
from service.planning.planner import Planner
from service.planning.result import DecodingReport, ModelInfo
from service.timing import Budget

log = logging.getLogger("uav_route.planning")


@dataclass(frozen=True)
class CheckedPlan:
    """An evaluated route, its report and model; `fallback_cause` says why the classical planner
    answered in place of the one asked ("degraded", "infeasible_route", "planner_error")."""

    evaluation: RouteEvaluation
    decoding: DecodingReport
    model: ModelInfo
    fallback_cause: str | None = None

    @property
    def figures_finite(self) -> bool:
        """False when extreme (but individually valid) parameters overflow some reported figure."""
        evaluation, legs = self.evaluation, self.evaluation.legs
        scalars = [evaluation.distance_m, evaluation.flight_time_s, evaluation.hover_charge_time_s]
        scalars += [evaluation.final_recharge_s]
        arrays = (legs.distance_m, legs.flight_s, legs.soc_depart, legs.soc_arrive, legs.harvested_j)
        return bool(np.all(np.isfinite(scalars)) and all(np.all(np.isfinite(a)) for a in arrays))


def plan_checked(
    planner: Planner, fallback: ClassicalPlanner, instance: Instance, options: PlanOptions, budget: Budget
) -> CheckedPlan:
    """Plan, then re-check the route with the core evaluator; never returns an infeasible route."""
    degraded = planner is fallback
    try:
        result = planner.plan(instance, options, budget)
        evaluation = evaluate_route(instance, list(result.route))
    except InstanceError:
        raise
    except InfeasibleRouteError as err:
        if degraded:
            raise
        reason = f"the planner's route failed the feasibility check: {str(err)[:300]}"
        cause = "infeasible_route"
    except Exception as err:
        if degraded:
            raise
        log.exception("the planner failed; falling back to Clarke-Wright")
        reason = f"the planner failed: {type(err).__name__}"
        cause = "planner_error"
    else:
        return CheckedPlan(evaluation, result.decoding, result.model, "degraded" if degraded else None)
    log.warning("falling back to Clarke-Wright (n=%d): %s", instance.n_points, reason)
    result = fallback.plan(instance, options, budget, reason=reason)
    return CheckedPlan(evaluate_route(instance, result.route), result.decoding, result.model, cause)
