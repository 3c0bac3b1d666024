"""The decoder's fast paths (issue 34) give the numbers of the plain ones, bit for bit.

Flushed subnormals in the decoder step, the precomputed reach rows, the in-place beam state,
the first-move test and the column-wise cumulative sums of sampling each replace a slower
formulation of the same arithmetic; tests/test_golden_routes.py holds the routes.
"""

from __future__ import annotations

import ctypes
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import uniform_instance

from service.core import Instance
from service.core.state import DecodingState
from service.inference.decoding import (
    BeamSearch,
    DecodeContext,
    DecodingError,
    Greedy,
    Multistart,
    Rollouts,
    Sampling,
    initial_state,
    sampling_choice,
)
from service.inference.onnx_policy import DenormalFlush, OnnxPolicy
from service.inference.problems import RoutingBatch
from service.inference.rollouts import column_cdf, first_moves, forced

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"


@pytest.fixture(scope="module")
def policy() -> OnnxPolicy:
    return OnnxPolicy.load(MODEL_DIR, threads=1)


@pytest.fixture(scope="module")
def plain_policy() -> OnnxPolicy:
    return OnnxPolicy.load(MODEL_DIR, threads=1, flush_denormals=False)


def _mxcsr() -> int:
    env = (ctypes.c_uint32 * 8)()
    ctypes.CDLL("libm.so.6").fegetenv(env)
    return env[DenormalFlush.MXCSR_WORD]


def _subnormals_survive() -> bool:
    return float((np.array([1e-39], dtype=np.float32) * np.float32(1.0))[0]) != 0.0


@pytest.mark.parametrize("case", ["whole-100", "sectors-230"])  # sectors: padded with dummy nodes
def test_flushed_decoder_steps_give_the_plain_log_probs_bit_for_bit(policy, plain_policy, case):
    if DenormalFlush.for_this_thread() is None:
        pytest.skip("no flush-to-zero control on this platform")
    instance = uniform_instance(100, 3) if case == "whole-100" else uniform_instance(230, 4)
    batch = RoutingBatch.whole(instance) if case == "whole-100" else RoutingBatch.sectors(instance, 60)
    cache = DecodeContext(policy, batch).cache(1)
    rng = np.random.default_rng(0)
    nodes = batch.n_nodes
    for rollouts in (1, 16, 64):
        flushed, plain = policy.stepper(cache, rollouts), plain_policy.stepper(cache, rollouts)
        assert flushed.flushed and not plain.flushed
        for _ in range(8):
            mask = rng.random((batch.groups, rollouts, nodes)) < rng.uniform(0.02, 0.9)
            mask[..., 0] = True
            last = rng.integers(0, nodes, (batch.groups, rollouts))
            remaining = rng.uniform(0.05, 6.0, (batch.groups, rollouts))
            got = flushed(last, remaining, mask).copy()
            want = plain(last, remaining, mask).copy()
            np.testing.assert_array_equal(got, want)
            reference = policy.step(cache, last, remaining, mask)  # the unbound session run
            np.testing.assert_array_equal(got, reference)
            assert _subnormals_survive()


def test_a_flushed_call_restores_the_threads_floating_point_environment():
    flush = DenormalFlush.for_this_thread()
    if flush is None:
        pytest.skip("no flush-to-zero control on this platform")
    before = _mxcsr()
    inside = flush.wrap(lambda: (_mxcsr(), _subnormals_survive()))()
    assert inside[0] & DenormalFlush.FTZ_DAZ == DenormalFlush.FTZ_DAZ and inside[1] is False
    assert _mxcsr() == before and _subnormals_survive()

    def fails():
        raise RuntimeError("decoder failed")

    with pytest.raises(RuntimeError):
        flush.wrap(fails)()
    assert _mxcsr() == before and _subnormals_survive()

    # a running thread keeps its own environment while another one is flushed
    check, checked, seen = threading.Event(), threading.Event(), []

    def other():
        check.wait()
        seen.append(_subnormals_survive())
        checked.set()

    worker = threading.Thread(target=other)
    worker.start()
    flush.wrap(lambda: (check.set(), checked.wait(10.0)))()
    worker.join()
    assert seen == [True]


def test_an_unflushed_policy_decodes_the_same_routes(policy, plain_policy):
    instance = uniform_instance(60, 11)
    for strategy in (Greedy(), Sampling(8, seed=4), BeamSearch(4), Multistart(augment=False)):
        fast = strategy.decode(DecodeContext(policy, RoutingBatch.whole(instance)))
        plain = strategy.decode(DecodeContext(plain_policy, RoutingBatch.whole(instance)))
        assert fast.trips == plain.trips


def _reference_forced(mask: np.ndarray) -> bool:
    moves = mask.sum(axis=1)
    if moves.min() == 0:
        raise DecodingError("no move")
    return bool(moves.max() == 1)


def test_first_moves_is_the_move_count_rule_and_leaves_the_mask_alone():
    rng = np.random.default_rng(1)
    for _ in range(300):
        rows, nodes = int(rng.integers(1, 9)), int(rng.integers(2, 12))
        mask = rng.random((rows, nodes)) < rng.choice([0.05, 0.15, 0.5])
        copy = mask.copy()
        try:
            want = _reference_forced(mask)
        except DecodingError:
            with pytest.raises(DecodingError):
                first_moves(mask)
            np.testing.assert_array_equal(mask, copy)
            continue
        only, first = first_moves(mask, np.arange(rows) * nodes)
        assert only == want == forced(mask)
        np.testing.assert_array_equal(first, copy.argmax(axis=1))
        np.testing.assert_array_equal(mask, copy)


