"""Re-planning against an incumbent: the answer is never worse than the UAV's current plan, repaired."""

import numpy as np
import pytest
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.api.settings import Settings
from service.core import Instance
from service.core.evaluate import evaluate_route
from service.core.start import StartState
from service.planning import ClassicalPlanner, PlanOptions
from service.planning.incumbent import repaired_incumbent
from service.timing import Budget


def test_missing_points_are_inserted_where_they_cost_least():
    # the incumbent flies 1 then 2; point 3 goes where it lengthens the trip least (by brute force)
    instance = Instance.build([0.0, 0.0], [[2000.0, 0.0], [4000.0, 0.0], [3000.0, 900.0]])
    options = [[3, 1, 2], [1, 3, 2], [1, 2, 3]]
    best = min(options, key=lambda t: evaluate_route(instance, [0, *t, 0]).distance_m)
    trips = repaired_incumbent(instance, [0, 1, 2, 0])
    assert len(trips) == 1 and sorted(trips[0]) == [1, 2, 3]
    got = evaluate_route(instance, [0, *trips[0], 0]).distance_m
    assert got == pytest.approx(evaluate_route(instance, [0, *best, 0]).distance_m)


def test_an_incumbent_from_elsewhere_is_not_used():
    start = StartState.at(1000.0, 0.0, 0.8, committed=(2,))
    instance = Instance.build([0.0, 0.0], [[2000.0, 0.0], [1500.0, 500.0]], start=start)
    assert repaired_incumbent(instance, [0, 1, 2, 0]) is None  # not from the start
    assert repaired_incumbent(instance, [-1, 1, 2, 0]) is None  # does not fly the committed point first
    assert repaired_incumbent(instance, [-1, 2, 0]) == [[2, 1]]


def test_the_answer_is_never_worse_than_the_incumbent():
    rng = np.random.default_rng(3)
    planner = ClassicalPlanner(reason=None)
    for seed in range(5):
        points = rng.uniform(-4000.0, 4000.0, (30, 2))
        instance = Instance.build([0.0, 0.0], points, start=StartState.at(500.0, 500.0, 0.9))
        good = planner.plan(instance, PlanOptions(), Budget.start(300.0))
        # a tiny budget plans worse than the incumbent from a long budget: the incumbent is kept
        result = planner.plan(
            instance, PlanOptions(refine=False, incumbent=tuple(good.route)), Budget.start(1.0)
        )
        assert (
            evaluate_route(instance, result.route).mission_time_s
            <= evaluate_route(instance, good.route).mission_time_s + 1e-6
        ), seed


def test_the_incumbent_over_http():
    body = {
        "base": {"x": 0.0, "y": 0.0},
        "points": [{"x": 2000.0, "y": 0.0}, {"x": 4000.0, "y": 0.0}, {"x": 3000.0, "y": 100.0}],
        "start": {"x": 1000.0, "y": 0.0, "soc": 0.9},
        "incumbent": [-1, 1, 2, 0],
        "decoding": "greedy",
    }
    with TestClient(create_app(Settings())) as client:
        response = client.post("/route", json=body)
        assert response.status_code == 200, response.text
        route = response.json()["route"]
        assert route[:2] == [-1, 1] and sorted(route[2:-1]) == [2, 3]
        for bad, fragment in (
            ([0, 1, 2, 0], "begin at -1"),
            ([-1, 1, 1, 0], "more than once"),
            ([-1, 7, 0], "outside"),
        ):
            response = client.post("/route", json={**body, "incumbent": bad})
            assert response.status_code == 422 and response.json()["field"] == "incumbent", response.text
            assert fragment in response.json()["error"]


def test_a_repaired_incumbent_is_feasible_or_not_used():
    instance = Instance.build([0.0, 0.0], [[9000.0, 0.0], [0.0, 9000.0], [-9000.0, 0.0]])
    trips = repaired_incumbent(instance, [0, 1, 0])  # 2 and 3 fit no trip of 1: trips of their own
    assert sorted(map(sorted, trips)) == [[1], [2], [3]]
    assert repaired_incumbent(instance, [0, 2, 1, 0]) is None  # 30.7 km in one trip: not a plan
