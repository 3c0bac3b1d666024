"""Clarke-Wright's merge order by link weight and the best of several weights."""

import time

import numpy as np

from service.core import Instance
from service.core.evaluate import route_problems
from service.core.trips import order_trips, trips_mission_time_s, trips_to_route
from service.solvers.clarke_wright import SAVINGS_LINK_WEIGHTS, best_savings_trips, clarke_wright_trips


def three_points() -> Instance:
    """q = (4000, 0), r = (4000, 2000), s = (3000, -500) around a base at 0, scaled so that the
    range is 10 500 m. Pair q-r saves 4000 + 4472 - 2000 = 6472 m, q-s 4000 + 3041 - 1118 = 5923 m;
    with the link weighed twice their keys are 4472 and 4805, so q-s merges first. Trip q-r is
    10 472 m and q-s 8 159 m long, all three at least 10 631 m: only one pair fits a trip."""
    probe = Instance.build([0.0, 0.0], [[1.0, 0.0]])
    scale = probe.max_trip_distance_m / 10500.0
    xy = np.array([[4000.0, 0.0], [4000.0, 2000.0], [3000.0, -500.0]]) * scale
    return Instance.build([0.0, 0.0], xy)


def test_the_link_weight_decides_which_pair_merges_first():
    instance = three_points()
    assert sorted(map(sorted, clarke_wright_trips(instance))) == [[1, 2], [3]]
    assert sorted(map(sorted, clarke_wright_trips(instance, link_weight=2.0))) == [[1, 3], [2]]


def test_the_best_weight_is_kept_and_a_past_deadline_runs_only_the_first():
    instance = three_points()
    # {q, r}, {s}: 10 472 + 2 x 3 041 m of flight; {q, s}, {r}: 8 159 + 2 x 4 472 m, longer
    assert sorted(map(sorted, best_savings_trips(instance, None, (2.0, 1.0)))) == [[1, 2], [3]]
    past = time.perf_counter() - 1.0
    assert sorted(map(sorted, best_savings_trips(instance, past, (2.0, 1.0)))) == [[1, 3], [2]]


def test_every_weight_keeps_the_range_and_the_best_is_the_shortest():
    rng = np.random.default_rng(7)
    instance = Instance.build([0.0, 0.0], rng.uniform(0.0, 7000.0, (300, 2)))  # base at a corner
    missions = []
    for weight in SAVINGS_LINK_WEIGHTS:
        trips = order_trips(instance, clarke_wright_trips(instance, link_weight=weight))
        assert route_problems(instance, trips_to_route(trips)) == []
        missions.append(trips_mission_time_s(instance, trips))
    best = trips_mission_time_s(instance, order_trips(instance, best_savings_trips(instance)))
    assert best == min(missions)
