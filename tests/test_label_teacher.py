"""The `labels` teacher of the imitation term (issue 29 item 2): a label set's instances and
PyVRP trips as the targets inside the RL step (model_export/imitation.py `LabelPool`)."""

import hashlib
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from train_support import SMALL, tiny_config  # noqa: E402

from model_export.data import sample_instances, service_instances  # noqa: E402
from model_export.imitation import LabelPool, TripTeacher  # noqa: E402
from model_export.label import MANIFEST, shard_name  # noqa: E402
from model_export.model import AttentionPolicy  # noqa: E402
from model_export.rollout import PolicyRollout  # noqa: E402
from model_export.train import Phase, Trainer, _tensor  # noqa: E402
from service.core.features import symmetric_transforms  # noqa: E402
from service.core.trips import route_to_trips  # noqa: E402
from service.solvers.clarke_wright import solve_clarke_wright  # noqa: E402


def write_shard(directory, shard: int, sizes, seed: int) -> list[tuple[np.ndarray, float, list]]:
    """A label shard as `uav-route label` writes it (the arrays the pool reads), with
    Clarke-Wright routes standing in for PyVRP's (deterministic), listed in the manifest."""
    rng = np.random.default_rng(seed)
    coords, ranges, routes = [], [], []
    for n in sizes:
        batch = sample_instances(rng, 1, n)
        instance, _ = service_instances(batch)[0]
        coords.append(batch.coords[0])
        ranges.append(float(batch.range_norm[0]))
        routes.append(np.asarray(solve_clarke_wright(instance), dtype=np.int32))
    path = directory / shard_name(shard)
    np.savez_compressed(
        path,
        n=np.array(sizes, dtype=np.int32),
        range_norm=np.array(ranges),
        coords=np.concatenate(coords),
        coord_offsets=np.concatenate([[0], np.cumsum([len(c) for c in coords])]),
        routes=np.concatenate(routes),
        route_offsets=np.concatenate([[0], np.cumsum([len(r) for r in routes])]),
    )
    manifest_path = directory / MANIFEST
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {"shards": {}}
    manifest["shards"][path.name] = {"sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    manifest_path.write_text(json.dumps(manifest))
    return [(c, r, route_to_trips(route.tolist())) for c, r, route in zip(coords, ranges, routes)]


def _canonical(trips) -> set[tuple[int, ...]]:
    """Trips as a set, each up to its direction (the trainer's cost does not see either)."""
    return {min(tuple(t), tuple(t[::-1])) for t in trips}


def test_a_label_batch_is_one_size_under_symmetries_with_the_labels_own_trips(tmp_path):
    labels = write_shard(tmp_path, 0, [8, 8, 8, 6], seed=3)
    pool = LabelPool(tmp_path)
    assert len(pool) == 4 and sorted(pool.by_n) == [6, 8]
    rng = np.random.default_rng(0)
    seen_sizes = set()
    for _ in range(6):
        batch, trips = pool.draw(rng, 32)
        n = batch.coords.shape[1] - 1
        seen_sizes.add(n)
        pairs = set()
        for coords, r, target in zip(batch.coords, batch.range_norm, trips):
            # which label (and which of its 8 symmetries) this row is
            matches = [
                (i, s)
                for i, (xy, _, _) in enumerate(labels)
                if len(xy) == n + 1
                for s, moved in enumerate(symmetric_transforms(xy, 8))
                if np.array_equal(moved, coords)
            ]
            assert len(matches) >= 1
            i, s = matches[0]
            pairs.add((i, s))
            assert r == labels[i][1]
            assert target == labels[i][2]  # the label's trips, node for node
        # fewer than 32 labels of the size: distinct (instance, symmetry) pairs, all of them
        assert len(pairs) == len(trips) == {8: 24, 6: 8}[n]
    assert seen_sizes == {6, 8}


def test_a_teacher_forced_rollout_flies_exactly_the_labels_trips(tmp_path):
    labels = write_shard(tmp_path, 0, [9, 9, 9], seed=11)
    batch, trips = LabelPool(tmp_path).draw(np.random.default_rng(1), 5)
    torch.manual_seed(0)
    rollout = PolicyRollout(AttentionPolicy(SMALL))
    coords, r = _tensor(batch, None)
    teacher = TripTeacher(trips, coords.shape[1])
    _, set_logp, _, actions = rollout(coords, r, 1, teacher=teacher, return_actions=True)
    assert bool(teacher.active.all())
    for target, route in zip(trips, actions[:, 0].tolist()):
        assert _canonical(route_to_trips([0, *route])) == _canonical(target)
    # every decision after the first move is scored: n points + one return per trip, less one
    n_decisions = [9 + len(t) - 1 for t in trips]
    assert teacher.decisions.tolist() == n_decisions
    assert bool((set_logp < 0).all())
    assert {tuple(map(tuple, t)) for t in trips} <= {tuple(map(tuple, lab[2])) for lab in labels}


def test_the_pool_loads_shards_written_after_it_was_made(tmp_path):
    write_shard(tmp_path, 0, [7, 7], seed=5)
    pool = LabelPool(tmp_path)
    assert pool.refresh() == 0 and len(pool) == 2
    write_shard(tmp_path, 1, [7, 10], seed=6)
    assert pool.refresh() == 1 and len(pool) == 4 and sorted(pool.by_n) == [7, 10]
    (tmp_path / shard_name(2)).write_bytes(b"partial")  # not yet in the manifest: skipped
    assert pool.refresh() == 0 and pool.files == [shard_name(0), shard_name(1)]


# One seeded optimiser step (tiny_config, seed 1234, n drawn from 6-10, imitation_batch 4,
# the label set of `write_shard(dir, 0, [8, 8, 9, 10, 10, 10], seed=21)`): (n, batch, loss,
# mean rollout length, sum and sum of |.| of the clipped gradient). Computed with this
# trainer (session 19) by running this test's body and printing the figures.
# The REINFORCE term of "both" is that of tests/test_losses.py's "both" (same n, batch, mean
# length 7.3606); only the imitation term's teacher differs (loss 0.3065 against 0.3182).
REFERENCE_STEPS = {
    "both": (10, 4, 0.3065268248319626, 7.36055850982666, 0.13198438565648532, 58.7251102442727),
    "imitation": (10, 4, 1.1156381368637085, 3.986783027648926, 0.08663765715059195, 60.60643102704578),
}


@pytest.mark.parametrize("objective", sorted(REFERENCE_STEPS))
def test_a_seeded_label_teacher_step_gives_its_recorded_figures(tmp_path, objective):
    labels = tmp_path / "labels"
    labels.mkdir()
    write_shard(labels, 0, [8, 8, 9, 10, 10, 10], seed=21)
    cfg = tiny_config(tmp_path / "run", imitation_batch=4, label_dir=str(labels))
    cfg.phases = [Phase(6, 10, 10.0, objective=objective, imitation_coef=0.5, teacher="labels")]
    trainer = Trainer(cfg)
    out = trainer.train_step(cfg.phases[0])
    grads = [p.grad.double() for p in trainer.policy.parameters() if p.grad is not None]
    figures = (
        out["n"],
        out["batch"],
        out["loss"],
        out["cost"],
        sum(g.sum().item() for g in grads),
        sum(g.abs().sum().item() for g in grads),
    )
    assert trainer.labels is not None and len(trainer.labels) == 6
    n, batch, loss, cost, grad_sum, grad_abs = REFERENCE_STEPS[objective]
    assert (out["n"], out["batch"]) == (n, batch)
    assert out["loss"] == pytest.approx(loss, rel=1e-5)
    assert out["cost"] == pytest.approx(cost, rel=1e-6)
    assert figures[4] == pytest.approx(grad_sum, rel=1e-4, abs=1e-5)
    assert figures[5] == pytest.approx(grad_abs, rel=1e-5)
