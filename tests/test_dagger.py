"""DAgger labels: the policy's prefix, PyVRP's continuation from the start state, the forced
teacher and the trainer's `dagger` phase."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from train_support import SMALL, tiny_config  # noqa: E402

from model_export.dagger import DaggerLabel, decisions_of, relabel, split_route  # noqa: E402
from model_export.data import sample_instances, service_instances  # noqa: E402
from model_export.imitation import TripTeacher  # noqa: E402
from model_export.model import AttentionPolicy  # noqa: E402
from model_export.rollout import PolicyRollout  # noqa: E402
from model_export.train import Phase, Trainer, _tensor  # noqa: E402
from service.core.evaluate import route_problems  # noqa: E402
from service.core.trips import route_to_trips, trips_mission_time_s, trips_to_route  # noqa: E402


def test_split_route_and_decision_count():
    actions = [3, 1, 0, 2, 4, 0, 0, 0]  # trips [3, 1] and [2, 4], then finished
    assert decisions_of(np.array(actions)) == 6
    assert split_route(actions, 1) == ([], [3])
    assert split_route(actions, 3) == ([[3, 1]], [])
    assert split_route(actions, 5) == ([[3, 1]], [2, 4])


def _greedy(batch):
    torch.manual_seed(0)
    rollout = PolicyRollout(AttentionPolicy(SMALL)).eval()
    coords, r = _tensor(batch, "cpu")
    with torch.no_grad():
        _, _, _, actions = rollout(coords, r, 1, greedy=True, return_actions=True)
    return rollout, actions[:, 0].numpy()


@pytest.mark.parametrize("cut", [1, 0.5, -1])
def test_a_label_goes_on_from_the_prefix_and_covers_every_point_once(cut):
    batch = sample_instances(np.random.default_rng(3), 3, 12)
    _, actions = _greedy(batch)
    for b, (instance, _) in enumerate(service_instances(batch)):
        length = decisions_of(actions[b])
        route = [int(a) for a in actions[b, :length]]
        t = {1: 1, 0.5: length // 2, -1: length - 1}[cut]
        label = relabel(batch.coords[b], float(batch.range_norm[b]), route, t, 30.0, seed=0)
        assert label.prefix == route[:t]
        done, current = split_route(route, t)
        trips = [*done, current + label.continuation, *label.trips]
        trips = [trip for trip in trips if trip]
        assert sorted(p for trip in trips for p in trip) == list(range(1, 13))
        assert not route_problems(instance, trips_to_route(trips))
        if t == 1:  # everything but the first point is the teacher's: never worse than greedy
            greedy = trips_mission_time_s(instance, route_to_trips([0, *route]))
            assert trips_mission_time_s(instance, trips) <= greedy * (1 + 1e-9)


def test_the_forced_prefix_is_flown_unscored_then_the_teachers_continuation_is_scored():
    batch = sample_instances(np.random.default_rng(5), 2, 10)
    rollout, actions = _greedy(batch)
    coords, r = _tensor(batch, "cpu")
    # instance 0: prefix ends inside a trip; its continuation and trips are reversed greedy's
    route0 = [int(a) for a in actions[0, : decisions_of(actions[0])]]
    t0 = next(i for i in range(2, len(route0)) if route0[i - 1] != 0)
    done, current = split_route(route0, t0)
    rest_trips = route_to_trips([0, *route0])[len(done) + 1 :]
    own_rest = route_to_trips([0, *route0])[len(done)][len(current) :]
    labels = [DaggerLabel(route0[:t0], own_rest, [trip[::-1] for trip in rest_trips]), None]
    teacher = TripTeacher.after_prefix(labels, coords.shape[1])
    with torch.no_grad():
        _, _, _, flown = rollout(coords, r, 1, teacher=teacher, return_actions=True)
    assert flown[0, 0, :t0].tolist() == route0[:t0]
    assert flown[0, 0, t0 : t0 + len(own_rest)].tolist() == own_rest
    rest = len(route0) - t0  # decisions after the prefix, every one scored
    assert teacher.decisions.tolist() == [float(rest), 0.0]  # the None label is never scored
    assert not teacher.active[1]


def test_a_dagger_phase_trains_with_a_labeller_one_batch_ahead(tmp_path):
    cfg = tiny_config(tmp_path / "run", imitation_batch=3, dagger_floor_ms=5.0, dagger_per_point_ms=1.0)
    cfg.phases = [Phase(6, 10, 10.0, objective="imitation", teacher="dagger")]
    cfg.max_steps = 3
    trainer = Trainer(cfg)
    before = {k: v.clone() for k, v in trainer.policy.state_dict().items()}
    trainer.run()
    assert trainer.dagger is not None and len(trainer.dagger.in_flight) == 1  # the next batch
    assert trainer.dagger.submitted == 3 * 4  # 2 batches on the first step, 1 on each other
    assert any(not torch.equal(before[k], v) for k, v in trainer.policy.state_dict().items())
    assert np.isfinite([row["train_loss"] for row in trainer.history]).all()
