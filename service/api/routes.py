"""HTTP endpoints: POST /route, GET /healthz, /readyz, /metrics."""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import time
from dataclasses import dataclass
from functools import partial
from typing import Annotated, Any, Literal

import anyio
import anyio.to_thread
import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse, Response
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from pydantic import ValidationError

from service.api.convert import ParsedRequest, build_response, request_to_instance, unusable_field
from service.api.errors import ApiError, from_instance_error, from_validation_error, unusable_parameters
from service.api.exports import FORMAT_MEDIA_TYPES, check_export_fields, render_body
from service.api.fleet import route_fleet
from service.api.intake import check_content_type, read_body
from service.api.metrics import Metrics, strategy_label
from service.api.planning import PlannerState, request_budget, requested_budget_ms
from service.api.schemas import ErrorBody, Readiness, RouteRequest
from service.api.settings import Settings
from service.cancellation import CancelToken, cancel_scope
from service.core.instance import InstanceError
from service.planning import plan_checked
from service.solvers.uncut_pace import UNCUT_PACE

log = logging.getLogger("uav_route.routes")

OutputFormatName = Literal["json", "geojson", "plan", "wpl"]
ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody, "description": text}
    for code, text in {
        400: "Malformed JSON, or an output format this build cannot render",
        401: "API key missing or wrong (only when the server has one configured)",
        408: "The request body did not arrive in time",
        413: "Request body larger than the configured limit",
        415: "Content-Type is not JSON",
        422: "The request is invalid or cannot be routed; `field` and `point_indices` say where. "
        "Besides the schema, one cross-field rule: a geographic export (`format` geojson, plan or "
        "wpl, or `include_geojson`) of an x/y request needs `origin` (422 naming `origin`)",
        503: "The service has not finished starting",
    }.items()
}

bearer_scheme = HTTPBearer(
    auto_error=False,
    description="Only when the server is configured with UAV_ROUTE_API_KEY(_FILE): "
    "`Authorization: Bearer <key>`.",
)

router = APIRouter()


def get_planner_state(request: Request) -> PlannerState:
    state = getattr(request.app.state, "planner", None)
    if state is None:
        raise ApiError(503, "the service is starting: no planner loaded yet", "not_started")
    return state


async def require_api_key(
    request: Request,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
) -> None:
    """401 unless the bearer token equals the configured key (constant-time comparison)."""
    expected: bytes | None = request.app.state.api_key
    if expected is None:
        return
    supplied = credentials.credentials.encode("utf-8") if credentials is not None else b""
    # equal-length digests: the comparison's time does not depend on the key's length either
    digests = (hashlib.sha256(supplied).digest(), hashlib.sha256(expected).digest())
    if credentials is None or not hmac.compare_digest(*digests):
        raise ApiError(
            401,
            "a valid API key is required: send the header `Authorization: Bearer <key>`",
            "unauthorized",
            field="Authorization",
            headers={"WWW-Authenticate": "Bearer"},
        )


PlannerDep = Annotated[PlannerState, Depends(get_planner_state)]
ApiKeyDep = Annotated[None, Depends(require_api_key)]


@dataclass(frozen=True)
class RouteOutcome:
    content: bytes
    media_type: str
    strategy: str


CLIENT_CLOSED = 499  # the client closed the connection before the answer (nginx's convention)


def route_sync(
    raw: bytes,
    fmt: str,
    state: PlannerState,
    settings: Settings,
    metrics: Metrics,
    started: float,
    cancel: CancelToken | None = None,
    uav_id: str | None = None,
) -> RouteOutcome:
    """Everything CPU-bound for one request, run in one worker thread: parse, plan, check, render.
    `uav_id` picks the fleet UAV whose mission a plan or wpl export is.

    Runs inside `cancel`'s scope: the planner's loops stop soon after the client disconnects.
    """
    if cancel is not None and cancel.cancelled:  # gone while queued for a planning slot
        raise _client_closed()
    # extreme parameters are refused below, not warned about
    with np.errstate(all="ignore"), cancel_scope(cancel):
        return _route(raw, fmt, state, settings, metrics, started, uav_id)


def _client_closed() -> ApiError:
    return ApiError(CLIENT_CLOSED, "the client closed the connection before the answer", "client_closed")


