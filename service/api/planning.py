"""The server's planners: chosen once at start-up, then asked for each request's checked plan.

The learned planner (`service.planning.learned.LearnedPlanner`) is used when it imports
and its model loads; otherwise start-up fails, or with `degraded_ok` the classical
planner serves and /readyz says not ready.
"""

from __future__ import annotations

import gc
import logging
from dataclasses import dataclass
from pathlib import Path

from service.api.errors import ApiError
from service.api.settings import Settings
from service.planning import ClassicalPlanner, ModelInfo, Planner
from service.timing import TIMING, Budget

log = logging.getLogger("uav_route.planning")


class PlannerUnavailableError(RuntimeError):
    """The learned planner cannot be used and degraded mode is off."""


@dataclass
class PlannerState:
    planner: Planner
    fallback: ClassicalPlanner
    ready: bool
    kind: str  # "learned" or "classical"
    reason: str | None  # why the learned planner is not serving
    model: ModelInfo


def resolve_model_dir(model_dir: Path) -> Path:
    """The directory holding manifest.json: model_dir itself, or its only exported subdirectory."""
    if (model_dir / "manifest.json").is_file() or not model_dir.is_dir():
        return model_dir
    exports = sorted(p.parent for p in model_dir.glob("*/manifest.json"))
    return exports[0] if len(exports) == 1 else model_dir


def load_planner(settings: Settings) -> PlannerState:
    """Load and warm up the planner once; raises PlannerUnavailableError unless degraded_ok."""
    reason: str | None = None
    try:
        from service.planning.learned import LearnedPlanner
    except ImportError as err:
        reason = f"the inference engine is not available ({err})"
    else:
        try:
            planner = LearnedPlanner.load(resolve_model_dir(settings.model_dir), settings.threads)
            planner.warm_up()
        except Exception as err:  # a missing or corrupt model: any error is a reason not to serve it
            reason = f"the model in {settings.model_dir} could not be loaded: {type(err).__name__}: {err}"
            reason = reason[:500]
        else:
            fallback = ClassicalPlanner()  # warmed up with the learned planner (one process)
            freeze_loaded_objects()
            return PlannerState(
                planner, fallback, ready=True, kind="learned", reason=None, model=planner.model
            )
    if not settings.degraded_ok:
        raise PlannerUnavailableError(
            f"cannot start: {reason}. Ship a model in the model directory (UAV_ROUTE_MODEL_DIR), "
            "or set UAV_ROUTE_DEGRADED_OK=true to serve Clarke-Wright routes and report not ready."
        )
    log.warning("serving in degraded mode with the classical planner: %s", reason)
    classical = ClassicalPlanner(reason=f"degraded mode: {reason}")
    classical.warm_up()
    return PlannerState(
        classical, classical, ready=False, kind="classical", reason=reason, model=classical.model
    )


def requested_budget_ms(latency_budget_ms: float | None, settings: Settings) -> float:
    """A request's `latency_budget_ms` (the server's default when absent); a 422 naming it when
    it is above the server's limit."""
    budget_ms = settings.default_budget_ms if latency_budget_ms is None else latency_budget_ms
    if budget_ms > settings.max_budget_ms:
        raise ApiError(
            422,
            f"latency_budget_ms: {budget_ms:g} ms is above this server's limit of {settings.max_budget_ms:g} ms",
            "budget_limit",
            "latency_budget_ms",
        )
    return budget_ms


def request_budget(budget_ms: float, started: float, n_points: int) -> Budget:
    """The planner's budget for a request that arrived at `started` (perf_counter) with `budget_ms`:
    it ends early enough for the feasibility re-check and the response (the timing model's
    `response_reserve`)."""
    return Budget.start(budget_ms, started).less_ms(TIMING.response_reserve.ms(n_points))


def freeze_loaded_objects() -> None:
    """Move everything allocated so far out of the garbage collector's reach: a full collection
    then no longer walks the loaded model (measured: a 15-22 ms pause inside a 10 ms request)."""
    gc.collect()
    gc.freeze()
