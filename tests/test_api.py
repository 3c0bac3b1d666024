"""POST /route and the service endpoints, through the real app with its lifespan."""

from __future__ import annotations

import math
import sys
import threading
import time
import types
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml
from api_support import (
    REPO,
    check_geodesic_legs,
    check_route_response,
    example,
    xy_request,
)
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.api.app import create_app
from service.api.planning import PlannerUnavailableError
from service.api.settings import Settings
from service.core.trips import trips_to_route
from service.planning import DecodingReport, ModelInfo, PlanResult

PLANNER_MODULE = "service.planning.learned"


def degraded_settings(**overrides) -> Settings:
    return Settings(degraded_ok=True, **overrides)


@pytest.fixture(scope="module")
def client():
    """The app as shipped: the learned planner when it loads, else the classical fallback."""
    with TestClient(create_app(degraded_settings())) as test_client:
        yield test_client


def metric_value(client: TestClient, metric_name: str, **labels: str) -> float:
    total = 0.0
    for line in client.get("/metrics").text.splitlines():
        if line.startswith("#") or not line.startswith(metric_name):
            continue
        series, value = line.rsplit(" ", 1)
        if series.split("{", 1)[0] != metric_name:
            continue
        if all(f'{k}="{v}"' in series for k, v in labels.items()):
            total += float(value)
    return total


# --- a fake learned planner behind the real seam (service.planning.learned.LearnedPlanner) ---


class FakePlanner:
    """One trip per point: always feasible. Subclasses break it on purpose."""

    model = ModelInfo("fake-policy", "7", "ab" * 32)
    threads_seen: list[str] = []
    budgets_seen: list[float] = []
    load_args: list = []

    @classmethod
    def load(cls, model_dir, threads):
        cls.load_args = [model_dir, threads]
        return cls()

    def warm_up(self) -> None:
        self.warmed = True

    def route(self, n: int) -> list[int]:
        return trips_to_route([[i] for i in range(1, n + 1)])

    def plan(self, instance, options, budget):
        type(self).threads_seen.append(threading.current_thread().name)
        type(self).budgets_seen.append(budget)
        decoding = DecodingReport("greedy", compute_ms=0.25, budget_ms=budget.total_ms, width=1)
        return PlanResult(self.route(instance.n_points), decoding, self.model)


class MissingPointPlanner(FakePlanner):
    def route(self, n):
        return super().route(n)[:-2]


class OverlongTripPlanner(FakePlanner):
    def route(self, n):
        return [0, *range(1, n + 1), 0]


class CrashingPlanner(FakePlanner):
    def plan(self, instance, options, budget):
        raise RuntimeError("onnxruntime exploded")


class SlowPlanner(FakePlanner):
    def plan(self, instance, options, budget):
        time.sleep(0.03)
        return super().plan(instance, options, budget)


class BrokenModelPlanner(FakePlanner):
    @classmethod
    def load(cls, model_dir, threads):
        raise FileNotFoundError(f"no manifest.json in {model_dir}")


@pytest.fixture
def use_planner(monkeypatch):
    def install(planner_cls):
        module = types.ModuleType(PLANNER_MODULE)
        module.LearnedPlanner = planner_cls
        monkeypatch.setitem(sys.modules, PLANNER_MODULE, module)
        planner_cls.threads_seen = []
        planner_cls.budgets_seen = []

    return install


def far_points(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n)
    radius = rng.uniform(3000.0, 9000.0, n)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)


# --- the shipped app ---


