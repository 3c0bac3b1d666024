"""Local search and refinement: never worse, never out of range, deadline kept."""

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from service.core import Instance, UavParams
from service.core.trips import order_trips, trip_distances_m, trips_mission_time_s
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.local_search import SearchStats, local_search
from service.solvers.refine import cold_start_pays, pyvrp_overrun_s, refine, refine_with_pyvrp
from tests.conftest import LIMITED_CHARGER, uniform_instance

DEADLINE_MARGIN_S = 0.05


def random_feasible_trips(instance: Instance, rng: np.random.Generator) -> list[list[int]]:
    """A poor but feasible start: points in random order, a new trip whenever R would be exceeded."""
    trips, current = [], []
    for p in rng.permutation(np.arange(1, instance.n_points + 1)).tolist():
        if trip_distances_m(instance, [current + [p]])[0] <= instance.max_trip_distance_m:
            current.append(p)
        else:
            trips.append(current)
            current = [p]
    return trips + [current]


def assert_feasible_trips(instance: Instance, trips) -> None:
    assert sorted(p for t in trips for p in t) == list(range(1, instance.n_points + 1))
    assert all(len(t) for t in trips)
    assert np.all(trip_distances_m(instance, trips) <= instance.max_trip_distance_m)  # no slack


def total_m(instance, trips) -> float:
    return float(trip_distances_m(instance, trips).sum())


@st.composite
def instances_and_starts(draw):
    n = draw(st.integers(1, 30))
    uav = UavParams(battery_wh=draw(st.sampled_from([5.0, 12.0, 43.8])))
    spread = draw(st.sampled_from([0.1, 0.5, 0.999]))
    charger = draw(st.sampled_from([None, LIMITED_CHARGER]))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    radius = 0.5 * uav.max_trip_distance_m * spread * np.sqrt(rng.uniform(0, 1, n))
    angle = rng.uniform(0, 2 * np.pi, n)
    instance = Instance.build(
        [0, 0], np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]), uav, charger
    )
    start = clarke_wright_trips(instance) if draw(st.booleans()) else random_feasible_trips(instance, rng)
    return instance, start


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=instances_and_starts(), neighbours=st.sampled_from([1, 3, 10]))
def test_local_search_never_worsens_distance_nor_breaks_range(case, neighbours):
    instance, start = case
    trips = local_search(instance, start, neighbours=neighbours)
    assert_feasible_trips(instance, trips)
    assert total_m(instance, trips) <= total_m(instance, start) + 1e-9 * total_m(instance, start)
    if instance.charger.max_charge_power_w is not None:  # the mission-time check is on
        before = trips_mission_time_s(instance, order_trips(instance, start))
        assert trips_mission_time_s(instance, trips) <= before + 1e-6


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=instances_and_starts(), method=st.sampled_from(["numpy", "pyvrp", "auto"]))
def test_refine_is_feasible_and_never_worse_in_mission_time(case, method):
    instance, start = case
    trips = refine(instance, start, time.perf_counter() + 0.04, method=method)
    assert_feasible_trips(instance, trips)
    before = trips_mission_time_s(instance, order_trips(instance, start))
    assert trips_mission_time_s(instance, trips) <= before + 1e-6


def test_singletons_of_a_square_become_the_optimal_tour():
    instance = Instance.build([0, 0], [[1000, 1000], [-1000, -1000], [1000, -1000], [-1000, 1000]])
    trips = local_search(instance, [[1], [2], [3], [4]])
    assert len(trips) == 1
    assert_allclose(total_m(instance, trips), 2 * math.sqrt(2) * 1000 + 3 * 2000, rtol=1e-12)


def test_crossed_trip_is_uncrossed_by_two_opt():
    # 0 -> (1000,0) -> (1000,1000) -> (2000,0) -> (2000,1000) -> 0 crosses itself; the best
    # tour goes round the 1 km squares: 0 -> (1000,0) -> (2000,0) -> (2000,1000) -> (1000,1000) -> 0
    instance = Instance.build([0, 0], [[1000, 0], [1000, 1000], [2000, 0], [2000, 1000]])
    trips = local_search(instance, [[1, 2, 3, 4]], neighbours=3)
    assert_allclose(total_m(instance, trips), 4000 + math.hypot(1000, 1000), rtol=1e-12)


def test_line_points_are_collected_in_one_trip():
    instance = Instance.build([0, 0], [[3000, 0], [1000, 0], [4000, 0], [2000, 0]])
    trips = local_search(instance, [[3, 1], [4], [2]])
    assert_allclose(total_m(instance, trips), 8000.0, rtol=1e-12)