@pytest.mark.parametrize("shape", [(5, 40), (40, 40), (300, 21), (1280, 101)])
def test_column_cdf_is_numpys_cumsum_bit_for_bit(shape):
    rng = np.random.default_rng(2)
    values = np.exp(rng.normal(-3.0, 4.0, shape)).astype(np.float32)
    values[rng.random(shape) < 0.4] = 0.0
    got = column_cdf(values)
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, np.cumsum(values, axis=1, dtype=np.float64).T)


def _reference_sampling(rng):
    """sampling_choice as it was: numpy's row-wise cumsum, the count of cdf entries <= u."""

    def choose(log_probs, mask):
        cdf = np.cumsum(np.exp(log_probs), axis=1, dtype=np.float64)
        u = rng.random(len(cdf)) * cdf[:, -1]
        selected = np.minimum((cdf <= u[:, None]).sum(axis=1), cdf.shape[1] - 1)
        bad = ~mask[np.arange(len(selected)), selected]
        if bad.any():
            selected[bad] = log_probs[bad].argmax(axis=1)
        return selected

    return choose


@pytest.mark.parametrize("rows", [3, 64, 101, 102, 700])
def test_sampling_choice_picks_what_the_row_wise_rule_picked(rows):
    rng = np.random.default_rng(3)
    nodes = 101
    new, old = sampling_choice(np.random.default_rng(9)), _reference_sampling(np.random.default_rng(9))
    for _ in range(20):
        mask = rng.random((rows, nodes)) < rng.uniform(0.01, 0.6)
        mask[:, 0] = True
        logits = np.where(mask, rng.normal(0.0, 3.0, (rows, nodes)), -np.inf)
        log_probs = (logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))).astype(np.float32)
        np.testing.assert_array_equal(new(log_probs, mask), old(log_probs, mask))


def _hover_instance(n: int, seed: int) -> Instance:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-5000.0, 5000.0, (n, 2))
    return Instance.build([0.0, 0.0], points, hover_s=rng.uniform(0.0, 120.0, n))


@pytest.mark.parametrize("hovers", [False, True])
def test_precomputed_reach_rows_and_in_place_takes_follow_the_immutable_state(hovers):
    """Rollouts (reach rows, flat steps, `take`) against DecodingState recomputing every sum."""
    instance = _hover_instance(70, 5) if hovers else uniform_instance(70, 5)
    batch = RoutingBatch.sectors(instance, 25)  # 3 sectors with dummies
    group = np.repeat(np.arange(batch.groups), 4)
    start = initial_state(batch, group)
    plain = replace(start, reach_m=None)  # sums every step, as before
    live = Rollouts(start)
    rng = np.random.default_rng(6)
    while not plain.finished.all():
        mask = plain.mask()
        np.testing.assert_array_equal(start.mask(), mask)
        np.testing.assert_array_equal(live.mask(), mask)
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        plain, start = plain.update(choice), start.update(choice)
        live.update(choice)
        order = np.sort(rng.integers(0, len(group), len(group)))  # beams re-index their parents
        plain, start = plain.take(order), start.take(order)
        live.take(order)
        for state in (start, live.state):
            for name in ("current", "remaining", "visited", "n_visited", "length", "group", "max_trip"):
                np.testing.assert_array_equal(getattr(state, name), getattr(plain, name))
    assert live.finished_all()


def test_beam_state_snapshot_matches_a_decoding_state_replay(policy):
    """The in-place beam keeps the rows DecodingState.take/update would have given."""
    from service.inference.strategies import _Beam, backtrack

    instance = uniform_instance(40, 9)
    context = DecodeContext(policy, RoutingBatch.whole(instance))
    beam = _Beam(context, 5)
    replay = initial_state(context.batch, np.zeros(1, dtype=np.int64))
    while not beam.finished():
        beam.step()
        replay = replay.take(beam.parents[-1]).update(beam.nodes[-1])
        state = beam.state
        for name in ("current", "remaining", "visited", "n_visited", "length"):
            np.testing.assert_array_equal(getattr(state, name), getattr(replay, name))
    rows = np.arange(beam.state.batch_size)
    assert backtrack(beam.parents, beam.nodes, rows).shape == (len(rows), len(beam.nodes))


def test_decoding_state_with_reach_rows_masks_as_without():
    rng = np.random.default_rng(10)
    coords = np.vstack([[0.0, 0.0], rng.uniform(-1.0, 1.0, (12, 2))])
    hover = np.r_[0.0, rng.uniform(0.0, 0.3, 12)]
    plain = DecodingState.initial(coords, 4.0, batch_size=3, hover_m=hover)
    distance = np.hypot(*np.moveaxis(coords[None, :, None, :] - coords[None, None, :, :], -1, 0))
    reach_m = distance + (hover + distance[:, 0, :])[:, None, :]
    fast = replace(plain, distance=distance, group=np.zeros(3, dtype=np.int64), reach_m=reach_m)
    while not plain.finished.all():
        mask = plain.mask()
        np.testing.assert_array_equal(fast.mask(), mask)
        choice = np.array([rng.choice(np.flatnonzero(m)) for m in mask])
        plain, fast = plain.update(choice), fast.update(choice)
        np.testing.assert_array_equal(fast.remaining, plain.remaining)


def test_the_profile_tool_accounts_for_the_decode(policy):
    from service.inference.profiling import profile_case

    row = profile_case(policy, Greedy(), 20, repeats=1)
    assert row["calls"] > 0 and row["rollouts"] == 1
    parts = row["encoder"] + row["decoder"] + row["distances"] + row["scoring"]
    assert 0.0 < parts <= row["total"] and row["rest"] == pytest.approx(row["total"] - parts)
