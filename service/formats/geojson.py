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
    ids = frame.point_ids
    totals = mission_totals(body, instance, frame)
    views = trip_views(body, instance)
    features: list[dict[str, Any]] = []
    visits: dict[int, dict[str, Any]] = {}
    for view in views:
        nodes = [view.origin, *view.points, 0]
        trip = view.summary
        features.append(
            {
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
        )
        for order, (point, leg, arrive) in enumerate(zip(view.points, view.legs, view.arrive_s), start=1):
            visits[point] = {
                "trip": view.index,
                "order": order,
                "soc_arrive": leg["soc_arrive"],
                "soc_depart": view.legs[order]["soc_depart"],
                "arrive_s": arrive,
                "leg_from": leg["from"],
                "leg_distance_m": leg["distance_m"],
                "leg_flight_s": leg["flight_s"],
            }
    features.append(
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": _position(lat_lon, 0)},
            "properties": {"kind": "base", "index": 0, "id": None, **totals},
        }
    )
    if instance.start is not None:
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": _position(lat_lon, -1)},
                "properties": {
                    "kind": "start",
                    "index": -1,
                    "soc": float(instance.start.soc),
                    "committed": list(instance.start.committed),
                },
            }
        )
    hover_s = instance.hover_s
    for index in range(1, instance.n_points + 1):
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": _position(lat_lon, index)},
                "properties": {
                    "kind": "task",
                    "index": index,
                    "id": ids[index - 1],
                    "hover_s": 0.0 if hover_s is None else float(hover_s[index]),
                    **visits.get(index, {}),
                },
            }
        )
    mission = {**totals, "route": body["route"], "decoding": body.get("decoding"), "model": body.get("model")}
    return {"type": "FeatureCollection", "mission": mission, "features": features}
