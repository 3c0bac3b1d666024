"""Rendering a route body in an export format (service.formats, imported lazily), and the
cross-field rule a geographic export imposes on the request."""

from __future__ import annotations

import json
from typing import Any

from service.api.convert import ParsedRequest
from service.api.errors import ApiError
from service.api.schemas import RouteRequest

FORMAT_MEDIA_TYPES = {
    "geojson": "application/geo+json",
    "plan": "application/json",
    "wpl": "text/plain",
}

GEOGRAPHIC_FORMATS = ("geojson", "plan", "wpl")


def check_export_fields(fmt: str, request: RouteRequest, parsed: ParsedRequest) -> None:
    """The cross-field rule of the schema, before any planning: a geographic export of an x/y
    request needs its `origin` (422 naming it, as for any other invalid field)."""
    exports = [f"format={fmt}"] if fmt in GEOGRAPHIC_FORMATS else []
    exports += ["include_geojson"] if request.include_geojson else []
    if exports and not parsed.frame.geographic and parsed.frame.origin_deg is None:
        raise ApiError(
            422,
            f"origin: {' and '.join(exports)} of an x/y request needs `origin`, the base station's WGS84 "
            'position, e.g. "origin": {"lat": 48.137, "lon": 11.575} (x east, y north of it in metres)',
            "missing_origin",
            "origin",
        )


def render_body(fmt: str, body: dict[str, Any], parsed: ParsedRequest) -> tuple[bytes, str]:
    """service.formats.render, imported lazily: 400 when unavailable, 422 when the request lacks what
    the format needs (`field` names it; `check_export_fields` refuses the known case before planning)."""
    field = "format" if fmt != "json" else "include_geojson"
    try:
        from service.formats import render
    except ImportError:
        raise ApiError(
            400, f"the {fmt} output is not available in this build", "format_unavailable", field
        ) from None
    try:
        content, media_type = render(fmt, body, parsed.instance, parsed.frame)
    except (ValueError, LookupError, NotImplementedError) as err:
        at_fault = getattr(err, "field", None)
        if at_fault and at_fault != "format":
            raise ApiError(422, f"{at_fault}: {err} (format={fmt})", "format_input", at_fault) from None
        raise ApiError(400, f"cannot render format {fmt!r}: {err}", "format_unavailable", field) from None
    if isinstance(content, (dict, list)):
        text: str | bytes = json.dumps(content, allow_nan=False)
    else:
        text = content
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    return data, media_type or FORMAT_MEDIA_TYPES.get(fmt, "application/octet-stream")