def test_api_md_example(client):
    payload = example()
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    body = response.json()
    check_route_response(payload, body)
    assert len(body["trips"]) == 1
    assert math.isclose(body["mission_time_s"], 993.956, rel_tol=1e-5)
    if body["route"] == [0, 1, 2, 0]:  # the API.md numbers, rounded there
        socs = [(leg["soc_depart"], leg["soc_arrive"]) for leg in body["legs"]]
        np.testing.assert_allclose(socs, [(1.0, 0.9505), (0.9505, 0.7686), (0.7686, 1.0)], atol=1e-4)
        assert math.isclose(body["legs"][2]["harvested_j"], 62104.8, rel_tol=1e-5)
    assert body["decoding"]["budget_ms"] == 200
    assert body["point_ids"] == ["tower-7", None]


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("max_charge_power_w", [None, 87.6])
def test_random_instances_are_feasible_and_recomputed(client, seed, max_charge_power_w):
    points = far_points(25 * seed, seed)
    payload = xy_request(points, charger={"max_charge_power_w": max_charge_power_w})
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    body = response.json()
    check_route_response(payload, body)
    assert len(body["trips"]) > 1


def test_one_point(client):
    payload = xy_request([[500.0, 0.0]])
    body = client.post("/route", json=payload).json()
    assert body["route"] == [0, 1, 0]
    check_route_response(payload, body)


def test_recharge_after_last_trip_counts_the_final_hover(client):
    payload = xy_request(
        far_points(12, 5), recharge_after_last_trip=True, charger={"max_charge_power_w": 87.6}
    )
    body = client.post("/route", json=payload).json()
    check_route_response(payload, body)
    assert body["final_recharge_s"] > 0
    assert math.isclose(
        body["hover_charge_time_s"], sum(t["hover_charge_s"] for t in body["trips"]), rel_tol=1e-9
    )


def test_wgs84_request(client):
    base = {"lat": 48.137, "lon": 11.575}
    points = [
        {"lat": 48.137 + dlat, "lon": 11.575 + dlon}
        for dlat, dlon in [(0.02, 0.01), (-0.03, 0.04), (0.01, -0.05)]
    ]
    payload = example(base=base, points=points)
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    body = response.json()
    check_route_response(payload, body)
    check_geodesic_legs(payload, body)
    assert body["coordinates"][0] == base


def test_rotor_parameters_and_power_override(client):
    payload = xy_request(
        far_points(10, 9) * 0.6, uav={"mass_kg": 1.2, "rotor_radius_m": 0.3, "speed_mps": 12.0}
    )
    check_route_response(payload, client.post("/route", json=payload).json())
    payload = xy_request(far_points(10, 9), uav={"flight_power_w": 70.0, "hover_power_w": 90.0})
    check_route_response(payload, client.post("/route", json=payload).json())


@pytest.mark.parametrize("decoding", ["auto", "greedy", "sample", "beam", "multistart"])
def test_every_decoding_name_is_accepted(client, decoding):
    payload = xy_request(far_points(15, 11), decoding=decoding, latency_budget_ms=100, seed=3)
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    check_route_response(payload, response.json())


def test_default_budget_is_reported(client):
    payload = example()
    del payload["latency_budget_ms"]
    assert client.post("/route", json=payload).json()["decoding"]["budget_ms"] == 200