async def _cancel_on_disconnect(request: Request, cancel: CancelToken) -> None:
    """Cancel the request's planning when the client disconnects (the body is already read)."""
    while True:
        message = await request.receive()
        if message["type"] == "http.disconnect":
            cancel.cancel("the client disconnected")
            return
        await anyio.sleep(0.01)  # not expected after the body; never spin


async def plan_while_connected(request: Request, work, cancel: CancelToken) -> RouteOutcome:
    """Run `work` in a worker thread (a planning slot); cancel its planning when the client
    disconnects (a 499), or when this request itself is cancelled (uvicorn's shutdown timeout)."""
    outcome: RouteOutcome | None = None
    error: Exception | None = None
    async with anyio.create_task_group() as group:
        group.start_soon(_cancel_on_disconnect, request, cancel)
        try:
            outcome = await anyio.to_thread.run_sync(work, limiter=request.app.state.limiter)
        except anyio.get_cancelled_exc_class():
            cancel.cancel("the request was cancelled")  # the thread would run on: stop its planning
            raise
        except Exception as err:  # re-raised below, outside the task group (no ExceptionGroup)
            error = err
        finally:
            group.cancel_scope.cancel()
    if cancel.cancelled:
        log.info("client disconnected from POST /route; its planning was cancelled")
        raise _client_closed()
    if error is not None:
        raise error
    assert outcome is not None
    return outcome


def _route(
    raw: bytes,
    fmt: str,
    state: PlannerState,
    settings: Settings,
    metrics: Metrics,
    started: float,
    uav_id: str | None = None,
) -> RouteOutcome:
    try:
        request = RouteRequest.model_validate_json(raw)
    except ValidationError as err:
        raise from_validation_error(err) from None
    if request.uavs is not None:  # a fleet (PROBLEM.md section 7): service.api.fleet answers it
        content, strategy = route_fleet(request, fmt, state, settings, started, uav_id)
        media_type = FORMAT_MEDIA_TYPES.get(fmt, "application/json")
        return RouteOutcome(content, media_type, strategy_label(strategy))
    if uav_id is not None:
        raise ApiError(
            422,
            "uav_id: picks a UAV of a fleet request (`uavs`); this request has one `uav`",
            "format_input",
            "uav_id",
        )
    parsed = _parsed(request, settings)
    check_export_fields(fmt, request, parsed)
    budget_ms = requested_budget_ms(request.latency_budget_ms, settings)
    budget = request_budget(budget_ms, started, parsed.instance.n_points)
    try:
        checked = plan_checked(state.planner, state.fallback, parsed.instance, parsed.options, budget)
    except InstanceError as err:
        raise from_instance_error(err) from None
    if not checked.figures_finite:
        raise ApiError(
            422,
            "the uav/charger parameters overflow the reported figures (non-finite times or energies)",
            "invalid_instance",
            "uav",
        )
    decoding = checked.decoding
    report = decoding.to_dict()
    report["wall_ms"] = WALL_MS_PLACEHOLDER  # set once the body is serialised
    body = build_response(parsed.instance, parsed.frame, checked.evaluation, report, checked.model.to_dict())
    strategy = strategy_label(decoding.strategy)
    if request.include_geojson:
        body["geojson"] = json.loads(render_body("geojson", body, parsed)[0])
    if fmt == "json":
        content, wall_ms = _json_with_wall_ms(body, budget)
        media_type = "application/json"
    else:
        content, media_type = render_body(fmt, body, parsed)
        wall_ms = budget.elapsed_ms()

    metrics.instance_points.observe(parsed.instance.n_points)
    metrics.inference_duration.labels(strategy=strategy).observe(decoding.compute_ms / 1000.0)
    if wall_ms > budget_ms:  # the caller's budget, counted from the request's arrival
        metrics.budget_misses.labels(strategy=strategy).inc()
    metrics.pyvrp_uncut_pace.set(UNCUT_PACE.pace)
    costs = getattr(state.planner, "costs", None)
    if costs is not None:
        metrics.cost_model_pace.set(costs.pace)
        metrics.cost_model_speed.set(costs.speed)
    cause = checked.fallback_cause or ("planner" if decoding.fallback else None)
    if cause is not None:
        metrics.fallbacks.labels(cause=cause).inc()
    return RouteOutcome(content, media_type, strategy)


