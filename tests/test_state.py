"""The decoder's feasibility mask (paper section IV-B) on hand-made instances."""

from dataclasses import replace

import numpy as np

from service.core import Instance, evaluate_route
from service.core.state import DecodingState, advance_one, feasible_mask, reach, routes_from_steps


def _state(points, max_trip):
    coords = np.vstack([[0.0, 0.0], points])
    return DecodingState.initial(coords, max_trip)


def test_start_masks_the_base_only():
    state = _state([[1.0, 0.0], [0.0, 2.0]], max_trip=10.0)
    assert state.mask().tolist() == [[False, True, True]]


def test_range_masks_points_that_cannot_be_reached_and_returned_from():
    # From (3,0) with 4 left: (3,1) costs 1 + 3.16 > 4, so only the base is allowed.
    state = _state([[3.0, 0.0], [3.0, 1.0]], max_trip=10.0).update([1])
    assert np.isclose(state.remaining[0], 7.0)
    assert state.mask().tolist() == [[True, False, True]]
    tight = _state([[3.0, 0.0], [3.0, 1.0]], max_trip=7.1).update([1])
    assert tight.mask().tolist() == [[True, False, False]]


def test_visited_and_finished():
    state = _state([[1.0, 0.0]], max_trip=10.0).update([1])
    assert state.mask().tolist() == [[True, False]]
    done = state.update([0])
    assert done.finished.tolist() == [True]
    assert done.mask().tolist() == [[True, False]]  # a finished rollout stays at the base
    assert np.isclose(done.remaining[0], 10.0) and np.isclose(done.length[0], 2.0)


def test_shared_coords_and_take():
    coords = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    state = DecodingState.initial(coords, 10.0, batch_size=3).update([1, 2, 1])
    assert state.mask()[:, 1:].tolist() == [[False, True], [True, False], [False, True]]
    picked = state.take([1, 1])
    assert picked.current.tolist() == [2, 2] and picked.coords.shape[0] == 1


def test_random_masked_rollouts_are_feasible_routes():
    rng = np.random.default_rng(7)
    inst = Instance.build([0, 0], rng.uniform(-6000, 6000, (25, 2)))
    state = DecodingState.initial(inst.coords_m, inst.max_trip_distance_m, batch_size=16)
    steps = []
    while not state.finished.all():
        mask = state.mask()
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        steps.append(choice)
        state = state.update(choice)
    for route, length in zip(routes_from_steps(np.stack(steps, axis=1)), state.length):
        ev = evaluate_route(inst, route)
        assert np.isclose(ev.distance_m, length)


def test_precomputed_distances_of_several_problems_give_the_same_masks_and_lengths():
    rng = np.random.default_rng(5)
    coords = rng.uniform(-1.0, 1.0, (2, 9, 2))
    coords[:, 0] = 0.0
    group = np.array([0, 1, 1, 0])
    distance = np.hypot(*np.moveaxis(coords[:, :, None, :] - coords[:, None, :, :], -1, 0))
    plain = DecodingState.initial(coords[group], 3.0)
    matrix = replace(
        DecodingState.initial(coords[group], 3.0),
        coords=coords,
        depot_distance=distance[group, 0, :],
        distance=distance,
        group=group,
    )
    while not plain.finished.all():
        mask = plain.mask()
        np.testing.assert_array_equal(matrix.mask(), mask)
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        plain, matrix = plain.update(choice), matrix.update(choice)
        np.testing.assert_allclose(matrix.length, plain.length, rtol=1e-15)
        order = rng.permutation(4)  # beams re-index their parents
        plain, matrix = plain.take(order), matrix.take(order)
        group = group[order]
        np.testing.assert_array_equal(matrix.group, group)
        np.testing.assert_array_equal(matrix.visited, plain.visited)


def test_one_rollout_on_scalars_follows_the_batched_rules_bit_for_bit():
    """advance_one and the (N+1,) form of feasible_mask (the single greedy path) against the batch."""
    rng = np.random.default_rng(11)
    inst = Instance.build([0, 0], rng.uniform(-5000, 5000, (30, 2)))
    rows = 5
    state = DecodingState.initial(inst.coords_m, inst.max_trip_distance_m, batch_size=rows)
    distance = np.hypot(*np.moveaxis(state.coords[0][:, None] - state.coords[0][None], -1, 0))
    reach_from = reach(distance, distance[0])
    max_trip = float(state.max_trip[0])
    scalars = [[0, max_trip, 0, 0.0, np.ones(state.n_points + 1, dtype=bool)] for _ in range(rows)]
    while not state.finished.all():
        mask = state.mask()
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        for row, (current, remaining, n_visited, length, unvisited) in enumerate(scalars):
            own = feasible_mask(
                reach_from[current], remaining, max_trip, unvisited, current, n_visited >= state.n_points
            )
            np.testing.assert_array_equal(own, mask[row])
            node = int(choice[row])
            step = float(distance[current, node])
            remaining, newly = advance_one(node, step, remaining, max_trip, unvisited)
            scalars[row][:4] = [node, remaining, n_visited + newly, length + step]
        state = state.update(choice)
        assert [s[1] for s in scalars] == state.remaining.tolist()
        assert [s[2] for s in scalars] == state.n_visited.tolist()
        assert [s[3] for s in scalars] == state.length.tolist()
