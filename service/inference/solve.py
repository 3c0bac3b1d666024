"""`uav-route solve --solver model`: one request through the learned planner, printed as the API response."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

DEFAULT_MODEL_DIR = Path(__file__).resolve().parents[2] / "checkpoints"
DEFAULT_BUDGET_MS = 200.0  # the server's default (service.api.settings.Settings.default_budget_ms)


def default_model_dir() -> Path:
    return Path(os.environ.get("UAV_ROUTE_MODEL_DIR") or DEFAULT_MODEL_DIR)


def model_available(model_dir: str | Path | None = None) -> bool:
    """True when a manifest is there (the CLI's default solver is then the model)."""
    directory = Path(model_dir) if model_dir is not None else default_model_dir()
    return (directory / "manifest.json").is_file() or (directory / "policy" / "manifest.json").is_file()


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

    Raises pydantic.ValidationError / InstanceError for a bad request, ModelLoadError for a bad model.
    """
    from service.api.convert import build_response, request_to_instance
    from service.api.schemas import RouteRequest
    from service.core.evaluate import evaluate_route
    from service.inference.planner import RoutePlanner

    overrides = {"decoding": decoding, "latency_budget_ms": budget_ms, "samples": samples}
    overrides |= {"beam_width": beam_width, "refine": refine}
    merged = {**payload, **{k: v for k, v in overrides.items() if v is not None}}
    request = RouteRequest.model_validate(merged)
    parsed = request_to_instance(request)
    planner = RoutePlanner.load(model_dir if model_dir is not None else default_model_dir(), threads)
    if request.decoding == "auto":
        planner.warm_up()  # the cost model `auto` plans with is measured on this process
    budget = request.latency_budget_ms if request.latency_budget_ms is not None else DEFAULT_BUDGET_MS
    result = planner.plan(parsed, request, budget)
    return build_response(
        parsed, evaluate_route(parsed.instance, result.route), result.decoding, result.model
    )
