"""Task hover times in decoding (issue 31, PROBLEM.md section 6): masks, moves and scoring.

A point i may be chosen when d(current, i) + hover_m[i] + d(i, 0) fits the range left, a move
there spends d(current, i) + hover_m[i], and a trip's recharge counts its hovers' energy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import LIMITED_CHARGER

from service.core import ChargerParams, Instance, evaluate_route
from service.core.evaluate import InfeasibleRouteError
from service.core.state import DecodingState, advance_one, feasible_mask, home_cost, reach, routes_from_steps
from service.core.trips import order_trips, ordered_route, trips_mission_time_s, trips_to_route
from service.inference.decoding import (
    BeamSearch,
    DecodeContext,
    Greedy,
    Multistart,
    Rollouts,
    Sampling,
    best_order_mission_time_s,
    initial_state,
    row_mission_times,
)
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
CHARGERS = {"paper": ChargerParams(), "limited": LIMITED_CHARGER}


@pytest.fixture(scope="module")
def policy() -> OnnxPolicy:
    return OnnxPolicy.load(MODEL_DIR, threads=1)


def hover_instance(n: int, seed: int, charger: ChargerParams) -> Instance:
    """n uniform points within 5 km of the base, each with a task hover of 0-120 s."""
    rng = np.random.default_rng(seed)
    points = rng.uniform(-5000.0, 5000.0, (n, 2))
    return Instance.build([0.0, 0.0], points, charger=charger, hover_s=rng.uniform(0.0, 120.0, n))


def batch_for(instance: Instance) -> RoutingBatch:
    return RoutingBatch.whole(instance) if instance.n_points <= 200 else RoutingBatch.sectors(instance, 150)


STRATEGIES = [Greedy(), Sampling(16, seed=2), BeamSearch(4), Multistart()]


@pytest.mark.parametrize("charger", list(CHARGERS))
@pytest.mark.parametrize("n", [20, 60, 320])
@pytest.mark.parametrize("strategy", STRATEGIES, ids=lambda s: s.name)
def test_every_strategy_gives_feasible_routes_scored_with_their_hovers(policy, n, charger, strategy):
    instance = hover_instance(n, seed=n + len(charger), charger=CHARGERS[charger])
    batch = batch_for(instance)
    if n == 320:
        assert batch.groups == 3
        if isinstance(strategy, Multistart):
            strategy = Multistart(augment=False)  # 8 transforms of 3 sectors: seconds for no more cover
    decoded = strategy.decode(DecodeContext(policy, batch))
    route = trips_to_route(decoded.trips)
    evaluation = evaluate_route(instance, route)  # raises when a trip breaks the range with its hovers
    assert sorted(p for t in decoded.trips for p in t) == list(range(1, n + 1))
    assert evaluation.task_hover_time_s == pytest.approx(instance.task_hover_time_s)
    ordered = evaluate_route(instance, ordered_route(instance, route)).mission_time_s
    assert best_order_mission_time_s(instance, route) == pytest.approx(ordered, rel=1e-9)
    assert decoded.mission_time_s == pytest.approx(ordered, rel=1e-9)
    assert not decoded.truncated


def test_row_mission_times_count_hovers_in_every_trip_and_the_mission():
    """Random trips of a sector batch scored in one pass against the ordered trips' mission time."""
    instance = hover_instance(40, 5, LIMITED_CHARGER)
    batch = RoutingBatch.sectors(instance, 15)  # 3 sectors of 13-14 points, one dummy in two of them
    rng = np.random.default_rng(3)
    rows = []
    for g in range(batch.groups):
        points = np.flatnonzero(~batch.padding[g])[1:]
        for _ in range(3):
            perm = rng.permutation(points)
            cuts = np.sort(rng.choice(np.arange(1, len(perm)), 3, replace=False))
            trips = [t.tolist() for t in np.split(perm, cuts)]
            rows.append((g, trips_to_route(trips)[1:]))
    width = max(len(r) for _, r in rows) + 2
    steps = np.zeros((len(rows), width), dtype=np.int64)
    for k, (_, r) in enumerate(rows):
        steps[k, : len(r)] = r
    group = np.array([g for g, _ in rows])
    got = row_mission_times(batch, group, steps)
    for k, (g, r) in enumerate(rows):
        # one sector's trips scored on an instance of that sector's points alone,
        # plus the hover time of the instance's other points (row_mission_times adds the whole)
        trips = [batch.node_index[g][np.asarray(t)].tolist() for t in _split(r)]
        keep = sorted(p for t in trips for p in t)
        index = {p: i + 1 for i, p in enumerate(keep)}
        part = Instance.build(
            [0.0, 0.0], instance.coords_m[keep], charger=instance.charger, hover_s=instance.hover_s[keep]
        )
        local = [[index[p] for p in t] for t in trips]
        expected = trips_mission_time_s(part, order_trips(part, local))  # random trips: may be too long
        expected += instance.task_hover_time_s - part.task_hover_time_s
        assert got[k] == pytest.approx(expected, rel=1e-9)


def _split(route_tail):
    trips, trip = [], []
    for node in route_tail:
        if node == 0:
            if trip:
                trips.append(trip)
            trip = []
        else:
            trip.append(int(node))
    return trips