def test_range_is_respected_when_merging_would_pay():
    # two points 6 km out on either side: together 24 km > R, so they stay apart
    instance = Instance.build([0, 0], [[6000, 0], [-6000, 0]])
    assert sorted(local_search(instance, [[1], [2]])) == [[1], [2]]


@pytest.mark.parametrize("excess_m, merged", [(1e-3, False), (1e-5, False), (-1e-5, True), (-1e-3, True)])
def test_merge_is_taken_only_when_it_fits_the_range(excess_m, merged):
    # point 1 far east, point 2 near the base: visiting 2 on the way to 1 saves distance,
    # and x is chosen so that the joined trip is exactly R + excess_m long
    r = UavParams().max_trip_distance_m
    near = np.array([1000.0, 300.0])

    def joined_m(x):
        return np.hypot(*near) + np.hypot(x - near[0], near[1]) + x

    lo, hi = 5000.0, r / 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if joined_m(mid) < r + excess_m else (lo, mid)
    instance = Instance.build([0, 0], [[lo, 0.0], near])
    assert joined_m(lo) == pytest.approx(r + excess_m, abs=1e-7)
    trips = local_search(instance, [[1], [2]])
    assert_feasible_trips(instance, trips)
    assert (len(trips) == 1) == merged


def test_local_search_respects_its_deadline_at_1000_points():
    instance = uniform_instance(1000, seed=4)
    start = clarke_wright_trips(instance)
    took_s = []
    for _ in range(3):  # the fastest of three: one scheduler hiccup on a loaded box is not an overrun
        stats = SearchStats()
        began = time.perf_counter()
        trips = local_search(instance, start, deadline=began + 0.03, stats=stats)
        took_s.append(time.perf_counter() - began)
        assert not stats.converged
    assert min(took_s) < 0.03 + DEADLINE_MARGIN_S + 0.05  # + neighbour lists, ordering
    assert_feasible_trips(instance, trips)
    assert total_m(instance, trips) <= total_m(instance, start)


def test_local_search_improves_clarke_wright_at_200_points():
    for charger in (None, LIMITED_CHARGER):
        instance = uniform_instance(200, seed=5, charger=charger)
        start = clarke_wright_trips(instance)
        stats = SearchStats()
        trips = local_search(instance, start, stats=stats)
        assert stats.converged and stats.applied_moves > 0
        assert total_m(instance, trips) < 0.99 * total_m(instance, start)
        assert trips_mission_time_s(instance, trips) < trips_mission_time_s(
            instance, order_trips(instance, start)
        )


@pytest.mark.parametrize("method", ["numpy", "pyvrp", "auto"])
def test_refine_keeps_its_deadline(method):
    instance = uniform_instance(200, seed=6)
    start = clarke_wright_trips(instance)
    refine(instance, start, time.perf_counter() + 0.01, method=method)  # warm imports
    began = time.perf_counter()
    trips = refine(instance, start, began + 0.08, method=method)
    assert time.perf_counter() - began < 0.08 + DEADLINE_MARGIN_S
    assert_feasible_trips(instance, trips)


def test_refine_with_pyvrp_returns_the_seed_without_time():
    instance = uniform_instance(100, seed=7)
    start = clarke_wright_trips(instance)
    assert refine_with_pyvrp(instance, start, time.perf_counter()) == order_trips(instance, start)


def test_refine_rejects_unknown_methods():
    instance = uniform_instance(5, seed=0)
    with pytest.raises(ValueError, match="unknown refine method 'fast'"):
        refine(instance, [[1, 2, 3, 4, 5]], time.perf_counter() + 1, method="fast")


def test_a_long_refinement_also_runs_pyvrp_from_its_own_start(monkeypatch):
    import service.solvers.pyvrp_adapter as adapter

    instance = uniform_instance(60, seed=8)
    assert cold_start_pays(instance, time.perf_counter() + 0.6)
    assert not cold_start_pays(instance, time.perf_counter() + 0.2)
    assert not cold_start_pays(uniform_instance(1000, seed=8), time.perf_counter() + 0.6)
    calls, setups = [], []
    real, real_setup = adapter.run_pyvrp, adapter.pyvrp_setup

    def spy(instance, deadline, seed=0, initial_routes=None, **kwargs):
        calls.append(initial_routes is not None and len(initial_routes) > 0)
        return real(instance, deadline, seed, initial_routes, **kwargs)

    def spy_setup(*args, **kwargs):
        setups.append(real_setup(*args, **kwargs))
        return setups[-1]

    monkeypatch.setattr(adapter, "run_pyvrp", spy)
    monkeypatch.setattr(adapter, "pyvrp_setup", spy_setup)
    start = clarke_wright_trips(instance)
    began = time.perf_counter()
    trips = refine(instance, start, began + 0.6, method="auto")
    assert time.perf_counter() - began < 0.6 + DEADLINE_MARGIN_S
    assert calls == [False, True]  # its own start for half the time, then warm from the better
    assert len(setups) == 1  # both halves share PyVRP's data, neighbours and operators
    assert_feasible_trips(instance, trips)
    assert trips_mission_time_s(instance, trips) <= trips_mission_time_s(
        instance, order_trips(instance, start)
    )
    assert_in_best_order(instance, trips)


