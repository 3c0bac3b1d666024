"""Decoding strategies: feasible routes visiting every point once, and their defining properties."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import LIMITED_CHARGER, uniform_instance

from service.core import Instance, UavParams, route_problems
from service.core.state import DecodingState
from service.core.trips import order_trips, trips_mission_time_s, trips_to_route
from service.inference.decoding import (
    BeamSearch,
    DecodeContext,
    Greedy,
    Multistart,
    Rollouts,
    Sampling,
    initial_state,
    row_mission_times,
)
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"


@pytest.fixture(scope="module")
def policy() -> OnnxPolicy:
    return OnnxPolicy.load(MODEL_DIR, threads=1)


def tight_instance(n: int = 30, seed: int = 3) -> Instance:
    """Points 4.5-5 km out with R = 10.5 km: at most 1.5 km per trip between points."""
    rng = np.random.default_rng(seed)
    radius = rng.uniform(4500.0, 5000.0, n)
    angle = rng.uniform(0, 2 * np.pi, n)
    uav = UavParams(battery_wh=43.8 * 10_500.0 / 20_188.7)
    return Instance.build([0.0, 0.0], np.c_[radius * np.cos(angle), radius * np.sin(angle)], uav=uav)


STRATEGIES = [Greedy(), Sampling(16, seed=1), BeamSearch(8), Multistart(augment=False), Multistart()]
INSTANCES = {
    "n1": lambda: uniform_instance(1, 0),
    "n2": lambda: uniform_instance(2, 0),
    "n20": lambda: uniform_instance(20, 1),
    "n100": lambda: uniform_instance(100, 2),
    "tight": tight_instance,
    "limited": lambda: uniform_instance(40, 4, charger=LIMITED_CHARGER),
}


def assert_visits_every_point_once(instance: Instance, trips) -> None:
    route = trips_to_route(trips)
    assert route_problems(instance, route) == []
    assert sorted(p for t in trips for p in t) == list(range(1, instance.n_points + 1))


@pytest.mark.parametrize("name", list(INSTANCES))
@pytest.mark.parametrize("strategy", STRATEGIES, ids=lambda s: f"{s.name}-{getattr(s, 'augment', '')}")
def test_every_strategy_returns_a_feasible_route(policy, name, strategy):
    instance = INSTANCES[name]()
    decoded = strategy.decode(DecodeContext(policy, RoutingBatch.whole(instance)))
    assert_visits_every_point_once(instance, decoded.trips)
    assert not decoded.truncated
    expected = trips_mission_time_s(instance, order_trips(instance, decoded.trips))
    assert decoded.mission_time_s == pytest.approx(expected, rel=1e-9)


def test_the_tight_range_needs_many_trips(policy):
    instance = tight_instance()
    decoded = Greedy().decode(DecodeContext(policy, RoutingBatch.whole(instance)))
    # a trip spends >= 9 km on its first and last legs, so its points lie within 1.5 km
    assert len(decoded.trips) >= 6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_beam_width_one_is_greedy(policy, seed):
    instance = uniform_instance(30, seed)
    context = DecodeContext(policy, RoutingBatch.whole(instance))
    assert BeamSearch(1).decode(context).trips == Greedy().decode(context).trips


def test_sampling_is_reproducible_with_a_seed(policy):
    instance = uniform_instance(25, 5)
    context = DecodeContext(policy, RoutingBatch.whole(instance))
    first = Sampling(12, seed=7).decode(context)
    assert Sampling(12, seed=7).decode(context).trips == first.trips
    others = {tuple(map(tuple, Sampling(12, seed=s).decode(context).trips)) for s in range(8, 12)}
    assert len(others | {tuple(map(tuple, first.trips))}) > 1


def test_sampling_keeps_the_best_of_its_samples(policy):
    instance = uniform_instance(25, 6)
    context = DecodeContext(policy, RoutingBatch.whole(instance))
    few = Sampling(1, seed=3).decode(context)
    many = Sampling(64, seed=3).decode(context)
    assert many.mission_time_s <= few.mission_time_s + 1e-9


def test_a_past_deadline_still_returns_a_feasible_route(policy):
    instance = uniform_instance(60, 7)
    for strategy in STRATEGIES:
        decoded = strategy.decode(DecodeContext(policy, RoutingBatch.whole(instance)), deadline=0.0)
        assert decoded.truncated
        assert_visits_every_point_once(instance, decoded.trips)


def test_matrix_state_masks_match_decoding_state_exactly():
    """Precomputed distances and the in-place hot path apply DecodingState's rule bit for bit."""
    instance = tight_instance(40, 9)
    batch = RoutingBatch.whole(instance)
    rows = 6
    reference = DecodingState.initial(batch.coords_m[0], batch.max_trip_m, rows)
    immutable = initial_state(batch, np.zeros(rows, dtype=np.int64))
    live = Rollouts(immutable)
    rng = np.random.default_rng(0)
    while not reference.finished.all():
        mask = reference.mask()
        np.testing.assert_array_equal(immutable.mask(), mask)
        np.testing.assert_array_equal(live.mask(), mask)
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        reference, immutable = reference.update(choice), immutable.update(choice)
        live.update(choice)
        for state in (immutable, live.state):
            np.testing.assert_array_equal(state.remaining, reference.remaining)
            np.testing.assert_array_equal(state.length, reference.length)
            np.testing.assert_array_equal(state.visited, reference.visited)
    assert live.finished_all()


