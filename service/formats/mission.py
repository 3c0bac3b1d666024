"""What every export shares: node positions in WGS84, trips with their legs, the mission clock."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from service.core.geo import local_m_to_wgs84
from service.core.instance import Instance
from service.planning.frame import GeoFrame


class FormatError(ValueError):
    """A response cannot be rendered in the asked format; `field` names the request field at fault."""

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class TripView:
    """One trip of a response body: its points, legs (origin -> ... -> base) and mission-clock times."""

    index: int
    points: list[int]
    legs: list[dict[str, Any]]
    summary: dict[str, Any]  # the body's trips[index]
    depart_s: float  # mission clock at take-off from the base
    arrive_s: list[float]  # mission clock on arrival at each point, then at the base
    hover_counted: bool  # whether the hover after this trip is part of mission_time_s
    origin: int = 0  # where the trip departs: the base, the start (-1) for a start's first trip, or a site
    landing: int = 0  # where it lands: the base, or a fleet's charging site k (route index -(k+1))


def node_lat_lon(instance: Instance, frame: GeoFrame, fmt: str) -> np.ndarray:
    """(n+1, 2) WGS84 (lat, lon) degrees of the base (row 0) and the task points, plus a last row
    for the start (route index -1, so `lat_lon[-1]` is the start) when the instance has one.

    Lat/lon requests give them back exactly; x/y requests are placed on the tangent plane
    of `origin` (the base's lat/lon), x east and y north of the base, the inverse of the
    projection lat/lon requests are routed with.
    """
    if frame.lat_lon_deg is not None:
        out = np.asarray(frame.lat_lon_deg, dtype=np.float64)
        if instance.start is not None and frame.start_lat_lon_deg is not None:
            out = np.vstack([out, np.asarray(frame.start_lat_lon_deg, dtype=np.float64)[None, :]])
        return out
    if frame.origin_deg is None:
        raise FormatError(
            f"the {fmt} export needs geographic positions: an x/y request must give `origin`, the base "
            'station\'s WGS84 position, e.g. "origin": {"lat": 48.137, "lon": 11.575} '
            "(x east, y north of it in metres)",
            "origin",
        )
    lat0, lon0 = frame.origin_deg
    xy = instance.coords_m
    if instance.start is not None:
        xy = np.vstack([xy, instance.start.position_m[None, :]])
    rel = xy - instance.coords_m[0]
    out = local_m_to_wgs84(rel[:, 0], rel[:, 1], lat0, lon0)
    out[0] = (lat0, lon0)
    return out


def trip_views(body: dict[str, Any], instance: Instance) -> list[TripView]:
    """Split the body's legs by trip and run the mission clock: flight, each point's task hover
    (before it flies on), and the counted recharge before each later departure. With a start,
    trip 0 leaves from the start (index -1) at clock 0. A fleet UAV's trip may land at another
    charging site (PROBLEM.md section 8, a route index <= -2); the next one leaves from there."""
    legs = body["legs"]
    trips = body["trips"]
    hover_s = instance.hover_s if instance.hover_s is not None else np.zeros(instance.n_points + 1)
    from_start = bool(legs) and legs[0]["from"] == -1
    views: list[TripView] = []
    clock = 0.0
    cursor = 0
    landed = 0
    for k, trip in enumerate(trips):
        points = [int(p) for p in trip["points"]]
        trip_legs = legs[cursor : cursor + len(points) + 1]
        cursor += len(points) + 1
        origin = -1 if from_start and k == 0 else landed
        landed = int(trip_legs[-1]["to"]) if trip_legs and int(trip_legs[-1]["to"]) <= 0 else 0
        if landed == -1:
            raise FormatError(f"the response body's trip {k} lands at the start", "legs")
        expected = list(zip([origin, *points], [*points, landed]))
        if [(leg["from"], leg["to"]) for leg in trip_legs] != expected:
            raise FormatError(f"the response body's legs do not follow trip {k}", "legs")
        depart = clock
        arrivals = []
        for leg in trip_legs:
            clock += float(leg["flight_s"])
            arrivals.append(clock)
            clock += float(hover_s[int(leg["to"])])
        last = k == len(trips) - 1
        views.append(TripView(k, points, trip_legs, trip, depart, arrivals, not last, origin, landed))
        if not last:
            clock += float(trip["hover_charge_s"])
    if cursor != len(legs):
        raise FormatError("the response body has legs outside its trips", "legs")
    return views


def mission_totals(body: dict[str, Any], instance: Instance, frame: GeoFrame) -> dict[str, Any]:
    """The mission-level figures every export carries."""
    return {
        "mission_time_s": body["mission_time_s"],
        "flight_time_s": body["flight_time_s"],
        "hover_charge_time_s": body["hover_charge_time_s"],
        "final_recharge_s": body["final_recharge_s"],
        "task_hover_time_s": body.get("task_hover_time_s", 0.0),
        "recharge_after_last_trip": bool(instance.recharge_after_last_trip),
        "distance_m": body["distance_m"],
        "n_trips": len(body["trips"]),
        "n_points": instance.n_points,
        "speed_mps": float(instance.speed_mps),
        "altitude_m": float(frame.altitude_m),
        "hover_height_m": float(instance.charger.hover_height_m),
    }
