"""Classical solvers: every route feasible, hand-checkable optima, time limits kept."""

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from service.core import ChargerParams, Instance, UavParams, route_problems
from service.core.evaluate import evaluate_route
from service.core.trips import route_to_trips, trip_distances_m, trips_to_route
from service.solvers import get_solver
from service.solvers.clarke_wright import clarke_wright_trips, solve_clarke_wright
from service.solvers.errors import SolverTimeout
from service.solvers.integer_metric import leg_matrix, range_units
from service.solvers.neighbours import SHARED_K, nearest_neighbours, point_neighbours
from service.solvers.ortools_adapter import solve_ortools
from service.solvers.pyvrp_adapter import pyvrp_first_answer, run_pyvrp, solve_pyvrp
from tests.conftest import LIMITED_CHARGER, uniform_instance

TIME_LIMIT_MARGIN_S = 0.15  # model building is inside the limit; this covers a busy CI machine

SOLVERS = {
    "cw": lambda inst: solve_clarke_wright(inst),
    "ortools": lambda inst: solve_ortools(inst, time_limit_ms=150),
    "pyvrp": lambda inst: solve_pyvrp(inst, time_limit_ms=30),
    "pyvrp-seeded": lambda inst: solve_pyvrp(
        inst, time_limit_ms=30, initial_routes=clarke_wright_trips(inst)
    ),
}


def assert_valid(instance: Instance, route) -> None:
    assert route_problems(instance, route) == []
    assert sorted(p for p in route if p) == list(range(1, instance.n_points + 1))
    assert route[0] == 0 and route[-1] == 0
    lengths = trip_distances_m(instance, route_to_trips(route))
    assert np.all(lengths <= instance.max_trip_distance_m)  # strict: no slack at all


@st.composite
def instances(draw, max_points: int = 30) -> Instance:
    """Points in a disc of radius < R/2 around the base; small batteries force many trips."""
    n = draw(st.integers(1, max_points))
    battery_wh = draw(st.sampled_from([5.0, 12.0, 43.8]))
    uav = UavParams(battery_wh=battery_wh)
    spread = draw(st.sampled_from([0.05, 0.3, 0.999]))
    seed = draw(st.integers(0, 2**31 - 1))
    charger = draw(st.sampled_from([None, LIMITED_CHARGER]))
    rng = np.random.default_rng(seed)
    radius = 0.5 * uav.max_trip_distance_m * spread * np.sqrt(rng.uniform(0, 1, n))
    angle = rng.uniform(0, 2 * np.pi, n)
    points = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]) + [300.0, -200.0]
    return Instance.build([300.0, -200.0], points, uav=uav, charger=charger)


@pytest.mark.parametrize("name", list(SOLVERS))
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instance=instances())
def test_every_solver_returns_a_feasible_route(name, instance):
    assert_valid(instance, SOLVERS[name](instance))


# --- hand-checkable instances -------------------------------------------------------------


def line_instance() -> Instance:
    """Four points east of the base: the optimum is one out-and-back trip of 8000 m."""
    return Instance.build([0, 0], [[3000, 0], [1000, 0], [4000, 0], [2000, 0]])


def square_instance() -> Instance:
    """Corners of a 2 km square around the base: one trip, 2 * 1414.2 + 3 * 2000 m."""
    return Instance.build([0, 0], [[1000, 1000], [-1000, -1000], [1000, -1000], [-1000, 1000]])


def cross_instance(arm_m: float) -> Instance:
    return Instance.build([0, 0], [[arm_m, 0], [0, arm_m], [-arm_m, 0], [0, -arm_m]])


SQUARE_OPTIMUM_M = 2 * math.sqrt(2) * 1000 + 3 * 2000


@pytest.mark.parametrize("name", list(SOLVERS))
def test_line_and_square_optima(name):
    line, square = line_instance(), square_instance()
    assert_allclose(evaluate_route(line, SOLVERS[name](line)).distance_m, 8000.0, rtol=1e-9)
    assert_allclose(evaluate_route(square, SOLVERS[name](square)).distance_m, SQUARE_OPTIMUM_M, rtol=1e-9)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_range_forces_single_point_trips(name):
    # arms of 6 km: any two points in one trip need > 20 485 m > R = 20 188.7 m
    instance = cross_instance(6000.0)
    route = SOLVERS[name](instance)
    assert_valid(instance, route)
    assert len(route_to_trips(route)) == 4
    assert_allclose(evaluate_route(instance, route).distance_m, 48000.0, rtol=1e-9)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_range_allows_only_adjacent_pairs(name):
    # arms of 5 km: a pair of neighbouring arms is 17 071 m, three points 24 142 m > R
    instance = cross_instance(5000.0)
    route = SOLVERS[name](instance)
    assert len(route_to_trips(route)) == 2
    assert_allclose(evaluate_route(instance, route).distance_m, 2 * (10000 + 5000 * math.sqrt(2)), rtol=1e-9)