def test_row_mission_times_match_the_ordered_mission_time():
    instance = uniform_instance(15, 8, charger=LIMITED_CHARGER)
    batch = RoutingBatch.whole(instance)
    rng = np.random.default_rng(1)
    routes = []
    for _ in range(4):
        perm = rng.permutation(np.arange(1, 16))
        trips = [perm[i : i + 3].tolist() for i in range(0, 15, 3)]
        routes.append(trips)
    width = max(len(trips_to_route(t)) for t in routes) + 2
    steps = np.zeros((len(routes), width), dtype=np.int64)
    for k, trips in enumerate(routes):
        r = trips_to_route(trips)[1:]
        steps[k, : len(r)] = r
    got = row_mission_times(batch, np.zeros(len(routes), dtype=np.int64), steps)
    want = [trips_mission_time_s(instance, order_trips(instance, t)) for t in routes]
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("strategy", [Greedy(), Sampling(4, seed=0), BeamSearch(4), Multistart(False)])
def test_sector_batches_decode_every_point_once(policy, strategy):
    """Above the trained size: padded sectors decoded in one pass, dummies never chosen."""
    instance = uniform_instance(230, 10)
    batch = RoutingBatch.sectors(instance, max_points=60)
    assert batch.groups == 4 and batch.padding.sum() == 4 * 58 - 230  # 58, 58, 57, 57 points
    decoded = strategy.decode(DecodeContext(policy, batch))
    assert_visits_every_point_once(instance, decoded.trips)


def test_a_cancelled_request_stops_decoding_with_a_feasible_route(policy):
    from service.cancellation import CancelToken, cancel_scope

    instance = uniform_instance(60, 21)
    token = CancelToken()
    token.cancel("client went away")
    with cancel_scope(token):
        decoded = Sampling(64, seed=0).decode(DecodeContext(policy, RoutingBatch.whole(instance)))
    assert decoded.truncated
    assert_visits_every_point_once(instance, decoded.trips)


@pytest.mark.parametrize("name", ["n20", "tight", "limited"])
def test_the_single_rollout_fast_path_matches_the_batched_loop(policy, name):
    from service.inference.decoding import greedy_choice, run_rollouts

    instance = INSTANCES[name]()
    context = DecodeContext(policy, RoutingBatch.whole(instance))
    cache, group = context.cache(1), np.zeros(1, dtype=np.int64)
    fast, _ = run_rollouts(context, cache, group, 1, greedy_choice, float("inf"))
    batched, _ = run_rollouts(context, cache, group, 1, lambda lp, m: greedy_choice(lp, m), float("inf"))
    np.testing.assert_array_equal(fast.steps_array(), batched.steps_array())
    for field in ("current", "remaining", "visited", "n_visited", "length"):
        np.testing.assert_array_equal(getattr(fast.state, field), getattr(batched.state, field))
