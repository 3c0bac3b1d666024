"""The route as an RFC 7946 GeoJSON FeatureCollection (WGS84, [lon, lat] order).

Features, in drawing order:
- one LineString per trip, base -> points -> base, with its legs (distance, flight time,
  SOC at departure and arrival, harvest), SOC at every vertex, and the hover charging after it;
- a Point for the base station, with the mission totals;
- a Point per task point (index order), with its trip, position in the trip, SOC on arrival,
  inbound leg and mission-clock arrival time.
The totals are also the collection's foreign member `mission` (RFC 7946 section 6.1).
Positions carry no altitude: the mission altitude is relative to the base (`altitude_m`).
"""

from __future__ import annotations

from typing import Any

from service.core.instance import Instance
from service.formats.mission import mission_totals, node_lat_lon, trip_views
from service.planning.frame import GeoFrame


def _position(lat_lon, index: int) -> list[float]:
    lat, lon = lat_lon[index]
    return [float(lon), float(lat)]


def to_geojson(body: dict[str, Any], instance: Instance, frame: GeoFrame) -> dict[str, Any]:
    lat_lon = node_lat_lon(instance, frame, "geojson")
    totals = mission_totals(body, instance, frame)
    views = trip_views(body, instance)
    features = [_trip_feature(view, lat_lon, frame.point_ids) for view in views]
    features.append(_point(lat_lon, 0, {"kind": "base", "index": 0, "id": None, **totals}))
    if instance.start is not None:
        start = {"kind": "start", "index": -1, "soc": float(instance.start.soc)}
        features.append(_point(lat_lon, -1, {**start, "committed": list(instance.start.committed)}))
    visits = {point: visit for view in views for point, visit in _visits(view).items()}
    hover_s = instance.hover_s
    for index in range(1, instance.n_points + 1):
        task = {"kind": "task", "index": index, "id": frame.point_ids[index - 1]}
        task["hover_s"] = 0.0 if hover_s is None else float(hover_s[index])
        features.append(_point(lat_lon, index, {**task, **visits.get(index, {})}))
    mission = {**totals, "route": body["route"], "decoding": body.get("decoding"), "model": body.get("model")}
    return {"type": "FeatureCollection", "mission": mission, "features": features}


def _point(lat_lon, index: int, properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": _position(lat_lon, index)},
        "properties": properties,
    }


def _trip_feature(view, lat_lon, ids) -> dict[str, Any]:
    """One trip as a LineString from its origin (the base, or the start) through its points home."""
    trip = view.summary
    nodes = [view.origin, *view.points, 0]
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": [_position(lat_lon, i) for i in nodes]},
        "properties": {
            "kind": "trip",
            "trip": view.index,
            "points": view.points,
            "point_ids": [ids[i - 1] for i in view.points],
            "distance_m": trip["distance_m"],
            "flight_s": trip["flight_s"],
            "soc_at_return": trip["soc_at_return"],
            "hover_charge_s": trip["hover_charge_s"],
            "hover_counted_in_mission": view.hover_counted,
            "depart_s": view.depart_s,
            "return_s": view.arrive_s[-1],
            "soc": [view.legs[0]["soc_depart"], *(leg["soc_arrive"] for leg in view.legs)],
            "legs": [dict(leg) for leg in view.legs],
        },
    }


def _visits(view) -> dict[int, dict[str, Any]]:
    """Each point's visit in this trip: order, arrival time and the state of charge around it."""
    return {
        point: {
            "trip": view.index,
            "order": order,
            "soc_arrive": leg["soc_arrive"],
            "soc_depart": view.legs[order]["soc_depart"],
            "arrive_s": arrive,
            "leg_from": leg["from"],
            "leg_distance_m": leg["distance_m"],
            "leg_flight_s": leg["flight_s"],
        }
        for order, (point, leg, arrive) in enumerate(zip(view.points, view.legs, view.arrive_s), start=1)
    }