def hand_instance() -> Instance:
    """Two points 6 km out, 2 km apart; point 2 hovers long enough that no trip holds both.

    Without the hover 0 -> 1 -> 2 -> 0 flies 14.3 km of the ~20.2 km range; with it, point 2
    is out of reach from point 1 (and point 1 from point 2) though each alone is a feasible trip.
    """
    base = Instance.build([0.0, 0.0], [[6000.0, 0.0], [6000.0, 2000.0]])
    per_s = float(base.energy.hover_equivalent_m(1.0))
    d12, d20 = 2000.0, float(np.hypot(6000.0, 2000.0))
    spare = base.max_trip_distance_m - (6000.0 + d12 + d20)  # what 0-1-2-0 leaves without hovers
    hover_s = (spare + 600.0) / per_s  # 600 m short with the hover; 2 d(2, 0) + hover still fits
    assert 2 * d20 + hover_s * per_s <= base.max_trip_distance_m
    return Instance.build([0.0, 0.0], [[6000.0, 0.0], [6000.0, 2000.0]], hover_s=[0.0, hover_s])


def test_a_hover_makes_a_point_unreachable_from_the_current_node():
    instance = hand_instance()
    plain = Instance.build([0.0, 0.0], instance.coords_m[1:])
    with pytest.raises(InfeasibleRouteError):
        evaluate_route(instance, [0, 1, 2, 0])
    with pytest.raises(InfeasibleRouteError):
        evaluate_route(instance, [0, 2, 1, 0])
    evaluate_route(plain, [0, 1, 2, 0])

    for inst, reachable in ((plain, True), (instance, False)):
        batch = RoutingBatch.whole(inst)
        # immutable state, the in-place hot path and the scalar form all agree
        state = initial_state(batch, np.zeros(2, dtype=np.int64)).update(np.array([1, 2]))
        live = Rollouts(initial_state(batch, np.zeros(2, dtype=np.int64)))
        live.update(np.array([1, 2]))
        want = [[True, False, reachable], [True, reachable, False]]
        assert state.mask().tolist() == want
        assert live.mask().tolist() == want
        distance = batch.distance_m[0]
        hover = None if batch.hover_m is None else batch.hover_m[0]
        reach_from = reach(distance, home_cost(distance[0], hover))
        for row, node in enumerate((1, 2)):
            unvisited = np.array([True, node != 1, node != 2])
            step = float(distance[0, node])
            remaining, _ = advance_one(
                node,
                step,
                inst.max_trip_distance_m,
                inst.max_trip_distance_m,
                unvisited,
                0.0 if hover is None else float(hover[node]),
            )
            assert remaining == state.remaining[row]
            own = feasible_mask(reach_from[node], remaining, inst.max_trip_distance_m, unvisited, node, False)
            assert own.tolist() == want[row]


def test_every_strategy_flies_the_hand_case_in_two_trips(policy):
    instance = hand_instance()
    for strategy in STRATEGIES:
        decoded = strategy.decode(DecodeContext(policy, RoutingBatch.whole(instance)))
        assert sorted(map(sorted, decoded.trips)) == [[1], [2]]
        route = trips_to_route(decoded.trips)
        assert decoded.mission_time_s == pytest.approx(
            evaluate_route(instance, route).mission_time_s, rel=1e-9
        )


def test_random_rollouts_with_hovers_are_feasible_and_spend_their_hovers():
    """Any choice the mask allows keeps every trip within range with its hovers (the evaluator)."""
    instance = hover_instance(30, 9, ChargerParams())
    batch = RoutingBatch.whole(instance)
    rng = np.random.default_rng(4)
    state = initial_state(batch, np.zeros(12, dtype=np.int64))
    reference = DecodingState.initial(batch.coords_m[0], batch.max_trip_m, 12, hover_m=batch.hover_m[0])
    live = Rollouts(state)
    steps = []
    while not reference.finished.all():
        mask = reference.mask()
        np.testing.assert_array_equal(state.mask(), mask)
        np.testing.assert_array_equal(live.mask(), mask)
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        steps.append(choice)
        reference, state = reference.update(choice), state.update(choice)
        live.update(choice)
        np.testing.assert_array_equal(state.remaining, reference.remaining)
        np.testing.assert_array_equal(live.remaining, reference.remaining)
    for route, length in zip(routes_from_steps(np.stack(steps, axis=1)), reference.length):
        assert evaluate_route(instance, route).distance_m == pytest.approx(length)


def test_without_hover_times_the_batch_carries_none():
    instance = Instance.build([0.0, 0.0], [[1000.0, 0.0], [0.0, 1000.0]], hover_s=[0.0, 0.0])
    assert instance.hover_s is None and RoutingBatch.whole(instance).hover_m is None
    with_hover = Instance.build([0.0, 0.0], [[1000.0, 0.0], [0.0, 1000.0]], hover_s=[0.0, 30.0])
    sectors = RoutingBatch.sectors(with_hover, 1)
    np.testing.assert_array_equal(sectors.hover_m[:, 0], 0.0)
    assert sorted(sectors.hover_m[:, 1].tolist()) == [0.0, float(with_hover.hover_m[2])]
