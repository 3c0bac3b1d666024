"""The map page: GET / (service/web/index.html), GET /web/{file}, and POST /web/export.

The page is self-contained (no CDN, no tile server): it posts to POST /route to solve, and
downloads the GeoJSON / .plan / .waypoints files of the route it shows from POST /web/export,
which re-evaluates that exact route (no new solve, so the files match the map) and renders it
with service.formats; for a fleet, the routes of every UAV (the fleet's GeoJSON, or one UAV's
mission by `uav_id`). These endpoints serve the page only and stay out of the OpenAPI schema.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

import anyio.to_thread
from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import FileResponse, Response
from pydantic import ValidationError

from service.api.convert import build_response, request_to_instance, unusable_field
from service.api.errors import ApiError, from_instance_error, from_validation_error, unusable_parameters
from service.api.routes import require_api_key
from service.api.schemas import RouteRequest
from service.core.evaluate import InfeasibleRouteError, evaluate_route
from service.core.instance import InstanceError

WEB_DIR = Path(__file__).resolve().parents[1] / "web"
MEDIA_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".svg": "image/svg+xml",
}
EXPORT_FILES = {"geojson": "route.geojson", "plan": "route.plan", "wpl": "route.waypoints"}

router = APIRouter(include_in_schema=False)


def _web_file(name: str) -> Path:
    """A file directly in service/web/ (no sub-paths, no dot files), else 404."""
    if "/" in name or "\\" in name or name.startswith(".") or Path(name).suffix not in MEDIA_TYPES:
        raise ApiError(404, f"no such file: /web/{name}", "not_found")
    path = WEB_DIR / name
    if not path.is_file():
        raise ApiError(404, f"no such file: /web/{name}", "not_found")
    return path


@router.get("/")
async def index() -> FileResponse:
    return FileResponse(_web_file("index.html"), media_type=MEDIA_TYPES[".html"])


@router.get("/web/{name}")
async def web_file(name: str) -> FileResponse:
    path = _web_file(name)
    return FileResponse(path, media_type=MEDIA_TYPES[path.suffix])


def export_sync(raw: bytes, fmt: str, max_points: int) -> tuple[bytes, str, str]:
    """Parse {request, route, decoding?, model?}, evaluate the route as given, render it: the bytes,
    media type and file name. A fleet request (`uavs`) comes with `routes` (one per UAV) and, for
    plan and wpl, `uav_id` (`service.api.fleet.export_given_routes`)."""
    try:
        payload = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as err:
        raise ApiError(400, f"malformed JSON: {err}", "malformed_json") from None
    if not isinstance(payload, dict) or not isinstance(payload.get("request"), dict):
        raise ApiError(
            422, "the body must be an object with `request` (the POST /route body) and `route`", "validation"
        )
    extra = set(payload) - {"request", "route", "routes", "uav_id", "decoding", "model"}
    if extra:
        raise ApiError(422, f"unknown fields: {sorted(extra)}", "validation", sorted(extra)[0])
    if payload["request"].get("uavs") is not None:
        return _export_fleet(payload, fmt, max_points)
    route = payload.get("route")
    if not (isinstance(route, list) and route and all(type(i) is int for i in route)):
        raise ApiError(422, "`route` must be a non-empty list of integer indices", "validation", "route")
    try:
        request = RouteRequest.model_validate_json(json.dumps(payload["request"]))
    except ValidationError as err:
        raise from_validation_error(err, prefix=("request",)) from None
    try:
        parsed = request_to_instance(request, max_points=max_points)
    except InstanceError as err:
        raise from_instance_error(err) from None
    except (ValueError, ArithmeticError):
        raise unusable_parameters(unusable_field(request)) from None
    if len(route) > 2 * parsed.instance.n_points + 1:
        raise ApiError(422, "`route` is longer than any route of this request", "validation", "route")
    try:
        evaluation = evaluate_route(parsed.instance, route)
    except InfeasibleRouteError as err:
        raise ApiError(422, f"route: {err}", "invalid_route", "route") from None
    decoding = payload.get("decoding") if isinstance(payload.get("decoding"), dict) else {}
    model = payload.get("model") if isinstance(payload.get("model"), dict) else {}
    body = build_response(parsed.instance, parsed.frame, evaluation, decoding, model)
    from service.formats import FormatError, render

    try:
        content, media_type = render(fmt, body, parsed.instance, parsed.frame)
    except FormatError as err:  # a field the format needs (`origin` of an x/y request): 422, as /route
        status = 422 if err.field == "origin" else 400
        raise ApiError(
            status, str(err), "missing_origin" if status == 422 else "format_unavailable", err.field
        ) from None
    if not isinstance(content, str):
        content = json.dumps(content, allow_nan=False, indent=2)
    return content.encode("utf-8"), media_type, EXPORT_FILES[fmt]


def _export_fleet(payload: dict, fmt: str, max_points: int) -> tuple[bytes, str, str]:
    from service.api.fleet import export_given_routes
    from service.formats import MEDIA_TYPES as FORMAT_MEDIA_TYPES

    try:
        request = RouteRequest.model_validate_json(json.dumps(payload["request"]))
    except ValidationError as err:
        raise from_validation_error(err, prefix=("request",)) from None
    uav_id = payload.get("uav_id")
    if uav_id is not None and not isinstance(uav_id, str):
        raise ApiError(422, "`uav_id` must be a UAV's id (a string)", "validation", "uav_id")
    content, name = export_given_routes(fmt, request, payload.get("routes"), uav_id, max_points)
    return content, FORMAT_MEDIA_TYPES[fmt], name


@router.post("/web/export")
async def export(
    request: Request,
    _auth: Annotated[None, Depends(require_api_key)],
    format: Annotated[Literal["geojson", "plan", "wpl"], Query()] = "geojson",
) -> Response:
    settings: Any = request.app.state.settings
    too_large = ApiError(
        413, f"request body exceeds the limit of {settings.max_body_bytes} bytes", "body_too_large"
    )
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > settings.max_body_bytes:
        raise too_large
    raw = await request.body()
    if len(raw) > settings.max_body_bytes:
        raise too_large
    content, media_type, name = await anyio.to_thread.run_sync(export_sync, raw, format, settings.max_points)
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    return Response(content, media_type=media_type, headers=headers)
