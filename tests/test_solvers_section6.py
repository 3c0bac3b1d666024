"""Task hover times (PROBLEM.md section 6) in every solver: the distance d'(i, j) = d(i, j) +
(hover_m[i] + hover_m[j]) / 2 makes a trip's length its flight plus its hovers as distance."""

import time

import numpy as np
import pytest

from service.core import ChargerParams, Instance
from service.core.evaluate import evaluate_route
from service.core.trips import (
    instance_route,
    order_trips,
    route_to_trips,
    trip_distances_m,
    trip_hover_m,
    trips_mission_time_s,
)
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.integer_metric import leg_matrix, leg_matrix_of, range_units
from service.solvers.local_search import _Search, local_search
from service.solvers.refine import refine
from service.solvers.search_moves import improving_moves

CHARGERS = {"paper": ChargerParams(), "limited": ChargerParams(max_charge_power_w=87.6)}
SIZES = (20, 60, 150)
MISSION_RTOL = 1e-9


def hover_instance(n: int, seed: int, charger: ChargerParams, half_width_m: float = 5000.0) -> Instance:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-half_width_m, half_width_m, (n, 2))
    return Instance.build([0.0, 0.0], points, charger=charger, hover_s=rng.uniform(0.0, 120.0, n))


def energy_m(instance: Instance, trips) -> np.ndarray:
    """Each trip's flight plus task hovers as distance: its d'-length."""
    return trip_distances_m(instance, trips) + trip_hover_m(instance, trips)


def mission_s(instance: Instance, trips) -> float:
    return trips_mission_time_s(instance, order_trips(instance, trips))


def assert_covers_all(instance: Instance, trips) -> None:
    assert sorted(p for t in trips for p in t) == list(range(1, instance.n_points + 1))


def random_feasible_trips(instance: Instance, rng: np.random.Generator) -> list[list[int]]:
    """Points in random order, a new trip whenever the range (hovers included) would break."""
    trips, current = [], []
    for p in rng.permutation(np.arange(1, instance.n_points + 1)).tolist():
        if energy_m(instance, [current + [p]])[0] <= instance.max_trip_distance_m:
            current.append(p)
        else:
            trips.append(current)
            current = [p]
    return trips + [current]


# --- our local search ------------------------------------------------------------------------


@pytest.mark.parametrize("preset", CHARGERS)
@pytest.mark.parametrize("n", SIZES)
def test_local_search_from_clarke_wright_keeps_every_trip_in_range(n, preset):
    instance = hover_instance(n, seed=n, charger=CHARGERS[preset])
    start = order_trips(instance, clarke_wright_trips(instance))
    evaluate_route(instance, instance_route(instance, start))
    trips = local_search(instance, start)
    assert_covers_all(instance, trips)
    evaluate_route(instance, instance_route(instance, trips))  # raises when a trip is out of range
    before, after = energy_m(instance, start).sum(), energy_m(instance, trips).sum()
    assert after <= before * (1 + 1e-12)
    if instance.charger.max_charge_power_w is not None:  # the mission-time check is on
        assert mission_s(instance, trips) <= mission_s(instance, start) * (1 + MISSION_RTOL)


@pytest.mark.parametrize("preset", CHARGERS)
def test_local_search_from_a_poor_start_with_long_hovers(preset):
    rng = np.random.default_rng(7)
    points = rng.uniform(-4000, 4000, (80, 2))
    instance = Instance.build(
        [0, 0], points, charger=CHARGERS[preset], hover_s=rng.choice([0.0, 120.0, 400.0], 80)
    )
    start = random_feasible_trips(instance, rng)
    trips = local_search(instance, start, neighbours=20)
    assert_covers_all(instance, trips)
    evaluate_route(instance, instance_route(instance, trips))
    assert trip_distances_m(instance, trips).sum() < trip_distances_m(instance, start).sum()


