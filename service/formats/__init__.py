"""Mission-planner exports of a route response: `render(fmt, body, instance, frame) -> (content, media_type)`.

json: the response body itself; geojson: RFC 7946 FeatureCollection (service.formats.geojson);
plan: QGroundControl `.plan` JSON; wpl: `QGC WPL 110` waypoint list (service.formats.qgc).
Geographic exports of an x/y request need the request's `origin` (the base's lat/lon);
without it `render` raises FormatError (a ValueError) whose `field` is "origin".
"""

from __future__ import annotations

from typing import Any

from service.core.instance import Instance
from service.formats.geojson import to_geojson
from service.formats.mission import FormatError
from service.formats.qgc import SitePlace, to_plan, to_wpl
from service.planning.frame import GeoFrame

FORMATS = ("json", "geojson", "plan", "wpl")
MEDIA_TYPES = {
    "json": "application/json",
    "geojson": "application/geo+json",
    "plan": "application/json",
    "wpl": "text/plain",
}
FILE_SUFFIXES = {"json": ".json", "geojson": ".geojson", "plan": ".plan", "wpl": ".waypoints"}

__all__ = ["FILE_SUFFIXES", "FORMATS", "MEDIA_TYPES", "FormatError", "SitePlace", "render"]


def render(
    fmt: str,
    body: dict[str, Any],
    instance: Instance,
    frame: GeoFrame,
    sites: dict[int, SitePlace] | None = None,
) -> tuple[str | dict[str, Any], str]:
    """The response `body` for `instance` and its `frame` in format `fmt`: (dict or text, media type).
    `sites`: a fleet UAV's further charging sites by route index, for plan and wpl."""
    if fmt == "json":
        return body, MEDIA_TYPES["json"]
    if fmt == "geojson":
        return to_geojson(body, instance, frame), MEDIA_TYPES["geojson"]
    if fmt == "plan":
        return to_plan(body, instance, frame, sites), MEDIA_TYPES["plan"]
    if fmt == "wpl":
        return to_wpl(body, instance, frame, sites), MEDIA_TYPES["wpl"]
    raise FormatError(f"unknown format {fmt!r}: one of {', '.join(FORMATS)}", "format")
