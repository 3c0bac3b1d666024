"""The sweep construction and where it is the classical start (service/solvers/sweep.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from service.core import Instance
from service.core.evaluate import evaluate_route
from service.core.start import StartState
from service.core.trips import trips_to_route
from service.planning.classical import ClassicalPlanner
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.sweep import (
    SWEEP_MAX_BUDGET_MS,
    SWEEP_MIN_POINTS,
    classical_start,
    sweep_pays,
    sweep_trips,
)
from service.timing import Budget
from tests.conftest import LIMITED_CHARGER
from tests.test_local_search import assert_feasible_trips

RANGE_M = Instance.build([0.0, 0.0], [[1.0, 0.0]]).max_trip_distance_m


def polar(radius_m: float, degrees: list[float]) -> list[list[float]]:
    return [[radius_m * math.cos(math.radians(a)), radius_m * math.sin(math.radians(a))] for a in degrees]


def test_points_join_the_open_trip_while_it_keeps_its_range():
    # five points at r = R/3 from the base, at 100, 0, 20, 90 and 10 degrees (points 1-5). The
    # widest gap (100 -> 360 degrees) is where the sweep starts: 0, 10, 20 degrees make a trip of
    # 2r + 2 * 2r sin(5 deg) = 0.783 R; 90 degrees would add 2r sin(35 deg) = 1.147 r (1.165 R in
    # all), so it opens the next trip, which 100 degrees joins (2r + 2r sin(5 deg) = 0.725 R)
    instance = Instance.build([0.0, 0.0], polar(RANGE_M / 3.0, [100.0, 0.0, 20.0, 90.0, 10.0]))
    # (either direction: on a circle each insertion ties between the two ends)
    assert [min(t, t[::-1]) for t in sweep_trips(instance)] == [[2, 5, 3], [1, 4]]


def test_a_point_goes_where_it_lengthens_the_trip_least():
    # base at 0; (6000, 0) at 0 degrees, (6000, 2000) at 18.4, then (6500, 2200) at 18.7: between
    # the two it adds 2256.1 + 538.5 - 2000 = 794.6 m, on the way home 538.5 + 6862.2 - 6324.6 =
    # 1076.1 m, on the way out 6862.2 + 2256.1 - 6000 = 3118.3 m
    instance = Instance.build([0.0, 0.0], [[6000.0, 0.0], [6000.0, 2000.0], [6500.0, 2200.0]])
    (trip,) = sweep_trips(instance)
    assert min(trip, trip[::-1]) == [1, 3, 2]  # (the second point ties between both ends of the first)


@pytest.mark.parametrize("seed", range(6))
def test_every_point_once_every_trip_in_range(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 400))
    hover_s = rng.uniform(0.0, 60.0, n) if seed % 2 else None
    charger = LIMITED_CHARGER if seed % 3 == 0 else None
    instance = Instance.build([0.0, 0.0], rng.uniform(0.0, 7000.0, (n, 2)), charger=charger, hover_s=hover_s)
    trips = sweep_trips(instance)
    assert sorted(p for t in trips for p in t) == list(range(1, n + 1))
    assert_feasible_trips(instance, trips)
    evaluate_route(instance, trips_to_route(trips))  # raises for a broken route


def corner_instance(n: int, seed: int = 1, base=(0.0, 0.0)) -> Instance:
    rng = np.random.default_rng(seed)
    return Instance.build(list(base), rng.uniform(0.0, 7000.0, (n, 2)), max_points=max(1000, n))


def test_the_sweep_pays_on_large_missions_with_short_trips_only():
    corner = corner_instance(SWEEP_MIN_POINTS)  # R/s = 20.2 km / 9.9 km, about 2
    assert sweep_pays(corner)
    assert not sweep_pays(corner_instance(SWEEP_MIN_POINTS - 1))
    assert not sweep_pays(corner_instance(SWEEP_MIN_POINTS, base=(3500.0, 3500.0)))  # R/s about 4
    started = Instance.build(
        [0.0, 0.0], corner.coords_m[1:], start=StartState.at(100.0, 100.0, 1.0), max_points=1000
    )
    assert not sweep_pays(started)


def test_the_classical_start_is_the_sweep_only_for_a_short_budget():
    instance = corner_instance(1000)
    name, trips = classical_start(instance, SWEEP_MAX_BUDGET_MS)
    assert name == "sweep" and trips == sweep_trips(instance)
    name, trips = classical_start(instance, SWEEP_MAX_BUDGET_MS + 1.0)
    assert name == "clarke-wright" and trips == clarke_wright_trips(instance)
    assert classical_start(corner_instance(1000, base=(3500.0, 3500.0)), 100.0)[0] == "clarke-wright"


@pytest.mark.parametrize("budget_ms, start", [(100.0, "sweep"), (400.0, "clarke-wright")])
def test_the_classical_planner_names_the_start_it_refined(budget_ms, start):
    instance = corner_instance(1000, seed=4)
    seen = []
    planner = ClassicalPlanner(observe_clarke_wright=lambda n, ms: seen.append((n, ms)))
    found = planner.outcome(instance, Budget.start(budget_ms), True, "no learned model loaded")
    assert found.strategy == start and found.stages[0].name == start
    assert found.fallback and found.refined
    assert [n for n, _ in seen] == ([1000] if start == "clarke-wright" else [])  # only Clarke-Wright's
    assert all(ms > 0.0 for _, ms in seen)  # its planning-thread CPU time
    evaluate_route(instance, trips_to_route(found.trips))