def test_healthz_readyz(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    body = ready.json()
    assert ready.status_code == (200 if body["status"] == "ready" else 503)
    assert body["planner"] in ("learned", "classical")


def test_metrics_exposition(client):
    client.post("/route", json=example())
    client.post("/route", content=b"{", headers={"content-type": "application/json"})
    text = client.get("/metrics").text
    for name in (
        "uav_route_request_duration_seconds_bucket",
        "uav_route_inference_duration_seconds_bucket",
        "uav_route_instance_points_bucket",
        "uav_route_budget_misses_total",
        "uav_route_rejected_requests_total",
        "uav_route_requests_in_flight",
        "uav_route_model_info",
        "uav_route_ready",
    ):
        assert name in text, name
    assert 'le="0.001"' in text and 'le="10.0"' in text
    assert metric_value(client, "uav_route_rejected_requests_total", reason="malformed_json") >= 1
    assert metric_value(client, "uav_route_request_duration_seconds_count", status="200") >= 1
    assert metric_value(client, "uav_route_requests_in_flight") == 0
    if client.get("/readyz").json()["planner"] == "learned":  # the model shipped in checkpoints/
        pace = metric_value(client, "uav_route_cost_model_pace")
        assert pace == client.app.state.planner.planner.costs.pace and 0.25 <= pace <= 4.0
        speed = metric_value(client, "uav_route_cost_model_speed")
        assert speed == client.app.state.planner.planner.costs.speed and 0.5 <= speed <= 2.0
    assert metric_value(client, "uav_route_pyvrp_uncut_pace") >= 1.0  # classical planners too


def test_openapi_file_matches_the_app(client):
    committed = yaml.safe_load((REPO / "openapi.yaml").read_text())
    assert committed == client.get("/openapi.json").json(), "regenerate: python scripts/export_openapi.py"
    route = committed["paths"]["/route"]["post"]
    assert route["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/RouteRequest")
    assert {"200", "400", "401", "413", "415", "422"} <= set(route["responses"])


# --- the planner seam ---


def test_learned_planner_is_used_and_runs_in_a_worker_thread(use_planner):
    use_planner(FakePlanner)
    with TestClient(create_app(Settings(threads=3))) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 200
        assert ready.json()["model"]["name"] == "fake-policy"
        payload = xy_request(far_points(8, 1))
        body = client.post("/route", json=payload).json()
        check_route_response(payload, body)
        assert body["decoding"]["strategy"] == "greedy" and body["decoding"]["fallback"] is False
        assert body["model"]["name"] == "fake-policy"
        assert metric_value(client, "uav_route_model_info", name="fake-policy", planner="learned") == 1
    assert FakePlanner.load_args[1] == 3
    # the planner's budget counts from the request's arrival and ends before it, leaving time for
    # the check and the response; the response reports the request's
    seen = FakePlanner.budgets_seen[0]
    assert seen.total_ms == 200 and 0 < seen.deadline - seen.started < 0.2
    assert body["decoding"]["budget_ms"] == 200
    assert FakePlanner.threads_seen and all("AnyIO worker" in name for name in FakePlanner.threads_seen)


@pytest.mark.parametrize(
    ("planner_cls", "cause", "reason_text"),
    [
        (MissingPointPlanner, "infeasible_route", "points never visited"),
        (OverlongTripPlanner, "infeasible_route", "longer than the safe range"),
        (CrashingPlanner, "planner_error", "RuntimeError"),
    ],
)
def test_a_bad_planner_answer_falls_back_to_clarke_wright(use_planner, planner_cls, cause, reason_text):
    use_planner(planner_cls)
    with TestClient(create_app(Settings())) as client:
        payload = xy_request(far_points(20, 4))
        response = client.post("/route", json=payload)
        assert response.status_code == 200
        body = response.json()
        check_route_response(payload, body)
        assert body["decoding"]["fallback"] is True
        assert body["decoding"]["strategy"] in ("clarke-wright", "clarke-wright+refine")
        assert reason_text in body["decoding"]["fallback_reason"]
        assert "exploded" not in response.text  # no internals in the body
        assert metric_value(client, "uav_route_fallbacks_total", cause=cause) == 1


def test_missing_model_fails_start_up_with_a_clear_error(use_planner, tmp_path):
    use_planner(BrokenModelPlanner)
    with (
        pytest.raises(PlannerUnavailableError, match="UAV_ROUTE_DEGRADED_OK"),
        TestClient(create_app(Settings(model_dir=tmp_path))),
    ):
        pass


def test_empty_model_dir_fails_start_up_without_a_fake(tmp_path):
    with (
        pytest.raises(PlannerUnavailableError, match="cannot start"),
        TestClient(create_app(Settings(model_dir=tmp_path))),
    ):
        pass


def test_degraded_mode_serves_classical_routes_and_is_not_ready(use_planner, tmp_path):
    use_planner(BrokenModelPlanner)
    with TestClient(create_app(degraded_settings(model_dir=tmp_path))) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 503
        assert "no manifest.json" in ready.json()["reason"]
        assert client.get("/healthz").status_code == 200
        payload = xy_request(far_points(10, 2))
        body = client.post("/route", json=payload).json()
        check_route_response(payload, body)
        assert body["decoding"]["fallback"] is True
        assert "degraded" in body["decoding"]["fallback_reason"]
        assert metric_value(client, "uav_route_ready") == 0


def test_budget_misses_are_counted(use_planner):
    use_planner(SlowPlanner)
    with TestClient(create_app(Settings())) as client:
        client.post("/route", json=xy_request(far_points(5, 1), latency_budget_ms=1))
        client.post("/route", json=xy_request(far_points(5, 1), latency_budget_ms=5000))
        assert metric_value(client, "uav_route_budget_misses_total", strategy="greedy") == 1


class BarrierPlanner(FakePlanner):
    barrier = threading.Barrier(2, timeout=10)

    def plan(self, instance, options, budget):
        self.barrier.wait()  # both requests must be planning at the same time
        return super().plan(instance, options, budget)


def test_concurrent_requests_do_not_block_each_other(use_planner):
    use_planner(BarrierPlanner)
    with TestClient(create_app(Settings(max_concurrency=2))) as client:
        payload = xy_request(far_points(6, 3))
        with ThreadPoolExecutor(2) as pool:
            bodies = [
                f.result().json()
                for f in [pool.submit(client.post, "/route", json=payload) for _ in range(2)]
            ]
    assert [b["decoding"]["fallback"] for b in bodies] == [False, False]


# --- output formats (service.formats.render, imported lazily) ---


def test_format_uses_service_formats_render(monkeypatch, client):
    calls = []

    def render(fmt, body, instance, frame):
        calls.append((fmt, body["route"], instance.n_points))
        return "QGC WPL 110\n", "text/plain"

    module = types.ModuleType("service.formats")
    module.render = render
    monkeypatch.setitem(sys.modules, "service.formats", module)
    response = client.post("/route?format=wpl", json=example(origin={"lat": 48.137, "lon": 11.575}))
    assert response.status_code == 200
    assert response.text == "QGC WPL 110\n"
    assert response.headers["content-type"].startswith("text/plain")
    assert [(fmt, n) for fmt, _, n in calls] == [("wpl", 2)]


def test_format_unavailable_is_a_400(monkeypatch, client):
    monkeypatch.setitem(sys.modules, "service.formats", None)
    response = client.post("/route?format=geojson", json=example(origin={"lat": 48.137, "lon": 11.575}))
    assert response.status_code == 400
    assert response.json()["field"] == "format"


# --- API key ---


@pytest.fixture(scope="module")
def keyed_client():
    with TestClient(create_app(degraded_settings(api_key="s3cret-token"))) as test_client:
        yield test_client


@pytest.mark.parametrize(
    "headers",
    [
        {},
        {"Authorization": "Bearer wrong"},
        {"Authorization": "Basic s3cret-token"},
        {"Authorization": "Bearer "},
    ],
)
def test_api_key_required_when_configured(keyed_client, headers):
    response = keyed_client.post("/route", json=example(), headers=headers)
    assert response.status_code == 401
    assert response.headers["www-authenticate"] == "Bearer"
    body = response.json()
    assert body["field"] == "Authorization" and "API key" in body["error"]
    assert "s3cret" not in response.text


def test_api_key_accepted(keyed_client):
    response = keyed_client.post("/route", json=example(), headers={"Authorization": "Bearer s3cret-token"})
    assert response.status_code == 200
    assert keyed_client.get("/healthz").status_code == 200  # probes and scraping stay open
    assert keyed_client.get("/metrics").status_code == 200


def test_api_key_file(tmp_path: Path):
    key_file = tmp_path / "key"
    key_file.write_text("from-a-file\n")
    with TestClient(create_app(degraded_settings(api_key_file=key_file))) as client:
        assert client.post("/route", json=example()).status_code == 401
        ok = client.post("/route", json=example(), headers={"Authorization": "Bearer from-a-file"})
        assert ok.status_code == 200


def test_no_api_key_means_open(client):
    assert (
        client.post("/route", json=example(), headers={"Authorization": "Bearer anything"}).status_code == 200
    )
    assert client.post("/route", json=example()).status_code == 200


def test_the_spec_makes_the_api_key_optional(client):
    """A generated client must not demand a key that a server without one never asks for."""
    route = client.get("/openapi.json").json()["paths"]["/route"]["post"]
    assert {} in route["security"] and {"HTTPBearer": []} in route["security"]
    assert not any(p.get("in") == "header" and p.get("required") for p in route.get("parameters", []))


# --- settings and CLI ---


def test_settings_from_environment(monkeypatch):
    monkeypatch.setenv("UAV_ROUTE_MAX_POINTS", "3")
    monkeypatch.setenv("UAV_ROUTE_DEFAULT_BUDGET_MS", "50")
    monkeypatch.setenv("UAV_ROUTE_DEGRADED_OK", "true")
    settings = Settings()
    assert (settings.max_points, settings.default_budget_ms, settings.degraded_ok) == (3, 50.0, True)
    assert settings.port == 8000
    assert settings.model_dir == REPO / "checkpoints"


def test_settings_reject_both_key_sources(tmp_path):
    with pytest.raises(ValueError, match="not both"):
        Settings(api_key="a", api_key_file=tmp_path / "k")
    with pytest.raises(ValueError, match="cannot read"):
        Settings(api_key_file=tmp_path / "missing")


def test_cli_serve_flags_override_settings(monkeypatch):
    from service.cli import build_parser, serve_settings

    monkeypatch.setenv("UAV_ROUTE_PORT", "9100")
    args = build_parser().parse_args(
        ["serve", "--host", "0.0.0.0", "--model-dir", "/models", "--degraded-ok"]
    )
    settings = serve_settings(args)
    assert (settings.host, settings.port, str(settings.model_dir), settings.degraded_ok) == (
        "0.0.0.0",
        9100,
        "/models",
        True,
    )
    args = build_parser().parse_args(["serve", "--port", "8123", "--workers", "2"])
    assert (serve_settings(args).port, serve_settings(args).workers) == (8123, 2)


@pytest.mark.parametrize("fmt", ["geojson", "plan", "wpl"])
def test_real_formats(client, fmt):
    pytest.importorskip("service.formats")
    payload = example(origin={"lat": 48.137, "lon": 11.575})
    response = client.post(f"/route?format={fmt}", json=payload)
    assert response.status_code == 200, response.text
    assert response.content
    if fmt == "geojson":
        assert response.headers["content-type"].startswith("application/geo+json")
        assert response.json()["type"] == "FeatureCollection"


def test_geographic_format_of_an_xy_request_needs_origin(client):
    pytest.importorskip("service.formats")
    response = client.post("/route?format=geojson", json=example())
    assert response.status_code == 422
    assert response.json()["field"] == "origin"


def test_include_geojson(client):
    pytest.importorskip("service.formats")
    body = client.post("/route", json=example(origin={"lat": 48.1, "lon": 11.5}, include_geojson=True)).json()
    assert body["geojson"]["type"] == "FeatureCollection"
    assert len(body["route"]) == 4


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    points=st.lists(
        st.tuples(st.floats(-9000, 9000), st.floats(-9000, 9000)).filter(lambda p: math.hypot(*p) < 9500),
        min_size=1,
        max_size=40,
    ),
    limited=st.booleans(),
    recharge=st.booleans(),
    decoding=st.sampled_from(["auto", "greedy", "beam"]),
)
def test_property_every_answer_is_feasible_and_agrees_with_the_evaluator(
    client, points, limited, recharge, decoding
):
    payload = xy_request(
        points,
        charger={"max_charge_power_w": 87.6 if limited else None},
        recharge_after_last_trip=recharge,
        decoding=decoding,
    )
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    check_route_response(payload, response.json())
