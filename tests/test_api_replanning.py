"""POST /route with a start state and task hover times (PROBLEM.md section 6), re-checked by hand.

`check_section6_response` recomputes every leg from the coordinates with its own plain loop
(not the service's evaluator): energy from the start's soc, each hover at P(0) after arrival,
the final-leg harvest, each trip's range rule and the mission time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.api.settings import Settings
from service.core.charging import ChargerParams
from service.core.uav import UavParams

RTOL = 1e-6


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings())) as c:
        yield c


def close(a: float, b: float, atol: float = 1e-6) -> bool:
    return math.isclose(a, b, rel_tol=RTOL, abs_tol=atol)


def check_section6_response(payload: dict, body: dict) -> None:
    uav, charger = UavParams(), ChargerParams(**(payload.get("charger") or {}))
    p_fly, p_hover, speed = uav.flight_power_w, uav.hover_power_w, uav.speed_mps
    e_full = uav.battery_j
    rate_w = charger.hover_charge_rate_w(p_hover)
    xy = {0: (payload["base"]["x"], payload["base"]["y"])}
    hover = {0: 0.0}
    for i, p in enumerate(payload["points"], start=1):
        xy[i] = (p["x"], p["y"])
        hover[i] = p.get("hover_s", 0.0)
    start = payload.get("start")
    if start is not None:
        xy[-1] = (start["x"], start["y"])
    route = body["route"]
    assert route[0] == (-1 if start else 0) and route[-1] == 0
    assert sorted(p for p in route if p > 0) == list(range(1, len(payload["points"]) + 1))
    committed = payload.get("committed") or []
    assert route[1 : 1 + len(committed)] == committed
    energy = start["soc"] * e_full if start else e_full
    trip_j, trip_depart, recharge, flight_m, task_s = 0.0, energy, [], 0.0, 0.0
    for leg, a, b in zip(body["legs"], route[:-1], route[1:]):
        assert (leg["from"], leg["to"]) == (a, b)
        d = math.dist(xy[a], xy[b])
        flight_m += d
        assert close(leg["distance_m"], d) and close(leg["soc_depart"], energy / e_full)
        energy -= p_fly * d / speed
        trip_j += p_fly * d / speed
        if b == 0:
            gain = min(float(charger.approach_harvest_j(d, speed, p_fly)), e_full - energy)
            energy += gain
            assert close(leg["soc_arrive"], energy / e_full)
            # the range rule: flight plus task hovers within (soc at departure - soc_min) E_full
            assert trip_j <= (trip_depart / e_full - uav.soc_min) * e_full * (1 + 1e-9)
            recharge.append((e_full - energy) / rate_w)
            energy, trip_j, trip_depart = e_full, 0.0, e_full
        else:
            assert close(leg["soc_arrive"], energy / e_full)  # before the hover
            energy -= p_hover * hover[b]
            trip_j += p_hover * hover[b]
            task_s += hover[b]
    counted = sum(recharge[:-1])
    assert close(body["task_hover_time_s"], task_s)
    assert close(body["hover_charge_time_s"], counted)
    assert close(body["mission_time_s"], flight_m / speed + task_s + counted)


def request(points, **fields) -> dict:
    return {"base": {"x": 0.0, "y": 0.0}, "points": points, **fields}


def test_the_worked_vector_over_http(client):
    payload = request(
        [{"x": 3000.0, "y": 4000.0, "hover_s": 60.0}], start={"x": 3000.0, "y": 0.0, "soc": 0.5}
    )
    body = client.post("/route", json=payload).json()
    assert body["route"] == [-1, 0, 1, 0]
    assert body["mission_time_s"] == pytest.approx(1360.0, abs=0.1)
    assert body["legs"][0]["from"] == -1
    check_section6_response(payload, body)


@pytest.mark.parametrize("charger", [{}, {"max_charge_power_w": 87.6}])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_replanning_requests_are_feasible_and_reported_exactly(client, seed, charger):
    rng = np.random.default_rng(seed)
    n = [12, 40, 90][seed]
    pts = rng.uniform(-4000.0, 4000.0, (n, 2))
    near = np.argsort(np.hypot(*(pts - [1500.0, -800.0]).T))[:2] + 1
    payload = request(
        [
            {"x": float(x), "y": float(y), "hover_s": float(h)}
            for (x, y), h in zip(pts, rng.uniform(0, 90, n))
        ],
        start={"x": 1500.0, "y": -800.0, "soc": 0.75},
        committed=[int(c) for c in near],
        charger=charger,
        latency_budget_ms=300,
    )
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    check_section6_response(payload, response.json())


@pytest.mark.parametrize(
    "fields, field",
    [
        ({"start": {"x": 9000.0, "y": 0.0, "soc": 0.25}}, "start"),
        ({"start": {"x": 0.0, "y": 0.0, "soc": 1.5}}, "start.soc"),
        ({"start": {"x": 0.0, "y": 0.0, "soc": 0.0}}, "start.soc"),
        ({"start": {"x": 0.0, "y": 0.0, "soc": 0.5}, "committed": [3]}, "committed"),
        ({"start": {"x": 0.0, "y": 0.0, "soc": 0.5}, "committed": [1, 1]}, "committed"),
        ({"committed": [1]}, "committed"),
        ({"start": {"lat": 1.0, "lon": 2.0, "soc": 0.5}}, "start"),
    ],
)
def test_bad_start_states_are_422_naming_the_field(client, fields, field):
    payload = request([{"x": 3000.0, "y": 4000.0}, {"x": 100.0, "y": 0.0}], **fields)
    response = client.post("/route", json=payload)
    assert response.status_code == 422 and response.json()["field"] == field, response.text


def test_a_negative_hover_is_422_naming_the_point(client):
    payload = request([{"x": 3000.0, "y": 4000.0}, {"x": 100.0, "y": 0.0, "hover_s": -1.0}])
    response = client.post("/route", json=payload)
    assert response.status_code == 422 and response.json()["field"] == "points[1].hover_s"


def test_exports_start_at_the_current_position(client):
    payload = request(
        [{"x": 100.0, "y": 0.0, "hover_s": 30.0}, {"x": 0.0, "y": 1000.0}],
        start={"x": 500.0, "y": 500.0, "soc": 0.6},
        origin={"lat": 48.0, "lon": 11.0},
    )
    geo = client.post("/route?format=geojson", json=payload).json()
    start = [f for f in geo["features"] if f["properties"]["kind"] == "start"]
    assert len(start) == 1 and start[0]["properties"]["soc"] == 0.6
    first_trip = next(f for f in geo["features"] if f["properties"].get("kind") == "trip")
    assert first_trip["geometry"]["coordinates"][0] == start[0]["geometry"]["coordinates"]
    wpl = client.post("/route?format=wpl", json=payload).text.splitlines()
    first_item = wpl[2].split("\t")
    assert first_item[3] == "16"  # a waypoint at the start, not a take-off from the base
    lon, lat = start[0]["geometry"]["coordinates"]
    assert float(first_item[8]) == pytest.approx(lat) and float(first_item[9]) == pytest.approx(lon)
    holds = [row.split("\t")[4] for row in wpl[2:] if row.split("\t")[3] == "16"]
    assert "30.000000" in holds  # the task hover is the waypoint's hold time
