"""`uav-route solve`: one request planned in this process and answered as the API's response body."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from service import __version__
from service.api.convert import build_response, request_to_instance
from service.api.schemas import RouteRequest
from service.core.evaluate import evaluate_route
from service.core.trips import ordered_route
from service.planning import CLASSICAL_MODEL, DecodingReport, ModelInfo
from service.timing import Budget

DEFAULT_MODEL_DIR = Path(__file__).resolve().parents[2] / "checkpoints"
DEFAULT_BUDGET_MS = 200.0  # the server's default (service.api.settings.Settings.default_budget_ms)


class ModelNotServedError(RuntimeError):
    """An explicit decoding was asked for, and the model could not answer (`reason` says why)."""

    def __init__(self, decoding: str, reason: str | None):
        self.decoding = decoding
        self.reason = reason or "the planner fell back to Clarke-Wright"
        super().__init__(
            f"decoding={decoding} needs the learned model, which cannot serve this request: {self.reason}. "
            "Use --decoding auto to accept the classical fallback, or --solver cw."
        )


def default_model_dir() -> Path:
    return Path(os.environ.get("UAV_ROUTE_MODEL_DIR") or DEFAULT_MODEL_DIR)


def model_available(model_dir: str | Path | None = None) -> bool:
    """True when a manifest is there (the CLI's default solver is then the model)."""
    directory = Path(model_dir) if model_dir is not None else default_model_dir()
    return (directory / "manifest.json").is_file() or (directory / "policy" / "manifest.json").is_file()


def solve_classical(payload: dict[str, Any], solver: str, time_limit_ms: float | None) -> dict[str, Any]:
    """Parse, solve with a classical solver ("cw", "ortools", "pyvrp"), evaluate, answer."""
    from service.solvers import solve

    request = RouteRequest.model_validate(payload)
    if request.uavs is not None:  # a fleet: Clarke-Wright trips (refined), scheduled on the UAVs
        from service.api.fleet import solve_fleet
        from service.planning import ClassicalPlanner

        if solver != "cw":
            raise ValueError(f"a fleet request (`uavs`) is solved with --solver model or cw, not {solver}")
        return solve_fleet(request, ClassicalPlanner(reason=None), time_limit_ms or DEFAULT_BUDGET_MS)
    parsed = request_to_instance(request)
    budget_ms = time_limit_ms if time_limit_ms is not None else request.latency_budget_ms
    start = time.perf_counter()
    route = ordered_route(parsed.instance, solve(parsed.instance, solver, budget_ms, seed=request.seed or 0))
    evaluation = evaluate_route(parsed.instance, route)
    compute_ms = (time.perf_counter() - start) * 1000.0
    strategy = "clarke-wright" if solver == "cw" else solver
    model = CLASSICAL_MODEL if solver == "cw" else ModelInfo(f"classical-{solver}", __version__)
    report = DecodingReport(strategy=strategy, compute_ms=compute_ms, budget_ms=budget_ms)
    return build_response(parsed.instance, parsed.frame, evaluation, report.to_dict(), model.to_dict())


def solve_with_model(
    payload: dict[str, Any],
    *,
    model_dir: str | Path | None = None,
    threads: int = 1,
    decoding: str | None = None,
    budget_ms: float | None = None,
    samples: int | None = None,
    beam_width: int | None = None,
    refine: bool | None = None,
) -> dict[str, Any]:
    """Plan `payload` with the model; flags given here override the request's own fields.

    Raises pydantic.ValidationError / InstanceError for a bad request, ModelLoadError for a bad model,
    ModelNotServedError when an explicit decoding (not `auto`) was asked and the classical fallback
    answered instead of the model (e.g. fewer task points than the policy was trained on).
    """
    from service.planning.learned import LearnedPlanner

    overrides = {"decoding": decoding, "latency_budget_ms": budget_ms, "samples": samples}
    overrides |= {"beam_width": beam_width, "refine": refine}
    merged = {**payload, **{k: v for k, v in overrides.items() if v is not None}}
    request = RouteRequest.model_validate(merged)
    parsed = request_to_instance(request) if request.uavs is None else None
    planner = LearnedPlanner.load(model_dir if model_dir is not None else default_model_dir(), threads)
    if request.decoding == "auto":
        planner.warm_up()  # the cost model `auto` plans with is measured on this process
    budget_ms = request.latency_budget_ms if request.latency_budget_ms is not None else DEFAULT_BUDGET_MS
    if parsed is None:  # a fleet (PROBLEM.md section 7)
        from service.api.fleet import solve_fleet

        return solve_fleet(request, planner, budget_ms)
    result = planner.plan(parsed.instance, parsed.options, Budget.start(budget_ms))
    if result.decoding.fallback and request.decoding != "auto":
        raise ModelNotServedError(request.decoding, result.decoding.fallback_reason)
    evaluation = evaluate_route(parsed.instance, result.route)
    return build_response(
        parsed.instance, parsed.frame, evaluation, result.decoding.to_dict(), result.model.to_dict()
    )