def test_point_exactly_at_half_range_is_served():
    # 2 d(0, p) = R up to rounding: PyVRP's integer metric cannot fit it, metres can
    r_half = 0.5 * UavParams().max_trip_distance_m
    instance = Instance.build([0, 0], [[r_half, 0], [10, 10], [-500, 20]])
    for name in ("cw", "ortools", "pyvrp-seeded"):
        try:
            route = SOLVERS[name](instance)
        except SolverTimeout:
            continue  # integer solvers may refuse it; they must not return an infeasible route
        assert route_problems(instance, route) == []


# --- integer metric, neighbours, Clarke-Wright ---------------------------------------------


def test_integer_metric_rounds_the_safe_way():
    instance = uniform_instance(60, seed=3)
    legs_mm = leg_matrix(instance)
    assert np.all(legs_mm * 1e-3 >= instance.distance_matrix_m)
    assert np.all(legs_mm * 1e-3 - instance.distance_matrix_m < 1e-3 + 1e-9)
    assert_array_equal(legs_mm, legs_mm.T)
    assert range_units(instance) * 1e-3 <= instance.max_trip_distance_m


@pytest.mark.parametrize(
    "points",
    [
        np.random.default_rng(0).uniform(-5000, 5000, (700, 2)),
        np.vstack([np.random.default_rng(1).normal(c, 50, (100, 2)) for c in [(0, 0), (4000, 0), (0, 4000)]]),
        np.repeat(np.random.default_rng(2).uniform(0, 10, (80, 2)), 5, axis=0),
        np.vstack([np.random.default_rng(3).uniform(0, 100, (500, 2)), [[9000, 9000]]]),
        np.random.default_rng(4).uniform(-5000, 5000, (20, 2)),  # dense rows sorted whole at k = 10 and 40
        np.random.default_rng(5).uniform(-5000, 5000, (100, 2)),  # dense rows partitioned
        np.repeat(np.random.default_rng(6).uniform(0, 10, (30, 2)), 3, axis=0),
    ],
    ids=["uniform", "clusters", "duplicates", "outlier", "n20", "n100", "small-duplicates"],
)
@pytest.mark.parametrize("k", [1, 10, 40])
def test_nearest_neighbours_match_brute_force(points, k):
    near = nearest_neighbours(points, k)
    full = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(full, np.inf)
    expected = np.sort(full, axis=1)[:, : min(k, len(points) - 1)]
    got = np.take_along_axis(full, near, axis=1)
    assert_allclose(got, expected)  # same distances (ties may pick other points)
    assert np.all(near != np.arange(len(points))[:, None])


def test_nearest_neighbours_small_inputs():
    assert nearest_neighbours(np.zeros((1, 2)), 5).shape == (1, 0)
    assert_array_equal(nearest_neighbours(np.array([[0.0, 0], [1, 0], [5, 0]]), 5), [[1, 2], [0, 2], [1, 0]])


@pytest.mark.parametrize("k", [3, 4])  # rows of 5 are sorted whole from k = 3 on
def test_rows_sorted_whole_break_ties_by_index(k):
    # a plus sign: the centre (0) is 1 from each arm (1-4), the arms sqrt(2) or 2 from each other
    # (with k = 1 or 2 the rows are partitioned and tie at the k-th value: any of the tied may come)
    plus = np.array([[0.0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]])
    expected = [[1, 2, 3, 4], [0, 2, 4, 3], [0, 1, 3, 4], [0, 2, 4, 1], [0, 1, 3, 2]]
    assert_array_equal(nearest_neighbours(plus, k), np.array(expected)[:, :k])