def assert_in_best_order(instance: Instance, trips) -> None:
    """Flown as given, the trips take as long as after `order_trips` (the planner relies on it)."""
    best = trips_mission_time_s(instance, order_trips(instance, trips))
    assert trips_mission_time_s(instance, trips) == pytest.approx(best, rel=1e-12)


@pytest.mark.parametrize("method", ["numpy", "pyvrp", "auto"])
@pytest.mark.parametrize("charger", [None, LIMITED_CHARGER], ids=["paper", "limited"])
def test_refine_returns_its_trips_in_the_best_order(method, charger):
    instance = uniform_instance(60, seed=12, charger=charger)
    start = clarke_wright_trips(instance)[::-1]  # unordered on purpose
    trips = refine(instance, start, time.perf_counter() + 0.05, method=method)
    assert_feasible_trips(instance, trips)
    assert_in_best_order(instance, trips)


def test_refine_with_pyvrp_does_not_order_trips_said_to_be_ordered(monkeypatch):
    import service.solvers.refine as module

    instance = uniform_instance(40, seed=13)
    start = local_search(instance, clarke_wright_trips(instance))  # ordered
    ordered_calls = []
    real = module.order_trips

    def spy(instance, trips):
        ordered_calls.append(len(trips))
        return real(instance, trips)

    monkeypatch.setattr(module, "order_trips", spy)
    assert refine_with_pyvrp(instance, start, time.perf_counter(), ordered=True) == start
    assert ordered_calls == []
    assert refine_with_pyvrp(instance, start[::-1], time.perf_counter()) == real(instance, start[::-1])
    assert ordered_calls == [len(start)]


def test_pyvrp_stops_earlier_before_the_deadline_on_larger_instances(monkeypatch):
    """The overrun reserve grows with n up to 3.5 ms at n = 100: 1.5 ms at n = 20 (a 10 ms
    budget still fits PyVRP), and the search is handed the deadline less that reserve."""
    import service.solvers.pyvrp_adapter as adapter

    assert pyvrp_overrun_s(20) == pytest.approx(0.0015)
    assert pyvrp_overrun_s(100) == pyvrp_overrun_s(1000) == pytest.approx(0.0035)
    handed = []
    real = adapter.run_pyvrp

    def spy(instance, deadline, *args, **kwargs):
        handed.append(deadline)
        return real(instance, deadline, *args, **kwargs)

    monkeypatch.setattr(adapter, "run_pyvrp", spy)
    instance = uniform_instance(20, seed=9)
    start = clarke_wright_trips(instance)
    deadline = time.perf_counter() + 0.008
    trips = refine_with_pyvrp(instance, start, deadline)
    assert handed == [pytest.approx(deadline - 0.0015)]
    assert time.perf_counter() < deadline + DEADLINE_MARGIN_S
    assert_feasible_trips(instance, trips)


def test_a_short_budget_goes_to_pyvrp_before_our_search_up_to_100_points():
    """With PyVRP fitting, our search stops three set-ups plus the stop reserve before
    the deadline (n <= 100), or does not run (None: PyVRP alone) when that would leave it less
    than one set-up; when PyVRP cannot fit, or above 100 points, it has it all."""
    from service.solvers.refine import _local_search_deadline, pyvrp_setup_s

    n50, n100, n200 = (
        uniform_instance(50, seed=10),
        uniform_instance(100, seed=10),
        uniform_instance(200, seed=10),
    )
    assert pyvrp_setup_s(50) == pytest.approx(0.00225)
    roomy = time.perf_counter() + 0.020
    early = roomy - pyvrp_overrun_s(50) - 3 * pyvrp_setup_s(50)  # 11 ms from now
    assert _local_search_deadline(n50, roomy, "auto") == pytest.approx(early)
    deadline = time.perf_counter() + 0.008  # PyVRP fits (2 set-ups), our search would get none
    assert _local_search_deadline(n50, deadline, "auto") is None
    assert _local_search_deadline(n50, deadline, "numpy") == deadline
    assert _local_search_deadline(n100, deadline, "auto") == deadline  # 8 ms fit no PyVRP at n = 100
    long = time.perf_counter() + 1.0
    assert _local_search_deadline(n200, long, "auto") == long
