"""Every refusal as a JSON ErrorBody (error, field, point_indices, details): never a stack trace.

Point indices follow the route convention: 0 is the base, i is points[i-1].
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.core.instance import InstanceError

log = logging.getLogger("uav_route.errors")

POINT_MODELS = {
    "XYPoint": ("x", "y"),
    "LatLonPoint": ("lat", "lon"),
    "XYStart": ("x", "y"),
    "LatLonStart": ("lat", "lon"),
    "XYChargingSite": ("x", "y"),
    "LatLonChargingSite": ("lat", "lon"),
}
STRUCTURAL_ERRORS = {"missing", "extra_forbidden"}
MAX_DETAILS = 50


class ApiError(Exception):
    """A refusal with its HTTP status, body fields and the metrics reason label."""

    def __init__(
        self,
        status_code: int,
        error: str,
        reason: str,
        field: str | None = None,
        point_indices: list[int] | None = None,
        details: list[dict[str, Any]] | None = None,
        headers: dict[str, str] | None = None,
    ):
        super().__init__(error)
        self.status_code = status_code
        self.error = error
        self.reason = reason
        self.field = field
        self.point_indices = sorted(set(point_indices or []))
        self.details = details
        self.headers = headers

    def body(self) -> dict[str, Any]:
        return {
            "error": self.error,
            "field": self.field,
            "point_indices": self.point_indices,
            "details": self.details,
        }


def _dotted(loc: tuple | list) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _route_index(loc: tuple) -> int | None:
    if len(loc) >= 1 and loc[0] == "base":
        return 0
    if len(loc) >= 2 and loc[0] == "points" and isinstance(loc[1], int):
        return loc[1] + 1
    return None


def _pick_point_branch(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Keep the errors of the point kind (x/y or lat/lon) the client meant, without the union tag.

    The kind whose keys match the input has fewer missing/extra-field errors; when both
    fit equally badly, one error says a point is either {x, y} or {lat, lon}.
    """
    by_point: dict[tuple, dict[str, list[dict[str, Any]]]] = {}
    plain: list[dict[str, Any]] = []
    for err in errors:
        loc = tuple(err["loc"])
        tag_at = next((k for k, part in enumerate(loc) if part in POINT_MODELS), None)
        if tag_at is None:
            plain.append(err)
            continue
        prefix, tag = loc[:tag_at], loc[tag_at]
        by_point.setdefault(prefix, {}).setdefault(tag, []).append({**err, "loc": prefix + loc[tag_at + 1 :]})
    picked: list[dict[str, Any]] = []
    for prefix, branches in by_point.items():
        scores = {tag: sum(e["type"] in STRUCTURAL_ERRORS for e in errs) for tag, errs in branches.items()}
        best = min(scores.values())
        winners = [tag for tag, score in scores.items() if score == best]
        if len(winners) == 1 or len(branches) == 1:
            picked += branches[winners[0]]
        else:
            picked.append(
                {
                    "loc": prefix,
                    "type": "point_kind",
                    "msg": "a point is either {x, y} in metres or {lat, lon} in degrees (id optional), "
                    "with no other fields",
                }
            )
    return plain + picked


def from_validation_error(err: ValidationError | RequestValidationError, prefix: tuple = ()) -> ApiError:
    """422 naming the first bad field (dotted path) and the point indices involved; 400 for bad JSON."""
    raw = err.errors(include_url=False) if isinstance(err, ValidationError) else list(err.errors())
    errors = [
        {"loc": tuple(e.get("loc", ())), "type": e.get("type", ""), "msg": e.get("msg", "")} for e in raw
    ]
    if isinstance(err, RequestValidationError):
        errors = [
            {**e, "loc": e["loc"][1:] if e["loc"][:1] in (("body",), ("query",)) else e["loc"]}
            for e in errors
        ]
    json_errors = [e for e in errors if e["type"] == "json_invalid"]
    if json_errors:
        return ApiError(400, f"malformed JSON: {json_errors[0]['msg']}", "malformed_json")
    errors = _pick_point_branch(errors)
    if any(e["type"] == "model_type" and not e["loc"] for e in errors):
        return ApiError(422, "the request body must be a JSON object", "validation")
    details = [
        {"field": _dotted(prefix + e["loc"]) or None, "message": e["msg"], "type": e["type"]}
        for e in errors[:MAX_DETAILS]
    ]
    indices = [i for i in (_route_index(e["loc"]) for e in errors) if i is not None]
    first = details[0]
    where = first["field"] or "request"
    more = f" (and {len(errors) - 1} more problem(s), see details)" if len(errors) > 1 else ""
    types = {e["type"] for e in errors}
    reason = "non_finite" if "finite_number" in types else "validation"
    return ApiError(422, f"{where}: {first['message']}{more}", reason, first["field"], indices, details)


def instance_reason(err: InstanceError) -> str:
    message = err.message
    if err.field.startswith("charger"):
        return "charger"
    if err.field.startswith("uav"):
        return "uav_parameters"
    if "coordinate kind" in message:
        return "mixed_coordinates"
    if "exceed the limit" in message:
        return "too_many_points"
    if "duplicate" in message:
        return "duplicate_ids"
    if "out of range" in message:
        return "unreachable_points"
    if "non-finite" in message or "finite" in message:
        return "non_finite"
    return "invalid_instance"


def from_instance_error(err: InstanceError) -> ApiError:
    return ApiError(422, f"{err.field}: {err.message}", instance_reason(err), err.field, err.point_indices)


def _json(error: ApiError) -> JSONResponse:
    return JSONResponse(error.body(), status_code=error.status_code, headers=error.headers)


def install_handlers(app: FastAPI) -> None:
    """Route every error path to an ErrorBody; counts refusals by reason."""

    def count(request: Request, reason: str) -> None:
        metrics = getattr(request.app.state, "metrics", None)
        if metrics is not None:
            metrics.rejected.labels(reason=reason).inc()

    @app.exception_handler(ApiError)
    async def api_error(request: Request, exc: ApiError) -> JSONResponse:
        count(request, exc.reason)
        return _json(exc)

    @app.exception_handler(RequestValidationError)
    async def request_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        error = from_validation_error(exc)
        count(request, error.reason)
        return _json(error)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        reasons = {404: "not_found", 405: "method_not_allowed"}
        error = ApiError(exc.status_code, str(exc.detail), reasons.get(exc.status_code, "http"))
        error.headers = dict(exc.headers or {})
        if exc.status_code < 500:
            count(request, error.reason)
        return _json(error)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
        return JSONResponse(
            {"error": "internal server error", "field": None, "point_indices": [], "details": None},
            status_code=500,
        )


def unusable_parameters(field: str) -> ApiError:
    """The 422 for `field`'s parameters (`charger`, `uav` or `uavs`) that pass their field checks
    but make no usable model."""
    return ApiError(422, f"the {field} parameters are out of any usable range", "invalid_instance", field)