@pytest.mark.parametrize("seed", range(4))
def test_every_move_predicts_the_d_prime_lengths_it_makes(seed):
    """The lengths a move carries (read from partial lengths, hovers included) are the changed
    trips' d'-lengths, for every kind of move; the search's state after it is too."""
    rng = np.random.default_rng(seed)
    instance = Instance.build([0, 0], rng.uniform(-3000, 3000, (40, 2)), hover_s=rng.uniform(0, 400, 40))
    search = _Search(instance, random_feasible_trips(instance, rng), 12, False, seed)
    kinds = set()
    for u in range(1, instance.n_points + 1):
        for move in improving_moves(search, u):
            _, _, kind, mu, mv, lengths = move
            new = search._rearranged(kind, mu, mv)
            predicted = {(len(search.trips) if t < 0 else t): m for t, m in lengths}
            assert set(predicted) == set(new)
            for t, trip in new.items():
                assert predicted[t] == pytest.approx(energy_m(instance, [trip])[0], abs=1e-6)
                if predicted[t] > (search.trip_m[t] if t < len(search.trips) else 0.0):
                    assert predicted[t] <= search.grow_limit_m
            kinds.add(kind)
    assert len(kinds) >= 6
    search.run(np.inf)
    assert search.trip_m == pytest.approx(energy_m(instance, search.trips).tolist(), abs=1e-6)
    coords, hover_m = instance.coords_m, instance.hover_m
    for trip in search.trips:  # depot .. p along the trip, p's hover included
        xy = coords[[0, *trip]]
        to_m = np.cumsum(np.hypot(*np.diff(xy, axis=0).T) + hover_m[trip])
        assert [search.to_m[p] for p in trip] == pytest.approx(to_m.tolist(), abs=1e-6)
    evaluate_route(instance, instance_route(instance, search.result()))


def test_without_hovers_the_search_state_has_no_hover():
    rng = np.random.default_rng(3)
    instance = Instance.build([0, 0], rng.uniform(-3000, 3000, (30, 2)))
    search = _Search(instance, clarke_wright_trips(instance), 10, False, 0)
    assert not any(search.hover_m)
    assert search.trip_m == pytest.approx(trip_distances_m(instance, search.trips).tolist(), abs=1e-9)


# --- refine, PyVRP and OR-Tools -----------------------------------------------------------------


@pytest.mark.parametrize("method", ["numpy", "pyvrp", "auto"])
@pytest.mark.parametrize("preset", CHARGERS)
@pytest.mark.parametrize("n", SIZES)
def test_refine_with_hovers_is_feasible_and_never_worse(n, preset, method):
    instance = hover_instance(n, seed=100 + n, charger=CHARGERS[preset])
    start = order_trips(instance, clarke_wright_trips(instance))
    trips = refine(instance, start, time.perf_counter() + 0.2, method=method)
    assert_covers_all(instance, trips)
    evaluation = evaluate_route(instance, instance_route(instance, trips))
    assert evaluation.mission_time_s <= trips_mission_time_s(instance, start) * (1 + MISSION_RTOL)
    assert evaluation.mission_time_s == pytest.approx(trips_mission_time_s(instance, trips), rel=1e-9)


@pytest.mark.parametrize("preset", CHARGERS)
@pytest.mark.parametrize("n", SIZES)
def test_pyvrp_with_hovers_is_feasible(n, preset):
    from service.solvers.pyvrp_adapter import run_pyvrp, solve_pyvrp

    instance = hover_instance(n, seed=200 + n, charger=CHARGERS[preset])
    evaluate_route(instance, solve_pyvrp(instance, time_limit_ms=200))
    seeded = solve_pyvrp(instance, time_limit_ms=100, initial_routes=clarke_wright_trips(instance))
    evaluate_route(instance, seeded)
    # PyVRP's own trace reports real distance: its legs' hover constant is taken off
    run = run_pyvrp(instance, time.perf_counter() + 0.1, initial_routes=clarke_wright_trips(instance))
    assert run.trips is not None and run.improvements
    assert run.improvements[-1][1] == pytest.approx(trip_distances_m(instance, run.trips).sum(), abs=1.0)


@pytest.mark.parametrize("preset", CHARGERS)
@pytest.mark.parametrize("n", SIZES)
def test_ortools_with_hovers_is_feasible(n, preset):
    pytest.importorskip("ortools")
    from service.solvers.ortools_adapter import solve_ortools

    instance = hover_instance(n, seed=300 + n, charger=CHARGERS[preset])
    evaluate_route(instance, solve_ortools(instance, time_limit_ms=300))


def test_integer_legs_carry_half_of_each_end_hover_rounded_up():
    instance = hover_instance(60, seed=3, charger=CHARGERS["paper"])
    legs_mm = leg_matrix(instance)
    half = 0.5 * instance.hover_m
    exact_m = instance.distance_matrix_m + half[:, None] + half[None, :]
    np.fill_diagonal(exact_m, 0.0)
    assert np.all(legs_mm * 1e-3 >= exact_m)
    assert np.all(legs_mm * 1e-3 - exact_m < 1e-3 + 1e-9)
    assert np.array_equal(legs_mm, legs_mm.T)
    assert np.all(np.diag(legs_mm) == 0)
    # a trip's integer length bounds its flight plus hovers from above
    trip = [5, 17, 2, 40]
    nodes = [0, *trip, 0]
    assert legs_mm[nodes[:-1], nodes[1:]].sum() * 1e-3 >= energy_m(instance, [trip])[0]
    assert range_units(instance) * 1e-3 <= instance.max_trip_distance_m


