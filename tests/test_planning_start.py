"""Planning from a start state: the first trip flies the committed points, then the best tail."""

import numpy as np
import pytest

from service.core import Instance
from service.core.evaluate import evaluate_route
from service.core.start import StartState
from service.planning import ClassicalPlanner, PlanOptions
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.first_trip import attach_first_trip, base_problem
from service.timing import Budget


def test_the_worked_vector_goes_home_first():
    instance = Instance.build(
        [0.0, 0.0], [[3000.0, 4000.0]], hover_s=[60.0], start=StartState.at(3000.0, 0.0, 0.5)
    )
    result = ClassicalPlanner(reason=None).plan(instance, PlanOptions(), Budget.start(200.0))
    assert result.route == [-1, 0, 1, 0]
    assert evaluate_route(instance, result.route).mission_time_s == pytest.approx(1360.0, abs=0.1)


def test_committed_points_are_flown_first_and_nearby_points_join_them():
    # the UAV is 4 km east with 45 % (6.3 km of range); it committed to point 1 (4.5 km east); point 2
    # is next to it, the others 3 km west of the base: the first trip takes 2 as well, not the others
    points = [[4500.0, 0.0], [4500.0, 300.0], [-3000.0, 0.0], [-3000.0, 500.0]]
    instance = Instance.build([0.0, 0.0], points, start=StartState.at(4000.0, 0.0, 0.45, committed=(1,)))
    result = ClassicalPlanner(reason=None).plan(instance, PlanOptions(), Budget.start(200.0))
    assert result.route[:3] == [-1, 1, 2] and result.route[3] == 0
    evaluation = evaluate_route(instance, result.route)
    assert sorted(evaluation.trips[1].points) == [3, 4]


def test_every_point_committed():
    instance = Instance.build(
        [0.0, 0.0], [[1000.0, 0.0], [1000.0, 800.0]], start=StartState.at(0.0, 0.0, 1.0, (2, 1))
    )
    result = ClassicalPlanner(reason=None).plan(instance, PlanOptions(), Budget.start(50.0))
    assert result.route == [-1, 2, 1, 0]


def test_the_first_trip_is_never_worse_than_going_home_first():
    rng = np.random.default_rng(5)
    for seed in range(6):
        points = rng.uniform(-5000.0, 5000.0, (40, 2))
        start = StartState.at(*rng.uniform(-3000.0, 3000.0, 2), soc=float(rng.uniform(0.4, 1.0)))
        instance = Instance.build([0.0, 0.0], points, start=start)
        base = base_problem(instance)
        base_trips = base.to_original(clarke_wright_trips(base.instance))
        trips = attach_first_trip(instance, base_trips)
        home_first = [[]] + base_trips
        from service.core.trips import order_trips, trips_mission_time_s, trips_to_route

        chosen = trips_mission_time_s(instance, order_trips(instance, trips))
        assert chosen <= trips_mission_time_s(instance, order_trips(instance, home_first)) + 1e-6, seed
        evaluate_route(instance, trips_to_route(order_trips(instance, trips), from_start=True))


def test_the_learned_planner_plans_from_a_start():
    from pathlib import Path

    pytest.importorskip("onnxruntime")
    from service.planning.learned import LearnedPlanner, PlannerSettings

    planner = LearnedPlanner.load(
        Path(__file__).resolve().parents[1] / "checkpoints" / "policy",
        settings=PlannerSettings(policy_gap_limit_pct=None),
    )
    rng = np.random.default_rng(8)
    points = rng.uniform(-4000.0, 4000.0, (50, 2))
    instance = Instance.build([0.0, 0.0], points, start=StartState.at(1000.0, -2000.0, 0.7, committed=(3,)))
    for options in (PlanOptions(decoding="greedy"), PlanOptions()):
        result = planner.plan(instance, options, Budget.start(300.0))
        assert result.route[:2] == [-1, 3]
        evaluate_route(instance, result.route)
        assert result.decoding.stages[-1].name == "first-trip"
        assert not result.decoding.fallback
