"""Latency budgets in the caller's wall time (issue 30, item 7).

The response's `decoding.wall_ms` is the server's time from the request's arrival to the body
being ready; the budget and `uav_route_budget_misses_total` count on it. The timed test runs the
real model behind a real server and holds a 50 ms budget at n = 100 within a generous 40 ms by
the client's own clock (the tight figures are `uav-route bench --suite wall`, BENCHMARKS.md).
"""

from __future__ import annotations

import json
import sys
import threading
import time
import types

import httpx
import numpy as np
import pytest
from api_support import check_route_response, live_server, xy_request
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.api.settings import Settings
from service.core.trips import trips_to_route
from service.planning import DecodingReport, ModelInfo, PlanResult

PLANNER_MODULE = "service.planning.learned"


class QuickPlanner:
    """One trip per point, at once; remembers the budgets it was given."""

    model = ModelInfo("quick-test-planner", "1")
    budgets: list = []

    @classmethod
    def load(cls, model_dir, threads):
        return cls()

    def warm_up(self) -> None:
        pass

    def plan(self, instance, options, budget):
        type(self).budgets.append(budget)
        decoding = DecodingReport("greedy", compute_ms=0.25, budget_ms=budget.total_ms, width=1)
        return PlanResult(
            trips_to_route([[i] for i in range(1, instance.n_points + 1)]), decoding, self.model
        )


@pytest.fixture
def quick_planner(monkeypatch):
    module = types.ModuleType(PLANNER_MODULE)
    module.LearnedPlanner = QuickPlanner
    monkeypatch.setitem(sys.modules, PLANNER_MODULE, module)
    QuickPlanner.budgets = []
    return QuickPlanner


def points(n: int, seed: int, half_width_m: float = 3000.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-half_width_m, half_width_m, (n, 2))


def misses(client) -> float:
    for line in client.get("/metrics").text.splitlines():
        if line.startswith('uav_route_budget_misses_total{strategy="greedy"}'):
            return float(line.rsplit(" ", 1)[1])
    return 0.0


def test_wall_ms_is_reported_beside_compute_ms(quick_planner):
    with TestClient(create_app(Settings())) as client:
        payload = xy_request(points(20, 1), latency_budget_ms=200)
        began = time.perf_counter()
        response = client.post("/route", json=payload)
        client_ms = (time.perf_counter() - began) * 1000.0
    body = response.json()
    check_route_response(payload, body)
    decoding = body["decoding"]
    assert decoding["compute_ms"] == 0.25
    assert decoding["compute_ms"] <= decoding["wall_ms"] <= client_ms
    # the planner's budget starts when the request arrived, before its body was read and parsed
    budget = quick_planner.budgets[0]
    assert budget.total_ms == 200 and budget.started <= time.perf_counter() - decoding["wall_ms"] / 1000.0


def test_budget_misses_count_the_wall_time_not_the_planners(quick_planner, monkeypatch):
    """A fast planner and a slow response: the caller waited past the budget, so it is a miss."""
    import service.api.routes as routes

    real_build = routes.build_response

    def slow_build(*args, **kwargs):
        time.sleep(0.03)
        return real_build(*args, **kwargs)

    monkeypatch.setattr(routes, "build_response", slow_build)
    with TestClient(create_app(Settings())) as client:
        body = client.post("/route", json=xy_request(points(5, 2), latency_budget_ms=10)).json()
        assert body["decoding"]["compute_ms"] < 10 < 30 <= body["decoding"]["wall_ms"]
        assert misses(client) == 1
        body = client.post("/route", json=xy_request(points(5, 2), latency_budget_ms=5000)).json()
        assert body["decoding"]["wall_ms"] < 5000 and misses(client) == 1


def test_the_budget_counts_the_body_upload(quick_planner, tmp_path):
    """A body that arrives slowly uses up the caller's budget: wall_ms includes the upload."""
    import uvicorn

    app = create_app(Settings())
    config = uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    data = json.dumps(xy_request(points(5, 3), latency_budget_ms=40)).encode()

    def slow_body():
        yield data[:20]
        time.sleep(0.08)
        yield data[20:]

    try:
        headers = {"content-type": "application/json", "content-length": str(len(data))}
        response = httpx.post(
            f"http://127.0.0.1:{port}/route", content=slow_body(), headers=headers, timeout=30
        )
    finally:
        server.should_exit = True
        thread.join(timeout=10)
    assert response.status_code == 200, response.text
    decoding = response.json()["decoding"]
    assert decoding["wall_ms"] >= 80, decoding  # the upload counted ...
    assert quick_planner.budgets[0].left_ms() < 0  # ... so the planner got an expired budget


def test_the_real_model_holds_a_50_ms_budget_in_the_callers_wall_time(tmp_path):
    """50 ms at n = 50 and n = 100: every answer within 50 + 40 ms by the client's clock (kept-alive
    connection), every miss by `wall_ms` counted. At n = 50 (greedy about 5 ms) the model's
    decoding answers at least 10 of 12; at n = 100 (greedy 9-15 ms in a server on a 2 GHz Xeon,
    against the 20 ms `auto` lets it have with its safety factor) a fallback is allowed, but only
    for the cost model's prediction."""
    budget_ms, tolerance_ms = 50.0, 40.0
    with live_server(tmp_path) as url, httpx.Client(timeout=30) as client:
        answers = {}
        for n in (50, 100):
            payloads = [xy_request(points(n, seed), latency_budget_ms=budget_ms) for seed in range(4)]
            contents = [json.dumps(p).encode() for p in payloads]
            headers = {"content-type": "application/json"}
            for content in contents:  # untimed: the connection and the first requests
                client.post(f"{url}/route", content=content, headers=headers)
            answers[n] = []
            for k in range(12):
                began = time.perf_counter()
                response = client.post(f"{url}/route", content=contents[k % 4], headers=headers)
                wall_ms = (time.perf_counter() - began) * 1000.0
                body = response.json()
                assert response.status_code == 200, body
                check_route_response(payloads[k % 4], body)
                answers[n].append((wall_ms, body["decoding"], body["model"]["name"]))
        metrics = client.get(f"{url}/metrics").text
    for n, runs in answers.items():
        walls = [wall for wall, _, _ in runs]
        assert max(walls) < budget_ms + tolerance_ms, (n, walls)
        assert all(d["wall_ms"] <= wall for wall, d, _ in runs), (n, runs)
        fallbacks = [(d["fallback_reason"], model) for _, d, model in runs if d["fallback"]]
        # a fallback is answered by the classical planner and says so; the others by the model
        assert all(model == "classical-clarke-wright" for _, model in fallbacks), fallbacks
        assert all(model == "uav-route-attention" for _, d, model in runs if not d["fallback"]), runs
        assert all("predicted" in reason for reason, _ in fallbacks), fallbacks
        if n == 50:
            assert len(fallbacks) <= 2, fallbacks
    counted = sum(
        float(line.rsplit(" ", 1)[1])
        for line in metrics.splitlines()
        if line.startswith("uav_route_budget_misses_total{")
    )
    late = sum(d["wall_ms"] > budget_ms for runs in answers.values() for _, d, _ in runs)
    assert counted >= late  # every miss by wall_ms is counted