def _parsed(request: RouteRequest, settings: Settings) -> ParsedRequest:
    try:
        return request_to_instance(request, max_points=settings.max_points)
    except InstanceError as err:
        raise from_instance_error(err) from None
    except (ValueError, ArithmeticError) as err:
        log.info("request parameters rejected: %s", err)
        raise unusable_parameters(unusable_field(request)) from None


WALL_MS_PLACEHOLDER = -1.0  # a value no measurement takes; serialised as `"wall_ms": -1.0`


def _json_with_wall_ms(body: dict[str, Any], budget) -> tuple[bytes, float]:
    """The JSON body with `decoding.wall_ms`: the server's time from the request's arrival to this
    body being ready, serialisation included (measured after it, then written into it)."""
    content = json.dumps(body, allow_nan=False).encode("utf-8")
    wall_ms = round(budget.elapsed_ms(), 3)
    # Only the key can match: a client's string would have its quotes escaped in the JSON.
    return content.replace(b'"wall_ms": -1.0', b'"wall_ms": ' + repr(wall_ms).encode(), 1), wall_ms


ROUTE_REQUEST_BODY = {
    "required": True,
    "description": "One routing request (docs/API.md). Strict: no string/boolean coercion, no NaN/Infinity.",
    "content": {"application/json": {"schema": {"$ref": "#/components/schemas/RouteRequest"}}},
}


@router.post(
    "/route",
    summary="Plan a feasible route for one UAV",
    response_class=Response,
    responses={
        200: {
            "description": "A feasible route; `format` picks the representation",
            "content": {
                "application/json": {  # the route (format=json), or a QGroundControl plan (format=plan)
                    "schema": {
                        "oneOf": [
                            {"$ref": "#/components/schemas/RouteResponse"},
                            {"$ref": "#/components/schemas/QgcPlan"},
                            {"$ref": "#/components/schemas/FleetResponse"},
                        ]
                    }
                },
                "application/geo+json": {"schema": {"type": "object"}},
                "text/plain": {"schema": {"type": "string"}},
            },
        },
        **ERROR_RESPONSES,
    },
    openapi_extra={"requestBody": ROUTE_REQUEST_BODY},
)
async def post_route(
    request: Request,
    state: PlannerDep,
    _auth: ApiKeyDep,
    format: Annotated[
        OutputFormatName,
        Query(description="json (default), geojson, plan (QGroundControl) or wpl (QGC waypoint list)"),
    ] = "json",
    uav_id: Annotated[
        str | None,
        Query(
            description="a fleet request's plan or wpl export: the id of the UAV whose mission it is "
            "(needed with more than one UAV)"
        ),
    ] = None,
) -> Response:
    # The budget is the caller's: it counts from the request's arrival in the app (the metrics
    # middleware's clock, before routing and the body's read and parse).
    started = getattr(request.state, "arrived", None) or time.perf_counter()
    settings: Settings = request.app.state.settings
    check_content_type(request)
    raw = await read_body(request, settings.max_body_bytes, settings.body_timeout_s)
    cancel = CancelToken()
    metrics = request.app.state.metrics
    work = partial(route_sync, raw, format, state, settings, metrics, started, cancel, uav_id)
    outcome = await plan_while_connected(request, work, cancel)
    request.state.strategy = outcome.strategy
    return Response(outcome.content, media_type=outcome.media_type)


@router.get("/healthz", summary="Liveness: the process answers")
async def healthz() -> dict[str, str]:
    return {"status": "ok"}


@router.get(
    "/readyz",
    summary="Readiness: the learned model is loaded and warmed up",
    responses={
        200: {"model": Readiness},
        503: {
            "model": Readiness,
            "description": "Not ready: starting, or serving the classical fallback only",
        },
    },
)
async def readyz(request: Request) -> JSONResponse:
    state: PlannerState | None = getattr(request.app.state, "planner", None)
    if state is None:
        return JSONResponse({"status": "starting", "planner": None, "model": None, "reason": None}, 503)
    body = {
        "status": "ready" if state.ready else "not_ready",
        "planner": state.kind,
        "model": state.model.to_dict(),
        "reason": state.reason,
    }
    return JSONResponse(body, status_code=200 if state.ready else 503)


@router.get(
    "/metrics",
    summary="Prometheus metrics (text exposition format)",
    response_class=Response,
    responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}},
)
async def metrics(request: Request) -> Response:
    content, media_type = request.app.state.metrics.render()
    return Response(content, media_type=media_type)
