"""Every kind of bad input gets a 4xx JSON ErrorBody naming the field and point indices; never a 500."""

from __future__ import annotations

import json

import pytest
from api_support import example, xy_request
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.api.app import create_app
from service.api.settings import Settings

JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def client():
    app = create_app(Settings(degraded_ok=True, max_points=50, max_body_bytes=64 * 1024))
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def assert_error(response, status: int, field: str | None, indices: list[int], text: str) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/json"
    body = response.json()
    assert set(body) == {"error", "field", "point_indices", "details"}
    assert body["field"] == field, body
    assert body["point_indices"] == indices, body
    assert text.lower() in body["error"].lower(), body
    assert "Traceback" not in response.text
    return body


def with_point(index: int, point: dict, n: int = 3) -> dict:
    points = [{"x": 500.0 * (k + 1), "y": 100.0} for k in range(n)]
    points[index] = point
    return example(points=points)


def nested(section: str, **values) -> dict:
    payload = example()
    payload[section] = {**payload[section], **values}
    return payload


RAW_CASES = {
    "truncated JSON": (b'{"base": {"x": 0', 400, None, [], "malformed JSON"),
    "empty body": (b"", 400, None, [], "malformed JSON"),
    "not UTF-8": (b"\xff\xfe{}", 400, None, [], "malformed JSON"),
    "trailing comma": (
        b'{"base": {"x": 0, "y": 0}, "points": [{"x": 1, "y": 2},]}',
        400,
        None,
        [],
        "malformed",
    ),
    "NaN literal in a point": (
        b'{"base": {"x": 0, "y": 0}, "points": [{"x": 1, "y": 2}, {"x": 3, "y": NaN}]}',
        422,
        "points[1].y",
        [2],
        "finite",
    ),
    "Infinity literal in the base": (
        b'{"base": {"x": -Infinity, "y": 0}, "points": [{"x": 1, "y": 2}]}',
        422,
        "base.x",
        [0],
        "finite",
    ),
    "overflowing number": (
        b'{"base": {"x": 0, "y": 0}, "points": [{"x": 1e999, "y": 2}]}',
        422,
        "points[0].x",
        [1],
        "finite",
    ),
    "NaN in uav": (
        b'{"base": {"x": 0, "y": 0}, "points": [{"x": 1, "y": 2}], "uav": {"battery_wh": NaN}}',
        422,
        "uav.battery_wh",
        [],
        "finite",
    ),
    "array body": (b"[1, 2]", 422, None, [], "JSON object"),
    "too deeply nested": (b'{"base": ' + b"[" * 5000 + b"]" * 5000 + b"}", 400, None, [], "malformed JSON"),
}


@pytest.mark.parametrize("case", list(RAW_CASES))
def test_raw_body(client, case):
    raw, status, field, indices, text = RAW_CASES[case]
    assert_error(client.post("/route", content=raw, headers=JSON), status, field, indices, text)


