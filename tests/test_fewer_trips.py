"""The refinement's search for a route with one trip fewer (`service.solvers.refine`)."""

import time

import numpy as np
import pytest

from service.core import Instance
from service.core.start import StartState
from service.core.trips import order_trips, trips_mission_time_s
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.local_search import local_search
from service.solvers.refine import fewer_trips_pays, one_trip_fewer_seed, pyvrp_pass_first_neighbours, refine
from service.timing import TIMING
from tests.test_local_search import assert_feasible_trips


def corner_instance(n: int, seed: int) -> Instance:
    """Uniform points in a 7 km square with the base at a corner: trips reach a few points each."""
    rng = np.random.default_rng(seed)
    return Instance.build([0.0, 0.0], rng.uniform(0.0, 7000.0, (n, 2)))


def test_the_seed_dissolves_the_shortest_trip_where_it_costs_least():
    # base at 0; trip A out along the x axis to (2000, 0), up to (2000, 1000) and home, trip B
    # along the y axis, and the shortest trip a single point 10 m off A's first stretch: it
    # costs 0.2 m between A's points 1 and 2, far more anywhere else
    xy = [[1000.0, 0.0], [2000.0, 0.0], [2000.0, 1000.0], [0.0, 1000.0], [0.0, 2000.0], [1500.0, 10.0]]
    instance = Instance.build([0.0, 0.0], xy)
    seed = one_trip_fewer_seed(instance, [[1, 2, 3], [4, 5], [6]])
    assert seed == [[1, 6, 2, 3], [4, 5]]


def test_the_seed_keeps_every_point_once_and_drops_one_trip():
    instance = corner_instance(300, seed=3)
    trips = clarke_wright_trips(instance)
    seed = one_trip_fewer_seed(instance, trips)
    assert len(seed) == len(trips) - 1
    assert sorted(p for t in seed for p in t) == list(range(1, 301))


def test_it_pays_only_for_large_instances_with_time_to_spare():
    large, small = corner_instance(TIMING.fewer_trips_min_points, 1), corner_instance(200, 1)
    trips = clarke_wright_trips(large)
    far = time.perf_counter() + 1.0
    assert fewer_trips_pays(large, far, trips)
    assert not fewer_trips_pays(small, far, clarke_wright_trips(small))
    assert not fewer_trips_pays(large, time.perf_counter() + TIMING.fewer_trips_min_ms / 2000.0, trips)
    assert not fewer_trips_pays(large, far, trips[:1])
    started = Instance.build([0.0, 0.0], large.coords_m[1:], start=StartState.at(100.0, 100.0, 1.0))
    assert not fewer_trips_pays(started, far, trips)


def test_refine_tries_one_vehicle_fewer_then_warm_starts_from_the_better(monkeypatch):
    import service.solvers.pyvrp_adapter as adapter
    import service.solvers.refine as module

    monkeypatch.setattr(module, "pyvrp_pass_first_neighbours", lambda *args: None)  # our search first

    instance = corner_instance(400, seed=5)
    start = local_search(instance, clarke_wright_trips(instance), time.perf_counter() + 5.0)
    fleets, setups = [], []
    real_run, real_setup = adapter.run_pyvrp, adapter.pyvrp_setup

    def spy_run(instance, deadline, seed=0, initial_routes=None, **kwargs):
        fleets.append((kwargs["setup"].data.vehicle_type(0).num_available, len(initial_routes)))
        return real_run(instance, deadline, seed, initial_routes, **kwargs)

    def spy_setup(*args, **kwargs):
        setups.append(real_setup(*args, **kwargs))
        return setups[-1]

    monkeypatch.setattr(adapter, "run_pyvrp", spy_run)
    monkeypatch.setattr(adapter, "pyvrp_setup", spy_setup)
    began = time.perf_counter()
    trips = refine(instance, start, began + 0.5, method="auto")
    assert time.perf_counter() - began < 0.5 + 0.05
    k = len(start)
    assert fleets[0] == (k - 1, k - 1)  # one vehicle fewer, from the dissolved seed
    assert fleets[1][0] == instance.n_points  # then the warm start with the whole fleet
    assert len(fleets) == 2 and len(setups) == 1
    assert_feasible_trips(instance, trips)
    assert trips_mission_time_s(instance, trips) <= trips_mission_time_s(
        instance, order_trips(instance, start)
    )


@pytest.mark.parametrize("n", [299, 300])
def test_the_size_threshold_is_the_timing_tables(n):
    instance = corner_instance(n, seed=2)
    pays = fewer_trips_pays(instance, time.perf_counter() + 1.0, clarke_wright_trips(instance))
    assert pays == (n >= TIMING.fewer_trips_min_points)


def test_pyvrp_passes_first_on_large_instances_with_time_for_it():
    large, small = corner_instance(500, 4), corner_instance(TIMING.pyvrp_setup_small_max_points, 4)
    trips = len(clarke_wright_trips(large))
    assert pyvrp_pass_first_neighbours(large, time.perf_counter() + 0.3, trips) == 50
    # 26 ms of set-up, 0.014 x 500 x trips (about 12) = 84 ms of pass
    assert pyvrp_pass_first_neighbours(large, time.perf_counter() + 0.03, trips) is None
    assert (
        pyvrp_pass_first_neighbours(small, time.perf_counter() + 1.0, trips) is None
    )  # our search first up to 100


def test_refine_on_a_large_instance_starts_with_pyvrps_pass_not_our_search(monkeypatch):
    import service.solvers.pyvrp_adapter as adapter
    import service.solvers.refine as module

    instance = corner_instance(500, seed=6)
    start = clarke_wright_trips(instance)
    calls = []
    real_pass = adapter.local_search_pass
    monkeypatch.setattr(module, "local_search", lambda *args, **kwargs: calls.append("ours"))
    monkeypatch.setattr(adapter, "local_search_pass", lambda *args: calls.append("pass") or real_pass(*args))
    began = time.perf_counter()
    trips = refine(instance, start, began + 0.3, method="auto")
    assert time.perf_counter() - began < 0.3 + 0.05
    assert calls == ["pass"]
    assert_feasible_trips(instance, trips)
    assert trips_mission_time_s(instance, trips) < trips_mission_time_s(
        instance, order_trips(instance, start)
    )


def test_pyvrps_pass_returns_feasible_trips_no_longer_than_its_start():
    from service.core.trips import trip_distances_m
    from service.solvers.pyvrp_adapter import local_search_pass, pyvrp_setup

    instance = corner_instance(300, seed=7)
    start = clarke_wright_trips(instance)
    passed = local_search_pass(pyvrp_setup(instance), instance, start)
    assert_feasible_trips(instance, passed)
    assert trip_distances_m(instance, passed).sum() < trip_distances_m(instance, start).sum()
