"""Mission-planner exports (service.formats): GeoJSON, QGroundControl .plan, QGC WPL 110.

Each export is read back (WPL with pymavlink's own mission loader) and checked against the
request's coordinates and the route: every task point once in route order, a return over
the base between trips, hover charging as loiter times equal to the reported hover times.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from service.api.convert import request_to_instance
from service.api.schemas import RouteRequest
from service.api.solve import solve_classical as solve_request
from service.cli import main as cli_main
from service.core.geo import wgs84_to_local_m
from service.formats import FORMATS, FormatError, render

mavwp = pytest.importorskip("pymavlink.mavwp")

ORIGIN = {"lat": 47.3769, "lon": 8.5417}  # lat and lon far apart: a swapped pair cannot pass
XY_POINTS = [
    (1200.0, -350.0),
    (80.0, 4100.0),
    (-7000.0, 3000.0),
    (6000.0, 5000.0),
    (-3000.0, -6000.0),
    (500, 500),
]
LIMITED = {"max_charge_power_w": 87.6}  # hover charging takes minutes: non-zero loiter times


def xy_payload(**changes):
    payload = {
        "base": {"x": 250.0, "y": -100.0},  # the base need not be the frame's origin
        "points": [
            {"x": 250.0 + x, "y": -100.0 + y, **({"id": f"p{i}"} if i % 2 else {})}
            for i, (x, y) in enumerate(XY_POINTS)
        ],
        "charger": dict(LIMITED),
        "origin": dict(ORIGIN),
        "altitude_m": 42.0,
    }
    payload.update(changes)
    return payload


def latlon_payload(**changes):
    lat0, lon0 = ORIGIN["lat"], ORIGIN["lon"]
    offsets = [(0.031, -0.054), (-0.027, 0.061), (0.044, 0.037), (-0.035, -0.049), (0.008, 0.012)]
    payload = {
        "base": {"lat": lat0, "lon": lon0},
        "points": [{"lat": lat0 + a, "lon": lon0 + b, "id": f"t{i}"} for i, (a, b) in enumerate(offsets)],
        "charger": dict(LIMITED),
    }
    payload.update(changes)
    return payload


def solved(payload):
    body = solve_request(copy.deepcopy(payload), "cw", None)
    parsed = request_to_instance(RouteRequest.model_validate(payload))
    return body, parsed


@pytest.fixture(scope="module")
def xy_case():
    return solved(xy_payload())


@pytest.fixture(scope="module")
def latlon_case():
    return solved(latlon_payload())


def request_local_m(payload) -> np.ndarray:
    """(n+1, 2) metres east/north of the base, straight from the request."""
    nodes = [payload["base"], *payload["points"]]
    if "lat" in payload["base"]:
        lat = np.array([p["lat"] for p in nodes])
        lon = np.array([p["lon"] for p in nodes])
        return wgs84_to_local_m(lat, lon, lat[0], lon[0])
    xy = np.array([[p["x"], p["y"]] for p in nodes])
    return xy - xy[0]


def base_lat_lon(payload) -> tuple[float, float]:
    ref = payload["base"] if "lat" in payload["base"] else payload["origin"]
    return ref["lat"], ref["lon"]


def node_of(payload, lat: float, lon: float, tol_m: float = 0.01) -> int:
    """Which request node (0 base, i point i) sits at (lat, lon), within tol_m metres."""
    lat0, lon0 = base_lat_lon(payload)
    here = wgs84_to_local_m(lat, lon, lat0, lon0)[0]
    gaps = np.hypot(*(request_local_m(payload) - here).T)
    best = int(np.argmin(gaps))
    assert gaps[best] < tol_m, f"({lat}, {lon}) is {gaps[best]:.3f} m from the nearest request node"
    return best


# --- GeoJSON ---


def test_geojson_structure_and_lon_lat_order(latlon_case):
    body, parsed = latlon_case
    payload = latlon_payload()
    content, media_type = render("geojson", body, parsed.instance, parsed.frame)
    assert media_type == "application/geo+json"
    doc = json.loads(json.dumps(content, allow_nan=False))
    assert doc["type"] == "FeatureCollection"
    lines = [f for f in doc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in doc["features"] if f["geometry"]["type"] == "Point"]
    assert len(lines) == len(body["trips"]) > 1
    assert len(points) == len(payload["points"]) + 1
    nodes = [payload["base"], *payload["points"]]
    for feature in points:
        props = feature["properties"]
        node = nodes[props["index"]]
        assert feature["geometry"]["coordinates"] == [node["lon"], node["lat"]]  # RFC 7946: lon first
        assert props["kind"] == ("base" if props["index"] == 0 else "task")
        assert props["id"] == node.get("id")
    for k, (line, trip) in enumerate(zip(lines, body["trips"])):
        props = line["properties"]
        route_nodes = [0, *trip["points"], 0]
        assert line["geometry"]["coordinates"] == [[nodes[i]["lon"], nodes[i]["lat"]] for i in route_nodes]
        assert props["trip"] == k and props["points"] == trip["points"]
        assert props["hover_charge_s"] == trip["hover_charge_s"]
        assert props["soc_at_return"] == trip["soc_at_return"] == props["soc"][-1]
        assert [(leg["from"], leg["to"]) for leg in props["legs"]] == list(zip(route_nodes, route_nodes[1:]))
        assert len(props["soc"]) == len(route_nodes)
    assert any(t["hover_charge_s"] > 1.0 for t in body["trips"][:-1])  # the limited charger hovers


def test_geojson_task_points_carry_trip_soc_and_the_mission_clock(latlon_case):
    body, parsed = latlon_case
    doc = render("geojson", body, parsed.instance, parsed.frame)[0]
    tasks = {
        f["properties"]["index"]: f["properties"]
        for f in doc["features"]
        if f["properties"]["kind"] == "task"
    }
    legs_into = {leg["to"]: leg for leg in body["legs"] if leg["to"] != 0}
    assert sorted(tasks) == list(range(1, len(legs_into) + 1))
    for index, props in tasks.items():
        assert props["soc_arrive"] == legs_into[index]["soc_arrive"]
        assert index in body["trips"][props["trip"]]["points"]
    base = next(f["properties"] for f in doc["features"] if f["properties"]["kind"] == "base")
    for key in ("mission_time_s", "flight_time_s", "hover_charge_time_s", "final_recharge_s", "distance_m"):
        assert base[key] == doc["mission"][key] == body[key]
    last_line = [f for f in doc["features"] if f["properties"]["kind"] == "trip"][-1]["properties"]
    assert math.isclose(last_line["return_s"], body["mission_time_s"], rel_tol=1e-9)


def test_geojson_of_an_xy_request_is_placed_around_origin(xy_case):
    body, parsed = xy_case
    payload = xy_payload()
    doc = render("geojson", body, parsed.instance, parsed.frame)[0]
    local = request_local_m(payload)
    for feature in doc["features"]:
        if feature["geometry"]["type"] != "Point":
            continue
        lon, lat = feature["geometry"]["coordinates"]
        back = wgs84_to_local_m(lat, lon, ORIGIN["lat"], ORIGIN["lon"])[0]
        np.testing.assert_allclose(back, local[feature["properties"]["index"]], atol=1e-3)
    geod = Geodesic.WGS84
    legs = iter(body["legs"])
    for line in (f for f in doc["features"] if f["geometry"]["type"] == "LineString"):
        coords = line["geometry"]["coordinates"]
        for (lon1, lat1), (lon2, lat2) in zip(coords, coords[1:]):
            leg = next(legs)
            s12 = geod.Inverse(lat1, lon1, lat2, lon2)["s12"]
            assert math.isclose(s12, leg["distance_m"], rel_tol=1e-4), (leg, s12)


def test_geographic_exports_of_xy_without_origin_name_origin():
    payload = xy_payload()
    del payload["origin"]
    body, parsed = solved(payload)
    assert render("json", body, parsed.instance, parsed.frame) == (body, "application/json")
    for fmt in ("geojson", "plan", "wpl"):
        with pytest.raises(FormatError, match="origin") as err:
            render(fmt, body, parsed.instance, parsed.frame)
        assert err.value.field == "origin"
    with pytest.raises(FormatError, match="unknown format"):
        render("kml", body, parsed.instance, parsed.frame)
    assert set(FORMATS) == {"json", "geojson", "plan", "wpl"}


def test_origin_is_refused_on_a_lat_lon_request():
    with pytest.raises(ValueError, match="origin is only for x/y requests"):
        RouteRequest.model_validate(latlon_payload(origin=dict(ORIGIN)))


# --- missions: the same checks for WPL (through pymavlink) and .plan ---


def check_mission(items, payload, body, parsed, home):
    """items: (command, frame, (p1..p4), lat, lon, alt) after home, in mission order."""
    altitude = payload.get("altitude_m", 30.0)
    hover_height = parsed.instance.charger.hover_height_m
    lat0, lon0 = base_lat_lon(payload)
    assert home[0] == pytest.approx(lat0, abs=1e-7) and home[1] == pytest.approx(lon0, abs=1e-7)
    command, _, _, lat, lon, alt = items[0]
    assert command == 22 and node_of(payload, lat, lon) == 0 and alt == pytest.approx(altitude)
    command, _, params, *_ = items[1]
    assert command == 178 and params[1] == pytest.approx(payload.get("uav", {}).get("speed_mps", 10.0))
    rest = items[2:]
    visited: list[int] = []
    trips = body["trips"]
    recharge_last = payload.get("recharge_after_last_trip", False)
    pos = 0
    for k, trip in enumerate(trips):
        for _ in trip["points"]:
            command, frame, _, lat, lon, alt = rest[pos]
            assert (command, frame) == (16, 3) and alt == pytest.approx(altitude)
            visited.append(node_of(payload, lat, lon))
            pos += 1
        if k == len(trips) - 1 and not recharge_last:
            assert rest[pos][0] == 20  # RTL ends the mission
            pos += 1
            break
        command, _, _, lat, lon, alt = rest[pos]
        assert command == 16 and node_of(payload, lat, lon) == 0 and alt == pytest.approx(altitude)
        command, frame, params, lat, lon, alt = rest[pos + 1]
        assert (command, frame) == (19, 3) and node_of(payload, lat, lon) == 0
        assert alt == pytest.approx(hover_height)
        assert params[0] == pytest.approx(trip["hover_charge_s"], rel=1e-9, abs=1e-6)
        pos += 2
        if k == len(trips) - 1:
            assert trip["hover_charge_s"] == body["final_recharge_s"]
            command, _, _, lat, lon, _ = rest[pos]
            assert command == 21 and node_of(payload, lat, lon) == 0
            pos += 1
    assert pos == len(rest)
    assert visited == [i for trip in trips for i in trip["points"]]
    assert sorted(visited) == list(range(1, len(payload["points"]) + 1))  # each task point once


def load_wpl(tmp_path, text):
    path = tmp_path / "mission.waypoints"
    path.write_text(text)
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(path))
    wps = [loader.wp(i) for i in range(count)]
    assert [w.seq for w in wps] == list(range(count))
    home, items = wps[0], wps[1:]
    assert home.command == 16 and home.frame == 0
    return (home.x, home.y), [
        (w.command, w.frame, (w.param1, w.param2, w.param3, w.param4), w.x, w.y, w.z) for w in items
    ]


@pytest.mark.parametrize("case", ["xy", "latlon", "xy-final-recharge"])
def test_wpl_read_back_with_pymavlink(tmp_path, case):
    if case == "latlon":
        payload = latlon_payload()
    elif case == "xy":
        payload = xy_payload()
    else:
        payload = xy_payload(recharge_after_last_trip=True)
    body, parsed = solved(payload)
    text, media_type = render("wpl", body, parsed.instance, parsed.frame)
    assert media_type == "text/plain" and text.startswith("QGC WPL 110\n")
    assert all(len(line.split("\t")) == 12 for line in text.splitlines()[1:])
    home, items = load_wpl(tmp_path, text)
    check_mission(items, payload, body, parsed, home)


@pytest.mark.parametrize("case", ["xy", "latlon"])
def test_plan_json(case, xy_case, latlon_case):
    payload = xy_payload() if case == "xy" else latlon_payload()
    body, parsed = xy_case if case == "xy" else latlon_case
    content, media_type = render("plan", body, parsed.instance, parsed.frame)
    plan = json.loads(json.dumps(content, allow_nan=False))
    assert media_type == "application/json"
    assert plan["fileType"] == "Plan" and plan["version"] == 1 and isinstance(plan["groundStation"], str)
    assert plan["geoFence"]["circles"] == [] and plan["geoFence"]["polygons"] == []
    assert plan["rallyPoints"]["points"] == []
    mission = plan["mission"]
    assert mission["version"] == 2
    assert mission["cruiseSpeed"] == mission["hoverSpeed"] == parsed.instance.speed_mps
    assert [item["doJumpId"] for item in mission["items"]] == list(range(1, len(mission["items"]) + 1))
    items = []
    for item in mission["items"]:
        assert item["type"] == "SimpleItem" and item["autoContinue"] is True and len(item["params"]) == 7
        p1, p2, p3, p4, lat, lon, alt = (math.nan if v is None else v for v in item["params"])
        if "Altitude" in item:
            assert item["Altitude"] == alt and item["AltitudeMode"] == 1
        items.append((item["command"], item["frame"], (p1, p2, p3, p4), lat, lon, alt))
    home = mission["plannedHomePosition"]
    assert len(home) == 3
    check_mission(items, payload, body, parsed, home)


def test_cli_format_flag(tmp_path, capsys):
    request = tmp_path / "request.json"
    request.write_text(json.dumps(xy_payload()))
    assert cli_main(["solve", str(request), "--format", "wpl"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("QGC WPL 110\n")
    assert cli_main(["solve", str(request), "--format", "geojson"]) == 0
    assert json.loads(capsys.readouterr().out)["type"] == "FeatureCollection"
    assert cli_main(["solve", str(request), "--format", "plan"]) == 0
    assert json.loads(capsys.readouterr().out)["fileType"] == "Plan"
    no_origin = xy_payload()
    del no_origin["origin"]
    request.write_text(json.dumps(no_origin))
    assert cli_main(["solve", str(request), "--format", "plan"]) == 2
    assert "origin" in capsys.readouterr().err


# --- through the HTTP API ---


@pytest.fixture(scope="module")
def client():
    from fastapi.testclient import TestClient

    from service.api.app import create_app
    from service.api.settings import Settings

    with TestClient(create_app(Settings(degraded_ok=True))) as test_client:
        yield test_client


def test_api_formats(client, tmp_path):
    payload = xy_payload(decoding="greedy")
    answer = client.post("/route?format=wpl", json=payload)
    assert answer.status_code == 200, answer.text
    assert answer.headers["content-type"].startswith("text/plain")
    home, items = load_wpl(tmp_path, answer.text)
    assert home[0] == pytest.approx(ORIGIN["lat"]) and len(items) > len(payload["points"])
    answer = client.post("/route?format=geojson", json=payload)
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("application/geo+json")
    assert answer.json()["type"] == "FeatureCollection"
    answer = client.post("/route?format=plan", json=payload)
    assert answer.status_code == 200 and answer.json()["fileType"] == "Plan"


def test_api_geographic_export_of_xy_without_origin_is_422_naming_origin(client):
    """A cross-field rule of a schema-valid request: 422 (as every invalid field), not 400."""
    payload = xy_payload(decoding="greedy")
    del payload["origin"]
    assert client.post("/route", json=payload).status_code == 200  # plain JSON needs no origin
    for fmt in ("geojson", "plan", "wpl"):
        answer = client.post(f"/route?format={fmt}", json=payload)
        assert answer.status_code == 422 and answer.json()["field"] == "origin"
        assert f"format={fmt}" in answer.json()["error"] and '"origin": {"lat"' in answer.json()["error"]
    answer = client.post("/route", json={**payload, "include_geojson": True})
    assert answer.status_code == 422 and answer.json()["field"] == "origin"
