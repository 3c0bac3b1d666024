"""Choosing the route planner at start-up, and planning with a feasibility re-check.

The learned planner (service.inference.planner.RoutePlanner) is used when it imports and
its model loads; otherwise start-up fails, or with `degraded_ok` the classical planner
serves and /readyz says not ready. Every route is re-checked with the core evaluator;
a route that fails it, or a planner that raises, falls back to Clarke-Wright.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from service.api.convert import ParsedRequest
from service.api.fallback import ClassicalPlanner
from service.api.schemas import RouteRequest
from service.api.settings import Settings
from service.core.evaluate import InfeasibleRouteError, RouteEvaluation, evaluate_route
from service.core.instance import InstanceError

log = logging.getLogger("uav_route.planning")

DECODING_DEFAULTS: dict[str, Any] = {
    "strategy": "unknown",
    "width": None,
    "compute_ms": 0.0,
    "budget_ms": None,
    "refined": False,
    "fallback": False,
    "fallback_reason": None,
}


class Planner(Protocol):
    def warm_up(self) -> None: ...

    def plan(self, parsed: ParsedRequest, request: RouteRequest, budget_ms: float) -> Any: ...


class PlannerUnavailableError(RuntimeError):
    """The learned planner cannot be used and degraded mode is off."""


@dataclass
class PlannerState:
    planner: Planner
    fallback: ClassicalPlanner
    ready: bool
    kind: str  # "learned" or "classical"
    reason: str | None  # why the learned planner is not serving
    model: dict[str, Any]


def resolve_model_dir(model_dir: Path) -> Path:
    """The directory holding manifest.json: model_dir itself, or its only exported subdirectory."""
    if (model_dir / "manifest.json").is_file() or not model_dir.is_dir():
        return model_dir
    exports = sorted(p.parent for p in model_dir.glob("*/manifest.json"))
    return exports[0] if len(exports) == 1 else model_dir


def _model_dict(planner: Any) -> dict[str, Any]:
    """The planner's {name, version, sha256}, from whichever attribute it offers."""
    for attribute in ("model_info", "info", "model"):
        value = getattr(planner, attribute, None)
        if isinstance(value, Mapping):
            return dict(value)
        nested = getattr(value, "info", None)
        if isinstance(nested, Mapping):
            return dict(nested)
    return {}


def load_planner(settings: Settings) -> PlannerState:
    """Load and warm up the planner once; raises PlannerUnavailableError unless degraded_ok."""
    reason: str | None = None
    try:
        from service.inference.planner import RoutePlanner
    except ImportError as err:
        reason = f"the inference engine is not available ({err})"
    else:
        try:
            model_dir = resolve_model_dir(settings.model_dir)
            planner = RoutePlanner.load(model_dir, settings.threads)
            planner.warm_up()
        except Exception as err:  # a missing or corrupt model: any error is a reason not to serve it
            reason = f"the model in {settings.model_dir} could not be loaded: {type(err).__name__}: {err}"
            reason = reason[:500]
        else:
            model = _model_dict(planner)
            fallback = ClassicalPlanner()
            fallback.warm_up()
            return PlannerState(planner, fallback, ready=True, kind="learned", reason=None, model=model)
    if not settings.degraded_ok:
        raise PlannerUnavailableError(
            f"cannot start: {reason}. Ship a model in the model directory (UAV_ROUTE_MODEL_DIR), "
            "or set UAV_ROUTE_DEGRADED_OK=true to serve Clarke-Wright routes and report not ready."
        )
    log.warning("serving in degraded mode with the classical planner: %s", reason)
    classical = ClassicalPlanner(reason=f"degraded mode: {reason}")
    classical.warm_up()
    return PlannerState(
        classical, classical, ready=False, kind="classical", reason=reason, model=classical.model_info
    )


@dataclass(frozen=True)
class CheckedPlan:
    evaluation: RouteEvaluation
    decoding: dict[str, Any]
    model: dict[str, Any]
    fallback_cause: str | None = None  # "degraded", "infeasible_route" or "planner_error"


def figures_finite(evaluation: RouteEvaluation) -> bool:
    """False when extreme (but individually valid) parameters overflow some reported figure."""
    legs = evaluation.legs
    scalars = [evaluation.distance_m, evaluation.flight_time_s, evaluation.hover_charge_time_s]
    scalars += [evaluation.final_recharge_s]
    arrays = (legs.distance_m, legs.flight_s, legs.soc_depart, legs.soc_arrive, legs.harvested_j)
    return bool(np.all(np.isfinite(scalars)) and all(np.all(np.isfinite(a)) for a in arrays))


def planner_budget_ms(budget_ms: float, elapsed_ms: float, n_points: int) -> float:
    """What the planner may spend: the request's budget less the time already gone (body, parsing,
    queueing) and a reserve for the feasibility re-check and the response (~12 us a point)."""
    reserve_ms = 1.0 + 0.012 * n_points
    return max(1.0, budget_ms - elapsed_ms - reserve_ms)


def plan_checked(
    state: PlannerState,
    parsed: ParsedRequest,
    request: RouteRequest,
    budget_ms: float,
    planner_budget: float | None = None,
) -> CheckedPlan:
    """Plan, then re-check the route with the core evaluator; never returns an infeasible route.

    `budget_ms` is the request's budget (reported); `planner_budget` what the planner may spend.
    """
    planner_budget = budget_ms if planner_budget is None else planner_budget
    reason: str | None = None
    cause = "planner_error"
    try:
        result = state.planner.plan(parsed, request, planner_budget)
        evaluation = evaluate_route(parsed.instance, list(result.route))
    except InstanceError:
        raise
    except InfeasibleRouteError as err:
        if state.planner is state.fallback:
            raise
        reason = f"the planner's route failed the feasibility check: {str(err)[:300]}"
        cause = "infeasible_route"
    except Exception as err:
        if state.planner is state.fallback:
            raise
        log.exception("the planner failed; falling back to Clarke-Wright")
        reason = f"the planner failed: {type(err).__name__}"
    else:
        decoding = {**DECODING_DEFAULTS, **dict(result.decoding), "budget_ms": budget_ms}
        degraded = "degraded" if state.planner is state.fallback else None
        return CheckedPlan(evaluation, decoding, dict(result.model or state.model), degraded)
    log.warning("falling back to Clarke-Wright (n=%d): %s", parsed.instance.n_points, reason)
    result = state.fallback.plan(parsed, request, budget_ms, reason=reason)
    evaluation = evaluate_route(parsed.instance, result.route)
    return CheckedPlan(evaluation, {**DECODING_DEFAULTS, **result.decoding}, dict(result.model), cause)