@pytest.mark.parametrize("k", [1, 2])
def test_partitioned_rows_tied_at_the_kth_value_keep_the_nearest(k):
    plus = np.array([[0.0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]])  # as above; every row ties
    near = nearest_neighbours(plus, k)
    d = np.hypot(*(plus[near] - plus[:, None, :]).transpose(2, 0, 1))
    assert_allclose(d, np.array([[1, 1], [1, 2**0.5], [1, 2**0.5], [1, 2**0.5], [1, 2**0.5]])[:, :k])
    assert np.all(near != np.arange(5)[:, None])
    assert all(len(set(row)) == k for row in near.tolist())


def test_point_neighbours_are_computed_once_per_instance_and_sliced():
    instance = uniform_instance(400, seed=3)
    ten = point_neighbours(instance, 10)
    forty = point_neighbours(instance, 40)
    assert ten.shape == (400, 10) and forty.shape == (400, 40)
    assert np.shares_memory(ten, forty)  # one computation, SHARED_K wide
    # the same distances as a direct computation (the lists are nearest first)
    points = instance.coords_m[1:]
    for k, got in ((10, ten), (40, forty)):
        direct = nearest_neighbours(points, k)
        d_got = np.hypot(*(points[got] - points[:, None, :]).transpose(2, 0, 1))
        d_direct = np.hypot(*(points[direct] - points[:, None, :]).transpose(2, 0, 1))
        assert_allclose(d_got, d_direct)
    wider = point_neighbours(instance, SHARED_K + 10)  # wider than the shared lists: computed again
    assert wider.shape == (400, SHARED_K + 10)
    assert_array_equal(point_neighbours(instance, 10), wider[:, :10])
    assert not point_neighbours(instance, 10).flags.writeable
    other = uniform_instance(400, seed=4)  # another instance never sees these lists
    assert not np.shares_memory(point_neighbours(other, 10), ten)
    small = uniform_instance(5, seed=0)
    assert point_neighbours(small, 10).shape == (5, 4)
    assert np.shares_memory(point_neighbours(small, 10), point_neighbours(small, 3))


def test_clarke_wright_at_1000_points_is_fast_and_unchanged():
    instance = uniform_instance(1000, seed=0)
    clarke_wright_trips(instance)
    start = time.perf_counter()
    trips = clarke_wright_trips(instance)
    elapsed = time.perf_counter() - start
    assert_allclose(trip_distances_m(instance, trips).sum(), 321456.9733627654, rtol=1e-12)
    assert len(trips) == 17
    assert elapsed < 0.5  # ~20 ms on an idle core; generous for CI


def textbook_savings_trips(instance: Instance) -> set[tuple[int, ...]]:
    """Clarke-Wright over every pair, one pair at a time (no filtering): the trips as tuples
    read from the smaller end, for comparison."""
    n, xy, d0 = instance.n_points, instance.coords_m, instance.depot_distance_m
    pairs = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
    saving = [d0[i] + d0[j] - math.dist(xy[i], xy[j]) for i, j in pairs]
    trips = {p: [p] for p in range(1, n + 1)}
    trip_of = {p: p for p in range(1, n + 1)}
    for rank in sorted(range(len(pairs)), key=lambda r: -saving[r]):  # stable: ties in pair order
        (i, j), s = pairs[rank], saving[rank]
        a, b = trips[trip_of[i]], trips[trip_of[j]]
        if a is b or s <= 0 or i not in (a[0], a[-1]) or j not in (b[0], b[-1]):
            continue
        joined = (a if a[-1] == i else a[::-1]) + (b if b[0] == j else b[::-1])
        if trip_distances_m(instance, [joined])[0] > instance.max_trip_distance_m:
            continue
        del trips[trip_of[j]]
        trips[trip_of[i]] = joined
        for p in joined:
            trip_of[p] = trip_of[i]
    return {tuple(t) if t[0] < t[-1] else tuple(t[::-1]) for t in trips.values()}


@pytest.mark.parametrize("n,seed,charger", [(20, 1, None), (60, 2, LIMITED_CHARGER), (120, 3, None)])
def test_clarke_wright_makes_the_textbook_merges(n, seed, charger):
    # n = 120: 7140 pairs, 28 blocks of the vectorised filter; the limited charger: shorter trips
    instance = uniform_instance(n, seed=seed, charger=charger)
    trips = clarke_wright_trips(instance)
    assert {tuple(t) if t[0] < t[-1] else tuple(t[::-1]) for t in trips} == textbook_savings_trips(instance)


