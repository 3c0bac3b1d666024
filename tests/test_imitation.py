"""Imitation of local-search teachers: the teacher's allowed sets, teacher-forced rollouts."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from train_support import SMALL, tiny_config  # noqa: E402

from model_export.data import sample_instances  # noqa: E402
from model_export.imitation import TripTeacher, local_search_trips, teacher_step  # noqa: E402
from model_export.model import AttentionPolicy  # noqa: E402
from model_export.rollout import PolicyRollout  # noqa: E402
from model_export.train import Phase, TrainConfig, Trainer, _tensor  # noqa: E402
from service.core.trips import route_to_trips  # noqa: E402


def _allowed(teacher: TripTeacher) -> set[int]:
    return set(torch.nonzero(teacher.allowed()[0, 0]).flatten().tolist())


def test_teacher_allows_any_trip_end_at_the_base_then_follows_that_trip():
    teacher = TripTeacher([[[1, 2, 4], [3]]], n_nodes=5)
    assert _allowed(teacher) == {1, 4, 3}  # both ends of [1, 2, 4], and 3
    teacher.advance(torch.tensor([[4]]))  # [1, 2, 4] flown backwards
    assert _allowed(teacher) == {2}
    teacher.advance(torch.tensor([[2]]))
    assert _allowed(teacher) == {1}
    teacher.advance(torch.tensor([[1]]))
    assert _allowed(teacher) == {0}
    teacher.advance(torch.tensor([[0]]))
    assert _allowed(teacher) == {3}
    teacher.advance(torch.tensor([[3]]))
    assert _allowed(teacher) == {0}


def test_teacher_step_follows_the_liked_end_and_scores_the_whole_set_after_the_first_move():
    teacher = TripTeacher([[[1, 2], [3], [4]]], n_nodes=5)
    mask = torch.tensor([[[False, True, True, True, True]]])
    not_done = torch.tensor([[False]])
    p = torch.tensor([[[0.0, 0.1, 0.2, 0.3, 0.4]]])  # p(base), p(1) ... p(4)
    selected, set_logp = teacher_step(p.log(), mask, not_done, teacher)
    assert selected.item() == 4  # the policy's favourite trip end
    assert set_logp.item() == 0.0 and teacher.decisions.tolist() == [0.0]  # first move: no loss
    teacher.advance(torch.tensor([[0]]))  # (the rollout's return to base)
    p = torch.tensor([[[0.0, 0.1, 0.3, 0.1, 0.5]]])  # 4 is flown: ends 1, 2, 3 remain
    selected, set_logp = teacher_step(p.log(), mask, not_done, teacher)
    assert selected.item() == 2 and set_logp.item() == pytest.approx(np.log(0.5))
    p = torch.tensor([[[0.5, 0.4, 0.0, 0.1, 0.0]]])  # inside [2, 1]: only 1 is the teacher's
    selected, set_logp = teacher_step(p.log(), mask, not_done, teacher)
    assert selected.item() == 1 and set_logp.item() == pytest.approx(np.log(0.4))
    assert teacher.decisions.tolist() == [2.0]


def test_a_teacher_whose_next_node_is_masked_is_abandoned_without_nan_gradients():
    teacher = TripTeacher([[[1, 2]]], n_nodes=3)
    logits = torch.tensor([[[0.0, 1.0, 2.0]]], requires_grad=True)
    logp = torch.log_softmax(logits, dim=-1)
    teacher.advance(torch.tensor([[1]]))  # inside the trip: the teacher wants 2
    teacher.started[:] = True
    mask = torch.tensor([[[True, True, False]]])  # but 2 is masked
    selected, set_logp = teacher_step(logp, mask, torch.tensor([[False]]), teacher)
    assert not teacher.active[0] and set_logp.item() == 0.0 and selected.item() in (0, 1)
    set_logp.sum().backward()
    assert torch.isfinite(logits.grad).all()


@pytest.mark.parametrize("n", [8, 15])
def test_teacher_forced_rollouts_fly_the_teachers_trips(n):
    torch.manual_seed(0)
    rollout = PolicyRollout(AttentionPolicy(SMALL)).eval()
    batch = sample_instances(np.random.default_rng(n), 6, n)
    coords, r = _tensor(batch, "cpu")
    with torch.no_grad():
        greedy_length, greedy_logp, _, actions = rollout(coords, r, 1, greedy=True, return_actions=True)
        own = [route_to_trips([0, *a.tolist()]) for a in actions[:, 0]]
        teacher = TripTeacher(own, n + 1)
        length, set_logp, _, _ = rollout(coords, r, 1, teacher=teacher)
    # its own greedy route as teacher: the same length, every decision counted
    assert torch.allclose(length, greedy_length, rtol=1e-5)
    assert teacher.decisions.tolist() == [n + len(t) - 1 for t in own]  # all but the first move
    assert (set_logp >= greedy_logp - 1e-4).all()  # a set holds at least the greedy choice
    improved = local_search_trips(batch, actions[:, 0].numpy())
    with torch.no_grad():
        teacher = TripTeacher(improved, n + 1)
        length, _, _, flown = rollout(coords, r, 1, teacher=teacher, return_actions=True)
    assert teacher.active.all()
    for b, trips in enumerate(improved):
        xy = batch.coords[b][[0, *(p for t in trips for p in [*t, 0])]]
        expected = np.hypot(*(xy[1:] - xy[:-1]).T).sum()
        assert length[b, 0].item() == pytest.approx(expected, rel=1e-5)
        assert length[b, 0] <= greedy_length[b, 0] * (1 + 1e-5)  # local search never lengthens
        flown_trips = route_to_trips([0, *flown[b, 0].tolist()])
        assert sorted(sorted(t) for t in flown_trips) == sorted(sorted(t) for t in trips)


@pytest.mark.parametrize("objective", ["imitation", "both"])
def test_an_imitation_phase_trains_on_teacher_forced_rollouts(tmp_path, objective, monkeypatch):
    import model_export.train as train_module

    seen = []
    real = train_module.local_search_trips
    monkeypatch.setattr(train_module, "local_search_trips", lambda b, r: seen.append(len(r)) or real(b, r))
    cfg = tiny_config(tmp_path / "run", imitation_batch=5)
    cfg.phases = [Phase(6, 10, 1e-9), Phase(6, 10, 10.0, objective=objective)]
    cfg.max_steps = 3
    trainer = Trainer(cfg)
    before = {k: v.clone() for k, v in trainer.policy.state_dict().items()}
    trainer.run()
    assert seen == [5, 5]  # the first step is still the first phase's (rl)
    assert any(not torch.equal(before[k], v) for k, v in trainer.policy.state_dict().items())
    assert np.isfinite([row["train_loss"] for row in trainer.history]).all()
    assert TrainConfig.from_dict(cfg.to_dict()).phases[1].objective == objective
    with pytest.raises(ValueError, match="objective"):
        Phase(6, 10, 1.0, objective="imitate")


def test_a_phase_weights_its_imitation_term_with_its_own_coefficient(tmp_path):
    """The same seeded step with the phase's imitation_coef at 0, 1 and 3: the step's loss
    is the RL loss plus coef x the same imitation loss (the RL term comes first, so both
    terms see the same instances)."""

    def first_loss(**phase_settings) -> float:
        cfg = tiny_config(tmp_path / "run", imitation_batch=4, imitation_coef=0.5)
        cfg.phases = [Phase(6, 10, 10.0, **phase_settings)]
        cfg.max_steps = 1
        trainer = Trainer(cfg)
        trainer.run()
        return trainer.history[0]["train_loss"]

    rl = first_loss(objective="rl")
    assert first_loss(objective="both", imitation_coef=0.0) == pytest.approx(rl, abs=1e-6)
    one = first_loss(objective="both", imitation_coef=1.0) - rl
    assert one > 0  # a cross-entropy
    assert first_loss(objective="both", imitation_coef=3.0) - rl == pytest.approx(3 * one, rel=1e-4)
    assert first_loss(objective="both") - rl == pytest.approx(0.5 * one, rel=1e-4)  # the config's
    with pytest.raises(ValueError, match="imitation_coef"):
        Phase(6, 10, 1.0, imitation_coef=-0.1)


def test_objective_and_imitation_batch_flags_reach_the_config(captured_train_configs):
    import model_export.train as train_module

    seen = captured_train_configs
    assert train_module.main(["--objective", "both", "--imitation-batch", "12"]) == 0
    assert (seen[0].objective, seen[0].imitation_batch) == ("both", 12)
    assert seen[0].phases[0].setting("objective", seen[0]) == "both"