@pytest.mark.parametrize("hovers", [True, False])
def test_legs_from_the_cached_metre_matrix_equal_those_from_the_coordinates(hovers):
    rng = np.random.default_rng(5)
    points = rng.uniform(-5000.0, 5000.0, (300, 2))
    hover_s = rng.uniform(0.0, 120.0, 300) if hovers else None
    instance = Instance.build([0.0, 0.0], points, charger=CHARGERS["paper"], hover_s=hover_s)
    metres = instance.distance_matrix_m.copy()
    legs_mm = leg_matrix(instance)
    assert np.array_equal(legs_mm, leg_matrix_of(instance.coords_m, instance.hover_m if hovers else None))
    assert np.array_equal(instance.distance_matrix_m, metres)  # the cached matrix is left as it was


# --- a hand-made case: the hovers split a trip ------------------------------------------------


def _two_close_points(hover: bool) -> Instance:
    """Two points 1 m apart at 30 % of R from the base; each hover worth 30 % of R: alone each
    trip is 0.9 R, together 1.2 R + 1 m (without hovers 0.6 R + 1 m: one trip)."""
    plain = Instance.build([0, 0], [[1.0, 0.0]])
    r_m = plain.max_trip_distance_m
    hover_s = 0.3 * r_m * plain.energy.joules_per_m / plain.hover_power_w
    points = [[0.3 * r_m, 0.0], [0.3 * r_m, 1.0]]
    return Instance.build([0, 0], points, hover_s=[hover_s, hover_s] if hover else None)


def test_hovers_make_two_close_points_need_two_trips():
    plain, hovering = _two_close_points(False), _two_close_points(True)
    assert hovering.hover_m[1:] == pytest.approx([0.3 * hovering.max_trip_distance_m] * 2)
    assert len(clarke_wright_trips(plain)) == 1
    assert len(clarke_wright_trips(hovering)) == 2
    # our local search joins the two trips without hovers, and must not with them
    assert len(local_search(plain, [[1], [2]])) == 1
    assert len(local_search(hovering, [[1], [2]])) == 2
    for method in ("numpy", "pyvrp", "auto"):
        trips = refine(hovering, [[1], [2]], time.perf_counter() + 0.2, method=method)
        assert len(trips) == 2
        evaluate_route(hovering, instance_route(hovering, trips))

    from service.solvers.pyvrp_adapter import solve_pyvrp

    assert len(route_to_trips(solve_pyvrp(plain, time_limit_ms=50))) == 1
    route = solve_pyvrp(hovering, time_limit_ms=50)
    assert len(route_to_trips(route)) == 2
    evaluation = evaluate_route(hovering, route)
    assert evaluation.task_hover_time_s == pytest.approx(2 * hovering.hover_s[1])


def test_ortools_splits_the_hand_made_trip():
    pytest.importorskip("ortools")
    from service.solvers.ortools_adapter import solve_ortools

    plain, hovering = _two_close_points(False), _two_close_points(True)
    assert len(route_to_trips(solve_ortools(plain, time_limit_ms=100))) == 1
    route = solve_ortools(hovering, time_limit_ms=100)
    assert len(route_to_trips(route)) == 2
    evaluate_route(hovering, route)


# --- a start state natively in PyVRP ----------------------------------------------------------


def _start_instance(n: int, seed: int, charger: ChargerParams, start) -> Instance:
    """Random points and hovers; `start` a StartState, or (x, y, soc, k): committed to the k
    points nearest (x, y), nearest first."""
    from service.core.start import StartState

    rng = np.random.default_rng(seed)
    points = rng.uniform(-5000.0, 5000.0, (n, 2))
    if not isinstance(start, StartState):
        x, y, soc, k = start
        nearest = np.argsort(np.hypot(points[:, 0] - x, points[:, 1] - y))[:k] + 1
        start = StartState.at(x, y, soc, nearest.tolist())
    return Instance.build(
        [0.0, 0.0], points, charger=charger, hover_s=rng.uniform(0.0, 120.0, n), start=start
    )


def _attached_cw(instance: Instance) -> list[list[int]]:
    from service.solvers.first_trip import attach_first_trip, base_problem

    base = base_problem(instance)
    return order_trips(
        instance, attach_first_trip(instance, base.to_original(clarke_wright_trips(base.instance)))
    )