CASES = {
    # field types: strict, no coercion
    "string for a number": (with_point(0, {"x": "500", "y": 1.0}), 422, "points[0].x", [1], "valid number"),
    "boolean for a number": (nested("uav", speed_mps=True), 422, "uav.speed_mps", [], "valid number"),
    "number for a boolean": (
        example(recharge_after_last_trip=1),
        422,
        "recharge_after_last_trip",
        [],
        "boolean",
    ),
    "string for a boolean": (example(augment="false"), 422, "augment", [], "boolean"),
    "float for an integer": (example(samples=8.0), 422, "samples", [], "integer"),
    "null coordinate": (with_point(2, {"x": None, "y": 1.0}), 422, "points[2].x", [3], "number"),
    "point not an object": (example(points=[5]), 422, "points[0]", [1], "{x, y}"),
    "id too long": (
        with_point(1, {"x": 1.0, "y": 1.0, "id": "a" * 201}),
        422,
        "points[1].id",
        [2],
        "at most 200",
    ),
    # structure
    "missing points": ({"base": {"x": 0.0, "y": 0.0}}, 422, "points", [], "required"),
    "no points": (example(points=[]), 422, "points", [], "at least 1"),
    "missing base": ({"points": [{"x": 1.0, "y": 2.0}]}, 422, "base", [0], "required"),
    "unknown top-level field": (example(algorithm="fast"), 422, "algorithm", [], "extra"),
    "unknown point field": (with_point(1, {"x": 1.0, "y": 2.0, "z": 3.0}), 422, "points[1].z", [2], "extra"),
    "unknown coordinate kind": (
        with_point(0, {"east": 1.0, "north": 2.0}),
        422,
        "points[0]",
        [1],
        "{lat, lon}",
    ),
    "half x/y half lat/lon": (with_point(0, {"x": 1.0, "lat": 2.0}), 422, "points[0]", [1], "either"),
    "mixed coordinate kinds": (
        with_point(1, {"lat": 48.1, "lon": 11.5}),
        422,
        "points",
        [2],
        "coordinate kind",
    ),
    "lat/lon base, x/y points": (
        example(base={"lat": 48.1, "lon": 11.5}, points=[{"lat": 48.11, "lon": 11.5}, {"x": 1.0, "y": 1.0}]),
        422,
        "points",
        [2],
        "coordinate kind",
    ),
    "latitude out of range": (
        example(
            base={"lat": 48.1, "lon": 11.5}, points=[{"lat": 48.11, "lon": 11.5}, {"lat": 91.0, "lon": 11.5}]
        ),
        422,
        "points[1].lat",
        [2],
        "less than or equal to 90",
    ),
    "base longitude out of range": (
        example(base={"lat": 48.1, "lon": -180.5}, points=[{"lat": 48.11, "lon": 11.5}]),
        422,
        "base.lon",
        [0],
        "greater than or equal to -180",
    ),
    # instance rules
    "too many points": (xy_request([[10.0 * k, 5.0] for k in range(51)]), 422, "points", [], "limit of 50"),
    "duplicate ids": (
        example(
            points=[
                {"x": 1.0, "y": 1.0, "id": "a"},
                {"x": 2.0, "y": 2.0, "id": "b"},
                {"x": 3.0, "y": 3.0, "id": "a"},
            ]
        ),
        422,
        "points",
        [1, 3],
        "duplicate",
    ),
    "unreachable points": (
        xy_request([[100.0, 0.0], [0.0, 15000.0], [200.0, 0.0], [-12000.0, 0.0]]),
        422,
        "points",
        [2, 4],
        "2 (points[1]), 4 (points[3])",
    ),
    "zero speed": (nested("uav", speed_mps=0.0), 422, "uav.speed_mps", [], "> 0"),
    "negative speed": (nested("uav", speed_mps=-10.0), 422, "uav.speed_mps", [], "> 0"),
    "negative battery": (nested("uav", battery_wh=-1.0), 422, "uav.battery_wh", [], "> 0"),
    "soc_min of 1": (nested("uav", soc_min=1.0), 422, "uav.soc_min", [], "[0, 1)"),
    "negative soc_min": (nested("uav", soc_min=-0.1), 422, "uav.soc_min", [], "[0, 1)"),
    "flight power without hover power": (
        nested("uav", flight_power_w=60.0),
        422,
        "uav.hover_power_w",
        [],
        "together",
    ),
    "negative rotor radius": (nested("uav", rotor_radius_m=-0.25), 422, "uav.rotor_radius_m", [], "> 0"),
    "charger that cannot recharge": (
        nested("charger", tx_power_dbw=0.0),
        422,
        "charger",
        [],
        "cannot recharge",
    ),
    "efficiency above 1": (
        nested("charger", rf_dc_efficiency=1.5),
        422,
        "charger.rf_dc_efficiency",
        [],
        "<= 1",
    ),
    "negative charge limit": (
        nested("charger", max_charge_power_w=-5.0),
        422,
        "charger.max_charge_power_w",
        [],
        "> 0",
    ),
    # decoding options
    "unknown decoding name": (example(decoding="fastest"), 422, "decoding", [], "'beam'"),
    "negative budget": (example(latency_budget_ms=-5), 422, "latency_budget_ms", [], "greater than 0"),
    "zero budget": (example(latency_budget_ms=0), 422, "latency_budget_ms", [], "greater than 0"),
    "zero samples": (example(samples=0), 422, "samples", [], "greater than or equal to 1"),
    "string beam width": (example(beam_width="8"), 422, "beam_width", [], "integer"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_request(client, case):
    payload, status, field, indices, text = CASES[case]
    body = assert_error(client.post("/route", json=payload), status, field, indices, text)
    if body["details"]:
        assert body["details"][0]["field"] == field


def test_every_problem_is_listed_in_details(client):
    payload = example(points=[{"x": "1", "y": 0.0}, {"x": 1.0, "y": float("1e3")}, {"x": 2.0, "y": None}])
    body = client.post("/route", json=payload).json()
    assert body["point_indices"] == [1, 3]
    assert [d["field"] for d in body["details"]] == ["points[0].x", "points[2].y"]
    assert "1 more" in body["error"]


def test_body_too_large_is_413(client):
    big = json.dumps(xy_request([[1.0, 1.0]] * 40, padding="x" * 70_000)).encode()
    assert_error(client.post("/route", content=big, headers=JSON), 413, None, [], "exceeds the limit")


def test_chunked_body_too_large_is_413(client):
    def chunks():
        yield b'{"base": {"x": 0, "y": 0}, "points": ['
        for _ in range(3000):
            yield b'{"x": 1.0, "y": 2.0}, '
        yield b'{"x": 1.0, "y": 2.0}]}'

    assert_error(client.post("/route", content=chunks(), headers=JSON), 413, None, [], "exceeds the limit")


def test_wrong_content_type_is_415(client):
    response = client.post("/route", content=json.dumps(example()), headers={"content-type": "text/plain"})
    assert_error(response, 415, "Content-Type", [], "application/json")


def test_missing_content_type_is_accepted(client):
    assert client.post("/route", content=json.dumps(example()).encode()).status_code == 200


def test_unknown_format_is_422(client):
    assert_error(client.post("/route?format=kml", json=example()), 422, "format", [], "'wpl'")


def test_unknown_path_and_method(client):
    assert_error(client.get("/nowhere"), 404, None, [], "not found")
    assert_error(client.get("/route"), 405, None, [], "method not allowed")


def test_default_point_limit_is_1000():
    with TestClient(create_app(Settings(degraded_ok=True))) as client:
        response = client.post("/route", json=xy_request([[1.0 + k, 1.0] for k in range(1001)]))
    assert_error(response, 422, "points", [], "1001 task points exceed the limit of 1000")


def test_rejections_are_counted_by_reason(client):
    client.post("/route", json=with_point(1, {"lat": 48.1, "lon": 11.5}))
    text = client.get("/metrics").text
    assert 'uav_route_rejected_requests_total{reason="mixed_coordinates"}' in text
    assert 'uav_route_request_duration_seconds_count{status="422",strategy="none"}' in text


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
UAV_FIELDS = ["speed_mps", "battery_wh", "soc_min", "mass_kg", "rotor_radius_m", "blade_angular_velocity"]
CHARGER_FIELDS = ["tx_power_dbw", "frequency_hz", "rf_dc_efficiency", "hover_height_m", "max_charge_power_w"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    uav=st.dictionaries(st.sampled_from(UAV_FIELDS), finite, max_size=3),
    charger=st.dictionaries(st.sampled_from(CHARGER_FIELDS), finite, max_size=2),
    coords=st.lists(st.tuples(finite, finite), min_size=1, max_size=4),
)
def test_any_parameters_give_a_route_or_a_4xx(client, uav, charger, coords):
    payload = xy_request(coords, uav=uav, charger={**example()["charger"], **charger})
    response = client.post("/route", json=payload)
    assert response.status_code in (200, 422), response.text
    body = response.json()
    if response.status_code == 200:
        assert sorted(p for p in body["route"] if p) == list(range(1, len(coords) + 1))
        assert all(t["distance_m"] <= body["max_trip_distance_m"] * (1 + 1e-9) for t in body["trips"])
    else:
        assert body["error"] and "Traceback" not in response.text


def test_slow_body_is_408():
    import anyio
    from starlette.requests import Request

    from service.api.errors import ApiError
    from service.api.intake import read_body

    async def receive():
        await anyio.sleep(2)
        return {"type": "http.request", "body": b"{}", "more_body": False}

    async def read():
        request = Request({"type": "http", "method": "POST", "path": "/route", "headers": []}, receive)
        with pytest.raises(ApiError) as refused:
            await read_body(request, limit=1000, timeout_s=0.05)
        assert refused.value.status_code == 408 and refused.value.reason == "body_timeout"

    anyio.run(read)


def test_budget_above_the_server_limit_is_422_naming_the_field():
    with TestClient(create_app(Settings(degraded_ok=True, max_budget_ms=500.0))) as client:
        body = {"base": {"x": 0, "y": 0}, "points": [{"x": 100, "y": 0}], "latency_budget_ms": 501.0}
        response = client.post("/route", json=body)
        assert response.status_code == 422
        assert response.json()["field"] == "latency_budget_ms"
        assert "above this server's limit of 500 ms" in response.json()["error"]
        assert client.post("/route", json=dict(body, latency_budget_ms=500.0)).status_code == 200


def test_default_budget_above_the_limit_is_a_settings_error():
    with pytest.raises(ValueError, match="UAV_ROUTE_MAX_BUDGET_MS"):
        Settings(default_budget_ms=2000.0, max_budget_ms=1000.0)


def test_parameters_that_make_no_model_name_the_charger_or_the_uav(client):
    """Schema-valid parameters whose model overflows (found by the fuzz test): a 422 naming the
    part at fault, the charger here (a 1e-308 Hz carrier), else the UAV."""
    payload = {
        "base": {"x": 0.0, "y": 0.0},
        "points": [{"x": 0.0, "y": 0.0}],
        "charger": {"activation_power_dbw": 0.0, "frequency_hz": 1.1125369292536007e-308},
    }
    body = assert_error(client.post("/route", json=payload), 422, "charger", [], "out of any usable range")
    assert body["error"] == "the charger parameters are out of any usable range"
