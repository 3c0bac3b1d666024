"""POST /route with `uavs` (PROBLEM.md section 7, docs/API.md "Fleets")."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from service.core.charging import ChargerParams
from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet
from service.core.start import StartState
from service.core.uav import UavParams

POINTS = [(4000, 0), (1000, 0), (-4000, 0), (-1000, 0), (0, 4000), (0, 1000), (0, -4000), (0, -1000)]
POWERS = {"flight_power_w": 60.0, "hover_power_w": 80.0}
REQUEST = {
    "base": {"x": 0.0, "y": 0.0},
    "points": [{"x": float(x), "y": float(y)} for x, y in POINTS],
    "uavs": [{"id": "a", **POWERS}, {"id": "b", **POWERS, "start": {"x": 500.0, "y": 0.0, "soc": 0.9}}],
    "charger": {"max_charge_power_w": 100.0},
    "pads": 1,
    "latency_budget_ms": 300,
}


def request(**changes):
    body = copy.deepcopy(REQUEST)
    body.update(changes)
    return body


def test_fleet_answer_passes_the_independent_evaluator(client):
    r = client.post("/route", json=request())
    assert r.status_code == 200, r.text
    body = r.json()
    fleet = FleetInstance.build(
        (0, 0),
        POINTS,
        [
            FleetUav("a", UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0)),
            FleetUav(
                "b",
                UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0),
                StartState.at(500.0, 0.0, 0.9),
            ),
        ],
        charger=ChargerParams(max_charge_power_w=100.0),
    )
    ev = evaluate_fleet(fleet, [entry["route"] for entry in body["fleet"]])
    assert body["makespan_s"] == pytest.approx(ev.makespan_s, rel=1e-9)
    assert [e["uav"] for e in body["fleet"]] == ["a", "b"]
    assert body["fleet"][1]["route"][0] == -1
    for entry, figures in zip(body["fleet"], ev.uavs):
        assert entry["finish_s"] == pytest.approx(figures.finish_s, rel=1e-9)
        assert entry["wait_s"] == pytest.approx(figures.total_wait_s, abs=1e-9)
        assert entry["finish_s"] == pytest.approx(entry["mission_time_s"] + entry["wait_s"], rel=1e-9)
        assert len(entry["legs"]) == len(entry["route"]) - 1
    assert max(e["end_s"] for e in body["timeline"]) == pytest.approx(body["makespan_s"], rel=1e-9)
    assert body["decoding"]["wall_ms"] <= 300 + 100


def test_single_uav_response_unchanged(client):
    body = request(uav=POWERS)
    for name in ("uavs", "pads"):
        body.pop(name)
    r = client.post("/route", json=body)
    assert r.status_code == 200
    assert "route" in r.json() and "fleet" not in r.json()


@pytest.mark.parametrize(
    ("changes", "field", "points"),
    [
        ({"uavs": [{"id": "a"}, {"id": "b"}, {"id": "a"}]}, "uavs[2].id", []),
        ({"pads": 0}, "pads", []),
        ({"uav": {}}, "uav", []),
        ({"points": [{"x": 1000.0, "y": 0.0}, {"x": 1e5, "y": 0.0}]}, "points", [2]),
        (
            {"uavs": [{"id": "a"}, {"id": "b", "start": {"x": 3e4, "y": 0.0, "soc": 0.3}}]},
            "uavs[1].start",
            [],
        ),
        ({"uavs": [{"id": "a", "speed_mps": -1.0}]}, "uavs[0].speed_mps", []),
        ({"uavs": []}, "uavs", []),
        ({"chargers": [{"id": "s", "pads": 2}]}, "chargers[0]", []),  # a site without a position
    ],
)
def test_bad_fleets_are_422_naming_the_field(client, changes, field, points):
    r = client.post("/route", json=request(**changes))
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field
    assert r.json()["point_indices"] == points


def test_random_fleet_over_the_api_is_feasible(client):
    rng = np.random.default_rng(5)
    pts = rng.uniform(-5000, 5000, (60, 2))
    body = request(
        points=[{"x": float(x), "y": float(y)} for x, y in pts],
        uavs=[{"id": f"u{i}", "battery_wh": 30.0 + 5 * i} for i in range(3)],
        charger={"max_charge_power_w": 87.6},
        pads=2,
        objective="total_time",
    )
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    visited = sorted(p for e in r.json()["fleet"] for p in e["route"] if p > 0)
    assert visited == list(range(1, 61))
    assert r.json()["objective"] == "total_time"


def test_a_fleet_of_one_with_a_start(client):
    body = request(uavs=[{"id": "solo", **POWERS, "start": {"x": 2000.0, "y": 500.0, "soc": 0.5}}])
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    (entry,) = r.json()["fleet"]
    assert entry["route"][0] == -1 and entry["wait_s"] == 0.0
    assert r.json()["makespan_s"] == pytest.approx(entry["mission_time_s"], rel=1e-12)


def test_fleet_geojson_one_line_per_trip(client):
    r = client.post("/route?format=geojson", json=request(origin={"lat": 48.137, "lon": 11.575}))
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("application/geo+json")
    collection = r.json()
    trips = [f for f in collection["features"] if f["properties"]["kind"] == "trip"]
    assert {f["properties"]["uav"] for f in trips} == {"a", "b"}
    tasks = [f for f in collection["features"] if f["properties"]["kind"] == "task"]
    assert len(tasks) == len(POINTS) and all("uav" in f["properties"] for f in tasks)
    starts = [f["properties"] for f in collection["features"] if f["properties"]["kind"] == "start"]
    assert [s["uav"] for s in starts] == ["b"]
    assert collection["fleet"]["makespan_s"] > 0


def test_fleet_geojson_needs_origin(client):
    r = client.post("/route?format=geojson", json=request())
    assert r.status_code == 422 and r.json()["field"] == "origin"
    r = client.post("/route?format=plan&uav_id=a", json=request())
    assert r.status_code == 422 and r.json()["field"] == "origin"


def test_fleet_plan_is_one_uavs_mission_named_by_uav_id(client):
    located = request(origin={"lat": 48.137, "lon": 11.575})
    r = client.post("/route?format=plan", json=located)
    assert r.status_code == 422 and r.json()["field"] == "uav_id" and "one of a, b" in r.json()["error"]
    r = client.post("/route?format=wpl&uav_id=c", json=located)
    assert r.status_code == 422 and r.json()["field"] == "uav_id" and "'c'" in r.json()["error"]
    r = client.post("/route?uav_id=a", json=located)  # json: the whole fleet
    assert r.status_code == 422 and r.json()["field"] == "uav_id"
    single = {k: v for k, v in located.items() if k not in ("uavs", "pads")}
    r = client.post("/route?format=plan&uav_id=a", json=single)
    assert r.status_code == 422 and r.json()["field"] == "uav_id"
    r = client.post("/route?format=plan&uav_id=b", json=located)
    assert r.status_code == 200, r.text
    plan = r.json()
    assert plan["fileType"] == "Plan" and plan["mission"]["plannedHomePosition"][:2] == [48.137, 11.575]
    first = plan["mission"]["items"][0]
    assert first["command"] == 16  # b starts in the air at (500, 0): a waypoint, no take-off
    assert first["params"][4] == pytest.approx(48.137, abs=1e-6)
    assert first["params"][5] == pytest.approx(
        11.575 + 500.0 / (111320.0 * np.cos(np.radians(48.137))), rel=1e-4
    )
    r = client.post("/route?format=wpl&uav_id=a", json=located)
    assert r.status_code == 200 and r.text.startswith("QGC WPL 110\n")
    solo = request(uavs=[{"id": "solo", **POWERS}], origin={"lat": 48.137, "lon": 11.575})
    r = client.post("/route?format=wpl", json=solo)  # a fleet of one needs no uav_id
    assert r.status_code == 200, r.text


def test_fleet_lat_lon_request_with_include_geojson(client):
    body = request(
        base={"lat": 48.137, "lon": 11.575},
        points=[{"lat": 48.137 + dy / 111000.0, "lon": 11.575 + dx / 74000.0} for dx, dy in POINTS],
        uavs=[
            {"id": "a", **POWERS},
            {"id": "b", **POWERS, "start": {"lat": 48.14, "lon": 11.58, "soc": 0.9}},
        ],
        include_geojson=True,
    )
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    assert r.json()["geojson"]["type"] == "FeatureCollection"
    assert len(r.json()["coordinates"]) == len(POINTS) + 1


def test_uav_route_solve_answers_a_fleet(tmp_path):
    import json
    import subprocess
    import sys

    path = tmp_path / "fleet.json"
    path.write_text(json.dumps(request()))
    done = subprocess.run(
        [sys.executable, "-m", "service.cli", "solve", str(path), "--solver", "cw"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    body = json.loads(done.stdout)
    assert [e["uav"] for e in body["fleet"]] == ["a", "b"] and body["makespan_s"] > 0
    path.write_text(json.dumps(request(origin={"lat": 48.137, "lon": 11.575})))
    command = [sys.executable, "-m", "service.cli", "solve", str(path), "--solver", "cw", "--format", "wpl"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "--uav-id is needed (one of a, b)" in done.stderr
    done = subprocess.run([*command, "--uav-id", "b"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("QGC WPL 110"), done.stderr


def test_each_uav_flies_its_committed_points_first(client):
    uavs = [
        {"id": "a", **POWERS, "start": {"x": 1500.0, "y": 0.0, "soc": 0.7}, "committed": [2, 1]},
        {"id": "b", **POWERS, "start": {"x": 500.0, "y": 0.0, "soc": 0.9}, "committed": [4]},
    ]
    r = client.post("/route", json=request(uavs=uavs))
    assert r.status_code == 200, r.text
    a, b = (entry["route"] for entry in r.json()["fleet"])
    assert a[:3] == [-1, 2, 1] and b[:2] == [-1, 4]
    r = client.post("/route", json=request(uavs=[uavs[0], {**uavs[1], "committed": [1]}]))
    assert r.status_code == 422 and r.json()["field"] == "uavs[1].committed"
    assert r.json()["details"][0]["uav_indices"] == [0, 1] and r.json()["point_indices"] == [1]
    r = client.post("/route", json=request(uavs=[uavs[0], {"id": "b", "committed": [4]}]))
    assert r.status_code == 422 and r.json()["field"] == "uavs[1].committed"  # without a start