def test_pyvrp_from_the_worked_vector_goes_home_first():
    from service.core.start import StartState
    from service.solvers.pyvrp_start import pyvrp_trips_from_start

    instance = Instance.build(
        [0.0, 0.0], [[3000.0, 4000.0]], hover_s=[60.0], start=StartState.at(3000.0, 0.0, 0.5)
    )
    trips = pyvrp_trips_from_start(instance, time.perf_counter() + 0.1)
    assert trips == [[], [1]]
    route = instance_route(instance, trips)
    assert route == [-1, 0, 1, 0]
    assert evaluate_route(instance, route).mission_time_s == pytest.approx(1360.0, abs=0.05)


START_STATES = {  # x, y, soc, how many of the nearest points are committed
    "air-half": (3000.0, 0.0, 0.5, 0),
    "air-committed": (-2000.0, 1500.0, 0.9, 2),
    "base-low": (0.0, 0.0, 0.3, 0),
}


@pytest.mark.parametrize("state", START_STATES)
@pytest.mark.parametrize("preset", CHARGERS)
@pytest.mark.parametrize("n", SIZES)
def test_pyvrp_from_a_start_is_feasible_and_never_worse_than_its_seed(n, preset, state):
    from service.solvers.pyvrp_start import pyvrp_trips_from_start

    instance = _start_instance(n, 400 + n, CHARGERS[preset], START_STATES[state])
    committed = instance.start.committed
    seed_trips = _attached_cw(instance)
    trips = pyvrp_trips_from_start(instance, time.perf_counter() + 0.2)
    assert trips is not None
    assert trips[0][: len(committed)] == list(committed)
    assert sorted(p for t in trips for p in t) == list(range(1, n + 1))
    evaluation = evaluate_route(instance, instance_route(instance, trips))
    assert evaluation.mission_time_s <= trips_mission_time_s(instance, seed_trips) * (1 + MISSION_RTOL)
    assert evaluation.mission_time_s == pytest.approx(trips_mission_time_s(instance, trips), rel=1e-9)


@pytest.mark.parametrize("first_used", [True, False])
def test_pyvrp_start_objective_is_the_real_distance_less_the_way_home(first_used):
    """PyVRP's cost of a solution is its flight from where the committed points end (hovers as
    distance included) less the straight way home from there, whether the first vehicle flies
    points or not (an empty first trip still flies home)."""
    from service.solvers.pyvrp_start import _start_solution, start_problem

    instance = _start_instance(30, 9, CHARGERS["paper"], (2500.0, -1000.0, 0.8, 1))
    (c,) = instance.start.committed
    trips = _attached_cw(instance)
    if first_used:
        assert len(trips[0]) > 1
    else:  # the first trip's tail flown from the base instead
        trips = [[c], *(t for t in [trips[0][1:], *trips[1:]] if t)]
    problem = start_problem(instance)
    solution = _start_solution(problem, trips)
    assert solution.is_feasible()
    assert len(solution.routes()) == len(trips) - (0 if first_used else 1)
    pyvrp_m = (solution.distance() + sum(r.fixed_vehicle_cost() for r in solution.routes())) * 1e-3
    free = [p for p in range(1, 31) if p != c]
    real_m = (
        trip_distances_m(instance, trips).sum()
        - (instance.committed_path_m - instance.hover_m[c])  # the committed legs
        + instance.hover_m[free].sum()
        - instance.depot_distance_m[c]
    )
    assert pyvrp_m == pytest.approx(real_m, abs=1e-3 * 2 * (len(free) + 2))


def test_pyvrp_from_a_start_by_a_cluster_flies_it_in_the_first_trip():
    from service.core.start import StartState
    from service.solvers.pyvrp_start import pyvrp_trips_from_start

    rng = np.random.default_rng(5)
    cluster = np.array([6000.0, 0.0]) + rng.normal(0.0, 150.0, (6, 2))
    far = rng.uniform(-3000.0, 3000.0, (10, 2))
    instance = Instance.build(
        [0, 0], np.vstack([cluster, far]), hover_s=np.full(16, 30.0), start=StartState.at(6200.0, 0.0, 0.9)
    )
    trips = pyvrp_trips_from_start(instance, time.perf_counter() + 0.2)
    assert set(range(1, 7)) <= set(trips[0])
    evaluate_route(instance, instance_route(instance, trips))


def test_pyvrp_from_a_start_with_every_point_committed():
    from service.core.start import StartState
    from service.solvers.pyvrp_start import pyvrp_trips_from_start

    instance = Instance.build(
        [0, 0], [[100.0, 0.0], [200.0, 0.0]], start=StartState.at(50.0, 0.0, 0.9, (2, 1))
    )
    assert pyvrp_trips_from_start(instance, time.perf_counter() + 0.1) == [[2, 1]]
    with pytest.raises(ValueError, match="no start state"):
        pyvrp_trips_from_start(Instance.build([0, 0], [[100.0, 0.0]]), time.perf_counter() + 0.1)
