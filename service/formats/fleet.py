"""A fleet answer (PROBLEM.md section 7) as one RFC 7946 GeoJSON FeatureCollection ([lon, lat]).

Features: one LineString per trip of every UAV (origin -> points -> where it lands, property
`uav`), with its figures, its departure and return on the fleet clock, the wait for a pad after it
and when its recharge starts; a Point for the base (pads, makespan); with several charging sites
(section 8) a Point per further site (`id`, route `index`, `pads`), and each trip's `from_site` and
`to_site` (a ferry is a trip without points); a Point per UAV start; a Point per task point with
the UAV and trip that serve it. The fleet totals are the foreign member `fleet`.
"""

from __future__ import annotations

from typing import Any


def _position(lat_lon) -> list[float]:
    lat, lon = lat_lon
    return [float(lon), float(lat)]


def _point(lat_lon, properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": _position(lat_lon)},
        "properties": properties,
    }


def fleet_geojson(
    body: dict[str, Any],
    nodes_lat_lon,
    starts_lat_lon: dict[str, tuple[float, float]],
    sites_lat_lon: dict[str, tuple[float, float]] | None = None,
) -> dict[str, Any]:
    """`body`: the fleet response; `nodes_lat_lon`: (n+1, 2) lat/lon of the base and the points;
    `starts_lat_lon`: each UAV id with a start -> its (lat, lon); `sites_lat_lon`: each charging
    site's id -> its (lat, lon), the base's included (None: the base is the only site)."""
    sites = sites_lat_lon or {"base": tuple(nodes_lat_lon[0])}
    ids = body.get("point_ids") or [None] * (len(nodes_lat_lon) - 1)
    flights = {(e["uav"], e["trip"]): e for e in body["timeline"] if e["kind"] == "flight"}
    features: list[dict[str, Any]] = []
    served: dict[int, dict[str, Any]] = {}
    for entry in body["fleet"]:
        uav = entry["uav"]
        for k, trip in enumerate(entry["trips"]):
            from_start = k == 0 and entry["route"][0] == -1
            origin = starts_lat_lon[uav] if from_start else sites[trip.get("from_site") or "base"]
            landing = sites[trip.get("to_site") or "base"]
            line = [origin, *(nodes_lat_lon[p] for p in trip["points"]), landing]
            flight = flights.get((uav, k), {})
            features.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "LineString", "coordinates": [_position(p) for p in line]},
                    "properties": {
                        "kind": "trip",
                        "uav": uav,
                        "trip": k,
                        "points": trip["points"],
                        "point_ids": [ids[p - 1] for p in trip["points"]],
                        "distance_m": trip["distance_m"],
                        "flight_s": trip["flight_s"],
                        "soc_at_return": trip["soc_at_return"],
                        "hover_charge_s": trip["hover_charge_s"],
                        "wait_s": trip["wait_s"],
                        "charge_start_s": trip["charge_start_s"],
                        "depart_s": flight.get("start_s"),
                        "return_s": flight.get("end_s"),
                        **(
                            {"from_site": trip.get("from_site"), "to_site": trip["to_site"]}
                            if "to_site" in trip
                            else {}
                        ),
                    },
                }
            )
            for order, point in enumerate(trip["points"], start=1):
                served[point] = {"uav": uav, "trip": k, "order": order}
        if entry["route"][0] == -1:
            features.append(_point(starts_lat_lon[uav], {"kind": "start", "uav": uav, "index": -1}))
    base = {"kind": "base", "index": 0, "pads": body["pads"], "makespan_s": body["makespan_s"]}
    features.append(_point(nodes_lat_lon[0], base))
    for site in body.get("sites", [])[1:]:  # the further charging sites (section 8)
        properties = {"kind": "site", "id": site["id"], "index": site["index"], "pads": site["pads"]}
        features.append(_point(sites[site["id"]], properties))
    for index in range(1, len(nodes_lat_lon)):
        task = {"kind": "task", "index": index, "id": ids[index - 1], **served.get(index, {})}
        features.append(_point(nodes_lat_lon[index], task))
    totals = {key: body[key] for key in ("objective", "makespan_s", "total_time_s", "flight_time_s", "pads")}
    totals["uavs"] = [
        {key: entry[key] for key in ("uav", "route", "mission_time_s", "wait_s", "finish_s")}
        for entry in body["fleet"]
    ]
    return {"type": "FeatureCollection", "fleet": totals, "features": features}
