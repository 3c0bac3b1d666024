"""The trainer's loss objects (model_export/losses.py): first-step targets, objectives, their
registries, and one seeded optimiser step per target, objective and baseline."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from train_support import tiny_config  # noqa: E402

from model_export.losses import (  # noqa: E402
    FIRST_STEP_TARGETS,
    OBJECTIVES,
    BestGreedy,
    ExpectedAdvantage,
    ExpectedGreedyAdvantage,
    Imitation,
    PhaseLosses,
    Reinforce,
    ReinforceAndImitation,
    SoftGreedy,
    expected_advantage,
    pomo_advantage,
)
from model_export.train import CHOICES, Phase, TrainConfig, Trainer  # noqa: E402


def test_pomo_advantage_is_against_the_instance_mean_with_the_leader_scaled():
    length = torch.tensor([[1.0, 2.0, 3.0], [4.0, 2.0, 6.0]])  # means 2 and 4
    plain = pomo_advantage(length)
    assert torch.allclose(plain, torch.tensor([[-0.5, 0.0, 0.5], [0.0, -0.5, 0.5]]))
    led = pomo_advantage(length, leader_coef=4.0)  # leaders: rollout 0, then rollout 1
    assert torch.allclose(led, torch.tensor([[-2.0, 0.0, 0.5], [0.0, -2.0, 0.5]]))
    assert not led.requires_grad


def test_expected_advantage_or_cross_entropy_to_the_best_greedy_start():
    p = torch.tensor([[0.1, 0.2, 0.3, 0.4], [0.25, 0.25, 0.25, 0.25]])  # base, then points 1-3
    first_logp = p.log()
    starts = torch.tensor([[1, 3], [2, 3]])
    advantage = torch.tensor([[-0.5, 0.5], [0.1, -0.1]])
    # expected: p renormalised over the starts: (0.2 * -0.5 + 0.4 * 0.5) / 0.6 and (0.1 - 0.1) / 2
    expected = ExpectedAdvantage().loss(first_logp, starts, advantage, None)
    assert expected.item() == pytest.approx(0.1 / 0.6 / 2)
    greedy = torch.tensor([[5.0, 4.0], [3.0, 6.0]])  # best greedy starts: point 3, then point 2
    ce = BestGreedy().loss(first_logp, starts, advantage, greedy)
    assert ce.item() == pytest.approx(-(np.log(0.4) + np.log(0.25)) / 2)
    # expected_greedy: the expected advantage of the greedy lengths, whatever the rollouts' advantage
    from_greedy = ExpectedGreedyAdvantage().loss(first_logp, starts, advantage, greedy)
    mean = greedy.mean(dim=1, keepdim=True)
    assert from_greedy.item() == pytest.approx(
        expected_advantage(first_logp, starts, (greedy - mean) / mean).item()
    )
    # (0.2 * 1/9 + 0.4 * -1/9) / 0.6 and (0.25 * -1/3 + 0.25 * 1/3) / 0.5, averaged
    assert from_greedy.item() == pytest.approx(-0.2 / 9 / 0.6 / 2)


def test_soft_greedy_is_the_cross_entropy_to_a_softmax_of_greedy_lengths():
    p = torch.tensor([[0.1, 0.2, 0.3, 0.4]])
    starts = torch.tensor([[1, 2, 3]])
    greedy = torch.tensor([[10.0, 10.0 + 0.2 * np.log(2), 12.0]])  # mean (32 + 0.2 ln 2) / 3
    temperature = 0.1 / ((32.0 + 0.2 * np.log(2)) / 3)  # T * mean G = 0.1
    # q = softmax(0, -2 ln 2, -20) = (0.8, 0.2, e^-20 / 1.25): the two near-ties share the target
    q = np.array([1.0, 0.25, np.exp(-20.0)]) / (1.25 + np.exp(-20.0))
    expected = -(q * np.log([0.2, 0.3, 0.4])).sum()
    loss = SoftGreedy(temperature).loss(p.log(), starts, torch.zeros(1, 3), greedy)
    assert loss.item() == pytest.approx(expected, rel=1e-5)
    # colder: the target becomes the best start alone (the "best_greedy" loss)
    cold = SoftGreedy(1e-4).loss(p.log(), starts, torch.zeros(1, 3), greedy)
    assert cold.item() == pytest.approx(-np.log(0.2), rel=1e-5)


def test_every_config_name_builds_its_loss_object_from_the_phase_settings():
    # the names are the config file's and the CLI's: they must not change
    assert CHOICES["first_step_target"] == ("expected", "best_greedy", "soft_greedy", "expected_greedy")
    assert CHOICES["objective"] == ("rl", "imitation", "both")
    assert set(FIRST_STEP_TARGETS) == set(CHOICES["first_step_target"])
    assert set(OBJECTIVES) == set(CHOICES["objective"])
    built = {}
    for target in CHOICES["first_step_target"]:
        for objective in CHOICES["objective"]:
            phase = Phase(6, 10, 1.0, first_step_target=target, objective=objective, imitation_coef=0.2)
            cfg = TrainConfig(first_step_temperature=0.07, first_step_coef=0.5, leader_coef=8.0)
            built[target, objective] = PhaseLosses.of(
                lambda name, phase=phase, cfg=cfg: phase.setting(name, cfg)
            )
    for losses in built.values():
        assert (losses.first_step_coef, losses.leader_coef) == (0.5, 8.0)
    assert built["expected", "rl"].first_step == ExpectedAdvantage()
    assert built["best_greedy", "rl"].first_step == BestGreedy()
    assert built["soft_greedy", "rl"].first_step == SoftGreedy(0.07)  # the config's temperature
    assert built["expected_greedy", "rl"].first_step == ExpectedGreedyAdvantage()
    assert [built["expected", o].objective for o in CHOICES["objective"]] == [
        Reinforce(),
        Imitation(),
        ReinforceAndImitation(0.2),  # the phase's coefficient
    ]
    assert not ExpectedAdvantage.needs_greedy
    assert BestGreedy.needs_greedy and SoftGreedy.needs_greedy and ExpectedGreedyAdvantage.needs_greedy


def test_objectives_backpropagate_their_terms_in_order_each_on_its_own():
    weight = torch.tensor(2.0, requires_grad=True)
    order = []

    def term(name, factor, batch, cost):
        def compute():
            order.append(name)
            return weight * factor, batch, cost

        return compute

    rl, imitation = term("rl", 3.0, 10, 1.5), term("imitation", 5.0, 4, 1.2)
    done = ReinforceAndImitation(0.5).backward(rl, imitation)
    assert order == ["rl", "imitation"]
    assert done.loss == pytest.approx(6.0 + 0.5 * 10.0) and (done.batch, done.cost) == (10, 1.5)
    assert weight.grad.item() == pytest.approx(3.0 + 0.5 * 5.0)
    weight.grad = None
    order.clear()
    alone = Imitation().backward(rl, imitation)
    assert order == ["imitation"] and (alone.loss, alone.batch, alone.cost) == (10.0, 4, 1.2)
    assert weight.grad.item() == pytest.approx(5.0)
    order.clear()
    assert Reinforce().backward(rl, imitation).batch == 10 and order == ["rl"]


# One seeded optimiser step (tiny_config, seed 1234, n drawn from 6-10, imitation_batch 4,
# rollout_batch 5 for the rollout baseline) per first-step target, objective and baseline:
# (n, batch, loss, mean rollout length, sum and sum of |.| of the clipped gradient).
# Computed with the trainer before its first-step targets and objectives became loss objects
# (the string-flag `first_step_loss` / `Trainer.train_step` of commit b770b17), by running
# this test's body and printing the figures; the loss objects gave the same figures to the
# last bit on the same machine, and the same parameters after two steps.
REFERENCE_STEPS = {
    "expected": (10, 4, 0.6864210367202759, 7.36055850982666, -0.010117578081099796, 60.4864862421383),
    "best_greedy": (10, 4, 1.1541131734848022, 7.36055850982666, -0.48610086872428226, 58.216917867756976),
    "soft_greedy": (10, 4, 2.4845211505889893, 7.36055850982666, -0.3655228957188262, 58.9284673966243),
    "expected_greedy": (
        10,
        4,
        1.8608273267745972,
        7.36055850982666,
        -0.046812962249034376,
        61.32449511911844,
    ),
    "imitation": (10, 4, 1.1021357774734497, 6.489232063293457, -0.07202573526157131, 65.16112886743592),
    "both": (10, 4, 0.3181866854429245, 7.36055850982666, 0.14942599364070666, 58.817770744594426),
    "rollout": (10, 5, -1.7623056173324585, 6.2273030281066895, -0.22013720209690668, 62.35315461905758),
    "rollout_both": (
        10,
        5,
        -0.7177467346191406,
        6.2273030281066895,
        -0.07955943989518982,
        63.093326557716324,
    ),
}
REFERENCE_SETTINGS = {
    "expected": ("pomo", {"first_step_target": "expected", "leader_coef": 4.0}),
    "best_greedy": ("pomo", {"first_step_target": "best_greedy", "first_step_coef": 0.5}),
    "soft_greedy": ("pomo", {"first_step_target": "soft_greedy", "first_step_temperature": 0.05}),
    "expected_greedy": ("pomo", {"first_step_target": "expected_greedy", "leader_coef": 8.0}),
    "imitation": ("pomo", {"objective": "imitation"}),
    "both": ("pomo", {"objective": "both", "imitation_coef": 0.5}),
    "rollout": ("rollout", {}),
    "rollout_both": ("rollout", {"objective": "both"}),
}


@pytest.mark.parametrize("case", sorted(REFERENCE_STEPS))
def test_a_seeded_step_gives_the_figures_of_the_string_flag_trainer(tmp_path, case):
    baseline, settings = REFERENCE_SETTINGS[case]
    rollout_batch = 5 if baseline == "rollout" else None
    cfg = tiny_config(tmp_path / "run", baseline=baseline, imitation_batch=4, rollout_batch=rollout_batch)
    cfg.phases = [Phase(6, 10, 10.0, **settings)]
    trainer = Trainer(cfg)
    out = trainer.train_step(cfg.phases[0])
    grads = [p.grad.double() for p in trainer.policy.parameters() if p.grad is not None]
    n, batch, loss, cost, grad_sum, grad_abs = REFERENCE_STEPS[case]
    assert (out["n"], out["batch"]) == (n, batch)
    assert out["loss"] == pytest.approx(loss, rel=1e-5)
    assert out["cost"] == pytest.approx(cost, rel=1e-6)
    assert sum(g.sum().item() for g in grads) == pytest.approx(grad_sum, rel=1e-4, abs=1e-5)
    assert sum(g.abs().sum().item() for g in grads) == pytest.approx(grad_abs, rel=1e-5)
