"""Trainer smoke tests: a few steps, resume, ONNX export parity, DDP with two CPU processes."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
ort = pytest.importorskip("onnxruntime")

from train_support import SMALL, tiny_config  # noqa: E402

from model_export.export import export_policy, load_policy  # noqa: E402
from model_export.losses import (  # noqa: E402
    BestGreedy,
    ExpectedAdvantage,
    ExpectedGreedyAdvantage,
    expected_advantage,
    pomo_advantage,
)
from model_export.model import AttentionPolicy  # noqa: E402
from model_export.train import Phase, TrainConfig, Trainer  # noqa: E402
from service.checksum import sha256_file  # noqa: E402


@pytest.mark.parametrize("baseline", ["pomo", "rollout"])
def test_a_few_steps_write_log_checkpoints_and_resume(tmp_path, baseline):
    cfg = tiny_config(tmp_path / "run", baseline=baseline)
    Trainer(cfg).run()
    run = tmp_path / "run"
    assert (run / "last.pt").exists() and (run / "best.pt").exists() and (run / "curve.png").exists()
    rows = (run / "log.csv").read_text().splitlines()
    assert len(rows) == 3 and "greedy_gap_cw_pct" in rows[0]
    cfg.max_steps = 6
    resumed = Trainer(cfg, resume=str(run / "last.pt"))
    assert resumed.step == 4
    resumed.run()
    assert resumed.step == 6


def test_export_cli_ships_the_trainer_state_log_and_curve(tmp_path):
    import shutil

    from model_export.export import main as export_main

    cfg = tiny_config(tmp_path / "run")
    run = tmp_path / "run"
    Trainer(cfg).run()
    shutil.copyfile(run / "last.pt", tmp_path / "early.pt")  # 2 epochs
    cfg.max_steps = 6
    Trainer(cfg, resume=str(run / "last.pt")).run()  # last.pt: 3 epochs
    out = tmp_path / "export"
    args = [
        str(run / "best.pt"),
        "--out",
        str(out),
        "--trainer-state",
        "--history-from",
        str(run / "last.pt"),
    ]
    assert export_main(args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["training_files"]) == {"trainer_state.pt", "train_log.csv", "train_curve.png"}
    for name, entry in manifest["training_files"].items():
        assert entry["sha256"] == sha256_file(out / name)
    assert len((out / "train_log.csv").read_text().splitlines()) == 1 + 3  # header + last.pt's epochs
    best = torch.load(run / "best.pt", map_location="cpu", weights_only=False)
    assert manifest["validation"]["epoch"] == best["epoch"]
    assert (out / "trainer_state.pt").read_bytes() == (run / "best.pt").read_bytes()
    with pytest.raises(SystemExit):  # a history that does not continue the checkpoint's
        export_main(
            [
                str(run / "last.pt"),
                "--out",
                str(out),
                "--trainer-state",
                "--history-from",
                str(tmp_path / "early.pt"),
            ]
        )


def test_average_is_the_mean_of_the_weights_with_its_own_validation_row(tmp_path, capsys):
    from model_export.average import main as average_main
    from model_export.export import main as export_main

    cfg = tiny_config(tmp_path / "run", keep_epochs=True)
    Trainer(cfg).run()
    snaps = [tmp_path / "run" / "epoch1.pt", tmp_path / "run" / "epoch2.pt"]
    out = tmp_path / "avg.pt"
    assert (
        average_main(
            [str(s) for s in snaps]
            + ["--out", str(out), "--holdout-seed", "5", "--holdout-sizes", "7,9", "--threads", "1"]
            + ["--compare", str(snaps[0])]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "held-out set (seed 5)" in printed and "multi n9" in printed
    assert printed.count(str(snaps[0])) == 2  # averaged and compared
    avg = torch.load(out, map_location="cpu", weights_only=False)
    a, b = (torch.load(s, map_location="cpu", weights_only=False) for s in snaps)
    for name, tensor in avg["policy"].items():
        assert torch.allclose(tensor, (a["policy"][name] + b["policy"][name]) / 2), name
    assert avg["averaged_epochs"] == [1, 2] and avg["step"] == b["step"] == 4
    assert len(avg["history"]) == len(b["history"]) + 1
    assert avg["history"][-1]["phase_n"] == "mean of epochs 1/2"
    trainer = Trainer(cfg, resume=str(out))  # the trainer's own validation of the averaged weights
    for name, value in trainer.validate().items():
        assert avg["history"][-1][name] == pytest.approx(value, abs=1e-3), name
    assert export_main([str(out), "--out", str(tmp_path / "export"), "--trainer-state"]) == 0
    manifest = json.loads((tmp_path / "export" / "manifest.json").read_text())
    assert manifest["validation"]["phase_n"] == "mean of epochs 1/2"
    assert Trainer(cfg, resume=str(tmp_path / "export" / "trainer_state.pt")).step == 4  # resumable


def test_a_phase_can_set_its_own_learning_rate_and_leader_factor(tmp_path, monkeypatch):
    import model_export.train as train_module

    factors = []
    monkeypatch.setattr(
        train_module,
        "pomo_advantage",
        lambda length, coef: factors.append(coef) or pomo_advantage(length, coef),
    )
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [Phase(6, 10, 1e-9), Phase(6, 10, 10.0, lr=3e-5, leader_coef=4.0)]  # the first: one step
    trainer = Trainer(cfg)
    trainer.run()
    assert [g["lr"] for g in trainer.optimizer.param_groups] == [3e-5]
    assert factors == [1.0, 4.0, 4.0, 4.0]  # the first step is still the first phase's
    again = TrainConfig.from_dict(cfg.to_dict()).phases[1]
    assert (again.lr, again.leader_coef) == (3e-5, 4.0)


def test_a_phase_with_lr_end_decays_the_learning_rate_on_a_cosine():
    cfg = TrainConfig(lr=1e-4)
    phase = Phase(20, 200, 10.0, lr=3e-5, lr_end=1e-5)
    # cosine from 3e-5 to 1e-5 over 10 minutes: halfway is the midpoint, the ends are the ends
    assert [phase.lr_at(m, cfg) for m in (0.0, 5.0, 10.0, 12.0)] == pytest.approx([3e-5, 2e-5, 1e-5, 1e-5])
    assert phase.lr_at(2.5, cfg) == pytest.approx(1e-5 + 2e-5 * (1 + np.cos(np.pi / 4)) / 2)
    assert Phase(20, 200, 10.0, lr_end=1e-5).lr_at(0.0, cfg) == pytest.approx(1e-4)  # from the config's lr
    assert Phase(20, 200, 10.0, lr=3e-5).lr_at(9.0, cfg) == 3e-5  # no lr_end: constant
    assert TrainConfig.from_dict(TrainConfig(phases=[phase]).to_dict()).phases[0].lr_end == 1e-5
    with pytest.raises(ValueError, match="lr_end"):
        Phase(20, 200, 10.0, lr_end=0.0)


def test_the_trainer_sets_the_decayed_learning_rate_of_its_phase(tmp_path):
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [Phase(6, 10, 10.0, lr=3e-5, lr_end=1e-5)]
    trainer = Trainer(cfg)
    trainer.elapsed_s = 5.0 * 60.0  # resumed halfway through the phase
    cfg.max_steps = 1
    trainer.run()
    (lr,) = [g["lr"] for g in trainer.optimizer.param_groups]
    assert lr == pytest.approx(2e-5)  # set before the step, at 5 of the 10 minutes


def spy_on_first_step_targets(monkeypatch) -> list[dict]:
    """Record every first-step loss the trainer computes: the target object, its inputs and
    its value (the trainer's phases build their targets through the spied registry)."""
    import model_export.losses as losses_module

    calls = []
    real = losses_module.first_step_target

    class Spy:
        def __init__(self, target):
            self.target = target
            self.needs_greedy = target.needs_greedy

        def loss(self, first_logp, starts, advantage, greedy_length):
            value = self.target.loss(first_logp, starts, advantage, greedy_length)
            calls.append(
                {
                    "target": self.target,
                    "first_logp": first_logp.detach(),
                    "starts": starts,
                    "greedy": greedy_length,
                    "loss": value.detach(),
                }
            )
            return value

    monkeypatch.setattr(losses_module, "first_step_target", lambda name, setting: Spy(real(name, setting)))
    return calls


def test_a_soft_greedy_phase_passes_its_temperature_and_rejects_one_not_above_zero(tmp_path, monkeypatch):
    calls = spy_on_first_step_targets(monkeypatch)
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [Phase(6, 10, 10.0, first_step_target="soft_greedy", first_step_temperature=0.05)]
    cfg.max_steps = 2
    Trainer(cfg).run()
    assert [c["target"].temperature for c in calls] == [0.05, 0.05]
    again = TrainConfig.from_dict(cfg.to_dict()).phases[0]
    assert (again.first_step_target, again.first_step_temperature) == ("soft_greedy", 0.05)
    with pytest.raises(ValueError, match="first_step_temperature"):
        Phase(6, 10, 1.0, first_step_temperature=0.0)
    with pytest.raises(ValueError, match="first_step_temperature"):
        TrainConfig(first_step_temperature=-0.1)


def test_an_expected_greedy_phase_takes_the_first_step_advantage_from_greedy_lengths(tmp_path, monkeypatch):
    import model_export.train as train_module

    calls = spy_on_first_step_targets(monkeypatch)
    rollouts = []
    real_forward = train_module.PolicyRollout.forward

    def spy_forward(self, *args, greedy=False, **kwargs):
        out = real_forward(self, *args, greedy=greedy, **kwargs)
        if greedy and kwargs.get("first_nodes") is not None:
            rollouts.append(out[0])
        return out

    monkeypatch.setattr(train_module.PolicyRollout, "forward", spy_forward)
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [Phase(6, 10, 10.0, first_step_target="expected_greedy", leader_coef=8.0)]
    cfg.max_steps = 1
    Trainer(cfg).run()
    (call,) = calls
    assert isinstance(call["target"], ExpectedGreedyAdvantage)
    lengths = rollouts[0]  # the step's greedy rollouts' lengths (validation follows) ...
    assert torch.equal(call["greedy"], lengths)
    mean = lengths.mean(dim=1, keepdim=True)  # ... in the expected-advantage form, no Leader Reward
    expected = expected_advantage(call["first_logp"], call["starts"], (lengths - mean) / mean)
    assert torch.allclose(call["loss"], expected)


def test_a_best_greedy_phase_trains_the_first_step_on_an_extra_greedy_rollout(tmp_path, monkeypatch):
    calls = spy_on_first_step_targets(monkeypatch)
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [
        Phase(6, 10, 1e-9),
        Phase(6, 10, 10.0, first_step_target="best_greedy", first_step_coef=0.5),
    ]
    Trainer(cfg).run()
    assert [c["target"] for c in calls] == [ExpectedAdvantage(), BestGreedy(), BestGreedy(), BestGreedy()]
    assert [c["greedy"] is not None for c in calls] == [False, True, True, True]
    again = TrainConfig.from_dict(cfg.to_dict()).phases[1]
    assert (again.first_step_target, again.first_step_coef) == ("best_greedy", 0.5)
    assert again.setting("first_step_coef", cfg) == 0.5 and again.setting("lr", cfg) == cfg.lr
    with pytest.raises(ValueError, match="first_step_target"):
        Phase(6, 10, 1.0, first_step_target="best-greedy")
    with pytest.raises(ValueError, match="first_step_target"):
        TrainConfig(first_step_target="greedy")


def test_onnx_matches_torch_log_probs(tmp_path):
    torch.manual_seed(0)
    policy = AttentionPolicy().eval()
    export_policy(policy, tmp_path)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert set(manifest["files"]) == {"encoder.onnx", "decoder.onnx", "policy.pt"}
    enc = ort.InferenceSession(str(tmp_path / "encoder.onnx"), providers=["CPUExecutionProvider"])
    dec = ort.InferenceSession(str(tmp_path / "decoder.onnx"), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    for n in (20, 100, 200):
        coords = rng.uniform(-1, 1, (2, n + 1, 2)).astype(np.float32)
        coords[:, 0] = 0.0
        range_norm = np.array([3.0, 8.0], np.float32)
        cache = enc.run(None, {"coords": coords, "range_norm": range_norm})
        last = rng.integers(0, n + 1, (2, 4))
        remaining = rng.uniform(0.5, 3.0, (2, 4)).astype(np.float32)
        mask = rng.uniform(size=(2, 4, n + 1)) < 0.6
        mask[..., 0] = True
        feed = dict(zip(manifest["decoder"]["inputs"][:5], cache))
        feed.update(range_norm=range_norm, last_node=last, remaining_range=remaining, mask=mask)
        onnx_lp = dec.run(None, feed)[0]
        with torch.no_grad():
            t_cache = policy.encoder(torch.tensor(coords), torch.tensor(range_norm))
            torch_lp = policy.decoder(
                *t_cache,
                torch.tensor(range_norm),
                torch.tensor(last),
                torch.tensor(remaining),
                torch.tensor(mask),
            ).numpy()
        finite = np.isfinite(torch_lp)
        assert (np.isfinite(onnx_lp) == finite).all()
        np.testing.assert_allclose(onnx_lp[finite], torch_lp[finite], atol=1e-4)
    reloaded, _ = load_policy(tmp_path / "policy.pt")
    assert all(
        torch.equal(a, b) for a, b in zip(reloaded.state_dict().values(), policy.state_dict().values())
    )


@pytest.mark.parametrize("baseline", ["pomo", "rollout"])
def test_ddp_two_cpu_processes(tmp_path, baseline):
    cfg = tiny_config(tmp_path / "ddp", baseline=baseline)
    (tmp_path / "cfg.json").write_text(json.dumps(cfg.to_dict()))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--nproc_per_node=2",
            f"--master_port={29571 if baseline == 'pomo' else 29572}",
            "-m",
            "model_export.train",
            "--config",
            str(tmp_path / "cfg.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (tmp_path / "ddp" / "last.pt").exists()


def test_shipped_checkpoint_is_resumable_and_matches_its_export():
    ckpt = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
    state = torch.load(ckpt / "trainer_state.pt", map_location="cpu", weights_only=False)
    assert state["step"] > 0 and state["elapsed_s"] > 0 and "optimizer" in state
    cfg = TrainConfig.from_dict(state["config"])
    assert cfg.baseline == "pomo" and cfg.lr == 1e-4
    trained, _ = load_policy(ckpt / "trainer_state.pt")
    exported, _ = load_policy(ckpt / "policy.pt")
    for a, b in zip(trained.state_dict().values(), exported.state_dict().values()):
        assert torch.equal(a, b)
    manifest = json.loads((ckpt / "manifest.json").read_text())
    assert manifest["validation"]["epoch"] == state["epoch"]
    for name, entry in manifest.get("training_files", {}).items():
        assert entry["sha256"] == sha256_file(ckpt / name), name


def test_cli_passes_train_flags_through(capsys):
    from service.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    assert "--resume" in capsys.readouterr().out


def test_minutes_flag_scales_the_phases_and_keeps_their_settings(tmp_path, captured_train_configs):
    import model_export.train as train_module

    seen = captured_train_configs
    cfg = tiny_config(tmp_path / "run")
    cfg.phases = [Phase(6, 10, 1.0, lr=3e-5, leader_coef=4.0), Phase(8, 12, 3.0)]
    (tmp_path / "c.json").write_text(json.dumps(cfg.to_dict()))
    assert train_module.main(["--config", str(tmp_path / "c.json"), "--minutes", "8"]) == 0
    assert seen[0].phases == [Phase(6, 10, 2.0, lr=3e-5, leader_coef=4.0), Phase(8, 12, 6.0)]


def test_rank_correlation_is_one_for_the_same_order_and_minus_one_for_the_reverse():
    from model_export.first_step import rank_correlation

    a = np.array([[1.0, 2.0, 3.0, 4.0], [4.0, 1.0, 3.0, 2.0]])
    b = np.array([[10.0, 20.0, 30.0, 40.0], [1.0, 4.0, 2.0, 3.0]])  # row 2: exactly reversed ranks
    assert rank_correlation(a, b) == pytest.approx([1.0, -1.0])
    # ranks (0, 1, 2, 3) against (1, 0, 2, 3): 1 - 6 * 2 / (4 * 15) = 0.8
    assert rank_correlation(a[:1], np.array([[2.0, 1.0, 3.0, 4.0]])) == pytest.approx([0.8])


def test_first_step_rank_counts_strictly_shorter_starts():
    from model_export.first_step import start_ranks

    lengths = np.array([[3.0, 1.0, 2.0, 1.0], [5.0, 4.0, 6.0, 7.0]])
    assert start_ranks(lengths, np.array([0, 2])).tolist() == [4, 3]
    assert start_ranks(lengths, np.array([3, 1])).tolist() == [1, 1]  # a tie with the best is rank 1


def test_first_step_greedy_is_the_rollout_from_the_chosen_start():
    from model_export.data import sample_instances
    from model_export.first_step import first_step_figures
    from model_export.rollout import PolicyRollout
    from model_export.train import _tensor

    torch.manual_seed(0)
    policy = AttentionPolicy(SMALL).eval()
    coords, r = _tensor(sample_instances(np.random.default_rng(3), 4, 9), "cpu")
    figures = first_step_figures(policy, coords, r)
    with torch.no_grad():
        greedy, *_ = PolicyRollout(policy)(coords, r, 1, greedy=True)
    assert np.allclose(figures["greedy"], greedy[:, 0].numpy(), rtol=1e-6)
    assert np.all(figures["best"] <= figures["greedy"] + 1e-9) and np.all(figures["best"] <= figures["mean"])
    assert np.all((figures["rank"] >= 1) & (figures["rank"] <= 9))
    assert np.all((figures["entropy"] >= 0) & (figures["entropy"] <= np.log(9) + 1e-6))


def test_the_rollout_baseline_takes_rollout_batch_instances_and_is_replaced_only_by_a_better_greedy(
    tmp_path, monkeypatch
):
    import model_export.train as train_module

    cfg = tiny_config(tmp_path / "run", baseline="rollout", rollout_batch=5)
    cfg.max_steps = 1
    trainer = Trainer(cfg)
    out = trainer.train_step(cfg.phases[0])
    assert out["batch"] == 5  # not rollout_budget // n
    with pytest.raises(ValueError, match="rollout_batch"):
        TrainConfig(rollout_batch=1)
    with pytest.raises(ValueError, match="baseline"):
        TrainConfig(baseline="greedy")

    gaps = iter([4.0, 6.0, 3.0])  # the policy's greedy gap at three epoch ends
    monkeypatch.setattr(
        train_module.Trainer,
        "validate",
        lambda self: {"greedy_gap_cw_pct": next(gaps), "multistart_gap_cw_pct": 0.0},
    )
    frozen = []
    for expected_gap in (4.0, 4.0, 3.0):  # replaced at 4 (from inf), kept at 6, replaced at 3
        with torch.no_grad():
            for p in trainer.policy.parameters():
                p.add_(0.01)
        trainer.end_epoch([], cfg.phases[0], tmp_path / "log.csv")
        assert trainer.baseline_greedy_gap == expected_gap
        frozen.append(next(trainer.baseline_policy.parameters()).detach().clone())
    live = next(trainer.policy.parameters()).detach()
    assert torch.equal(frozen[0], frozen[1]) and not torch.equal(frozen[1], live)
    assert torch.equal(frozen[2], live)
    resumed = Trainer(cfg, resume=str(tmp_path / "run" / "last.pt"))
    assert resumed.baseline_greedy_gap == 3.0
    assert torch.equal(next(resumed.baseline_policy.parameters()), live)


def test_the_rollout_batch_flag_reaches_the_config(tmp_path, captured_train_configs):
    import model_export.train as train_module

    cfg = tiny_config(tmp_path / "run")
    (tmp_path / "c.json").write_text(json.dumps(cfg.to_dict()))
    args = ["--config", str(tmp_path / "c.json"), "--baseline", "rollout", "--rollout-batch", "48"]
    assert train_module.main(args) == 0
    assert (captured_train_configs[0].baseline, captured_train_configs[0].rollout_batch) == ("rollout", 48)