# --- time limits --------------------------------------------------------------------------


def test_pyvrp_and_ortools_keep_their_time_limit_at_200_points():
    instance = uniform_instance(200, seed=1)
    for solve in (
        lambda: solve_pyvrp(instance, time_limit_ms=100),
        lambda: solve_pyvrp(instance, time_limit_ms=100, initial_routes=clarke_wright_trips(instance)),
        lambda: solve_ortools(instance, time_limit_ms=100),
    ):
        start = time.perf_counter()
        route = solve()
        assert time.perf_counter() - start < 0.1 + TIME_LIMIT_MARGIN_S
        assert_valid(instance, route)


def test_ortools_without_time_raises_solver_timeout():
    with pytest.raises(SolverTimeout, match="ortools found no feasible route for 300 task points"):
        solve_ortools(uniform_instance(300, seed=0), time_limit_ms=1)


def test_pyvrp_first_answer_and_trace():
    instance = uniform_instance(100, seed=2)
    route, seconds = pyvrp_first_answer(instance)
    assert_valid(instance, route)
    assert 0.0 < seconds < 2.0
    run = run_pyvrp(instance, time.perf_counter() + 0.05, initial_routes=clarke_wright_trips(instance))
    assert run.first_feasible_s is not None and run.first_feasible_s <= run.total_s
    distances = [d for _, d in run.improvements]
    assert distances == sorted(distances, reverse=True)


@pytest.mark.parametrize(
    "initial",
    [[0, 1, 0, 2, 0, 3, 0, 4, 0], [[1], [2], [3], [4]], [(1, 2), (3, 4)], np.array([[1, 2], [3, 4]])],
)
def test_pyvrp_accepts_routes_or_trips_as_initial_solution(initial):
    instance = square_instance()
    route = solve_pyvrp(instance, time_limit_ms=20, initial_routes=initial)
    assert_allclose(evaluate_route(instance, route).distance_m, SQUARE_OPTIMUM_M, rtol=1e-9)


def test_seeded_pyvrp_is_never_worse_than_its_seed():
    instance = uniform_instance(150, seed=8)
    seed_trips = clarke_wright_trips(instance)
    route = solve_pyvrp(instance, time_limit_ms=1, initial_routes=seed_trips)  # no time to search
    assert_valid(instance, route)
    assert evaluate_route(instance, route).mission_time_s <= evaluate_route(
        instance, solve_clarke_wright(instance)
    ).mission_time_s * (1 + 1e-12)


@pytest.mark.parametrize("name", ["cw", "ortools", "pyvrp"])
def test_registry_solvers_take_time_limit_and_seed(name):
    instance = Instance.build([0, 0], [[100, 0], [0, 100], [50, 50]], charger=ChargerParams())
    assert_valid(instance, get_solver(name)(instance, time_limit_ms=50, seed=3))


def test_pyvrp_patience_stops_a_converged_search_early():
    instance = uniform_instance(20, 3)
    began = time.perf_counter()
    run = run_pyvrp(instance, began + 20.0, initial_routes=clarke_wright_trips(instance), patience_s=0.05)
    took_s = time.perf_counter() - began
    assert run.trips is not None and took_s < 5.0  # 20 points converge in a few ms, then 50 ms patience
    assert all(at + 0.05 <= took_s + 0.005 for at, _ in run.improvements)  # waited out the patience


class _SlowPasses:
    slowest_pass_s = 0.5


def test_pyvrp_look_ahead_stops_when_the_slowest_pass_would_end_past_the_deadline():
    from service.solvers.pyvrp_adapter import DeadlineStop

    deadline = time.perf_counter() + 0.2  # 200 ms away, a pass has taken 500 ms
    assert not DeadlineStop(deadline)(10)  # PyVRP's own rule: not yet
    assert DeadlineStop(deadline, look_ahead=_SlowPasses())(10)


def test_pyvrp_look_ahead_run_ends_by_its_deadline_at_200_points():
    instance = uniform_instance(200, seed=5)
    trips = clarke_wright_trips(instance)
    start = time.perf_counter()
    run = run_pyvrp(instance, start + 0.06, seed=0, initial_routes=trips, look_ahead=True, start=start)
    assert run.trips is not None
    assert_valid(instance, trips_to_route(run.trips))
    assert run.total_s < 0.06 + 0.005  # the conversion after the stop only
