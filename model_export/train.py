"""REINFORCE training of the attention policy, CPU-friendly and resumable.

Every optimiser step draws a problem size from the current phase of the curriculum and
minimises the phase's `objective` (model_export/losses.py): "rl", the REINFORCE loss of
the baseline; "imitation", the cross-entropy of teacher-forced rollouts towards the
policy's own greedy route after the service's local search (model_export/imitation.py);
or "both", the REINFORCE loss and `imitation_coef` times the imitation loss. The
imitation term's `teacher` is `local_search` (fresh random instances, the policy's greedy
route improved by local search), `labels` (instances and PyVRP routes of the label set
in `label_dir`, under `label_symmetries` of the 8 symmetries; `imitation.LabelPool`) or
`dagger` (the policy's own greedy states relabelled by PyVRP from a start state, in
`dagger_workers` processes; model_export/dagger.py).

Two baselines for the REINFORCE loss:
- `pomo` (default): one rollout per forced first point (POMO), the shared mean of an
  instance's rollouts as baseline, each instance's best rollout's advantage multiplied
  by `leader_coef`; plus `first_step_coef` times the loss of the first move from the base
  under the phase's `first_step_target` (`expected`, `best_greedy`, `soft_greedy` or
  `expected_greedy`, model_export/losses.py).
- `rollout`: the paper's greedy-rollout baseline: one rollout sampled from the base per
  instance (`rollout_batch` instances a step), its advantage against the greedy rollout of a
  frozen copy, replaced at the end of an epoch when the trained policy's greedy gap to
  Clarke-Wright on the validation set is below the copy's (the paper's paired t-test
  becomes a plain comparison of means). It trains exactly the served greedy rollout.

Curriculum over the problem size; validation on a fixed seeded set after every epoch
with the gap to Clarke-Wright; CSV log, PNG curve, `last.pt` and `best.pt`.
Runs under torchrun (gloo on CPU, nccl on GPU).
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from model_export.dagger import DaggerLabeller
from model_export.data import InstanceBatch, sample_instances, service_instances, validation_set
from model_export.imitation import TEACHERS, LabelPool, TripTeacher, local_search_trips
from model_export.losses import FIRST_STEP_TARGETS, OBJECTIVES, PhaseLosses, pomo_advantage
from model_export.model import AttentionPolicy, PolicyConfig
from model_export.rollout import PolicyRollout

BASELINES = ("pomo", "rollout")
# The settings chosen by name, and their names (the keys of model_export/losses.py's registries).
CHOICES = {
    "first_step_target": tuple(FIRST_STEP_TARGETS),
    "objective": tuple(OBJECTIVES),
    "teacher": TEACHERS,
}


def check_choices(settings) -> None:
    """ValueError naming the setting when a Phase's or TrainConfig's choice is not a known one
    or its first-step temperature is not above 0."""
    for name, choices in CHOICES.items():
        value = getattr(settings, name)
        if value is not None and value not in choices:
            raise ValueError(f"{name} {value!r}: choose from {choices}")
    temperature = settings.first_step_temperature
    if temperature is not None and not temperature > 0:
        raise ValueError(f"first_step_temperature {temperature!r}: a fraction above 0")


@dataclass
class Phase:
    """A stretch of the curriculum: sizes drawn uniformly from [n_min, n_max] for `minutes`
    of optimiser time; `lr`, `leader_coef`, `first_step_target`, `first_step_coef`,
    `first_step_temperature`, `objective`, `imitation_coef` and `teacher` override the
    config's for this phase (None: the config's). With `lr_end` the learning rate follows a
    cosine from the phase's lr down to `lr_end` over its minutes."""

    n_min: int
    n_max: int
    minutes: float
    lr: float | None = None
    leader_coef: float | None = None
    first_step_target: str | None = None
    first_step_coef: float | None = None
    first_step_temperature: float | None = None
    objective: str | None = None
    imitation_coef: float | None = None
    lr_end: float | None = None
    teacher: str | None = None

    def __post_init__(self):
        check_choices(self)
        if self.lr_end is not None and not self.lr_end > 0:
            raise ValueError(f"lr_end {self.lr_end!r}: a learning rate above 0")
        if self.imitation_coef is not None and not self.imitation_coef >= 0:
            raise ValueError(f"imitation_coef {self.imitation_coef!r}: a weight of 0 or more")

    def setting(self, name: str, cfg: TrainConfig):
        """This phase's value of a training setting, or the config's where the phase sets none."""
        own = getattr(self, name)
        return getattr(cfg, name) if own is None else own

    def lr_at(self, minutes_in: float, cfg: TrainConfig) -> float:
        """The learning rate `minutes_in` minutes of optimiser time into this phase."""
        lr = self.setting("lr", cfg)
        if self.lr_end is None or self.minutes <= 0:
            return lr
        done = min(max(minutes_in / self.minutes, 0.0), 1.0)
        return self.lr_end + (lr - self.lr_end) * 0.5 * (1.0 + math.cos(math.pi * done))


@dataclass
class TrainConfig:
    """Every setting of a training run: the fields of a `--config` JSON file, stored in each
    checkpoint as `config`."""

    run_dir: str = "runs/policy"
    phases: list[Phase] = field(
        default_factory=lambda: [Phase(10, 30, 18), Phase(20, 60, 30), Phase(30, 120, 32), Phase(50, 200, 10)]
    )
    rollout_budget: int = 640  # B * R per batch (rollouts per optimiser step)
    max_rollouts: int = 100  # forced starts per instance (a random subset when n is larger)
    baseline: str = "pomo"  # or "rollout" (the module docstring)
    rollout_batch: int | None = None  # instances a step of the `rollout` baseline (None: as pomo's)
    first_step_coef: float = 1.0
    first_step_target: str = "expected"  # "best_greedy", "soft_greedy", "expected_greedy": losses.py
    first_step_temperature: float = 0.03  # of "soft_greedy", a fraction of the mean greedy length
    leader_coef: float = 1.0  # weight of each instance's best rollout's advantage (1: plain POMO)
    objective: str = "rl"  # "imitation" of local-search teachers, or "both" (model_export/losses.py)
    imitation_batch: int = 64  # instances per optimiser step of the imitation term
    imitation_coef: float = 1.0  # weight of the imitation term when the objective is "both"
    teacher: str = "local_search"  # of the imitation term, "labels" or "dagger" (module docstring)
    dagger_workers: int = 1  # processes relabelling the policy's states with PyVRP ("dagger")
    dagger_per_point_ms: float = 3.0  # PyVRP's time per free point of a residual problem
    dagger_floor_ms: float = 20.0  # and at least this
    label_dir: str = "data/labels/v1"  # the label set of the "labels" teacher (uav-route label)
    label_symmetries: int = 8  # of the 8 dihedral symmetries, how many label batches draw from
    lr: float = 1e-4
    grad_clip: float = 1.0
    seed: int = 1234
    threads: int = 2
    steps_per_epoch: int = 250
    val_seed: int = 20261213
    val_per_cell: int = 8
    val_sizes: tuple[int, ...] = (20, 50, 100)
    max_steps: int | None = None
    keep_epochs: bool = False  # also keep epoch<N>.pt after every epoch (for `uav-route average`)
    policy: PolicyConfig = field(default_factory=PolicyConfig)

    def __post_init__(self):
        check_choices(self)
        if self.baseline not in BASELINES:
            raise ValueError(f"baseline {self.baseline!r}: choose from {BASELINES}")
        if self.rollout_batch is not None and not self.rollout_batch >= 2:
            raise ValueError(f"rollout_batch {self.rollout_batch!r}: at least 2 instances a step")

    @classmethod
    def from_dict(cls, raw: dict) -> TrainConfig:
        raw = dict(raw)
        raw["phases"] = [Phase(**p) for p in raw.get("phases", [])] or cls().phases
        raw["policy"] = PolicyConfig(**raw.get("policy", {}))
        raw["val_sizes"] = tuple(raw.get("val_sizes", (20, 50, 100)))
        return cls(**raw)

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


def policy_of_state(state: dict) -> AttentionPolicy:
    """The policy (eval mode) of a trainer checkpoint's state dict (`Trainer.state_dict`)."""
    cfg = TrainConfig.from_dict(state["config"])
    policy = AttentionPolicy(cfg.policy)
    policy.load_state_dict(state["policy"])
    return policy.eval()


def _tensor(batch: InstanceBatch, device) -> tuple[torch.Tensor, torch.Tensor]:
    """A batch's coordinates (B, n+1, 2) and normalised trip ranges (B,) as float32 tensors."""
    return (
        torch.tensor(batch.coords, dtype=torch.float32, device=device),
        torch.tensor(batch.range_norm, dtype=torch.float32, device=device),
    )


def clarke_wright_length(batch: InstanceBatch) -> np.ndarray:
    """CW length of each instance in the normalised frame (via the numpy core)."""
    from service.solvers.clarke_wright import solve_clarke_wright

    out = []
    for instance, scale_m in service_instances(batch):
        xy = instance.coords_m[solve_clarke_wright(instance)]
        out.append(np.hypot(*(xy[1:] - xy[:-1]).T).sum() / scale_m)
    return np.array(out)


def reference_set(
    seed: int, per_cell: int, sizes, range_sides: float | None = None
) -> tuple[list[InstanceBatch], np.ndarray]:
    """Seeded validation batches and their Clarke-Wright lengths."""
    batches = validation_set(seed, per_cell, sizes, range_sides)
    return batches, np.concatenate([clarke_wright_length(b) for b in batches])


@torch.no_grad()
def evaluate_policy(rollout: PolicyRollout, batches: list[InstanceBatch], device) -> dict[str, np.ndarray]:
    """Greedy (one rollout from the base) and multistart (every first point) lengths."""
    rollout.eval()
    greedy, multistart = [], []
    for batch in batches:
        coords, r = _tensor(batch, device)
        n = coords.shape[1] - 1
        length, *_ = rollout(coords, r, 1, greedy=True)
        greedy.append(length[:, 0].cpu().numpy())
        starts = torch.arange(1, n + 1, device=device).repeat(len(coords), 1)
        length, *_ = rollout(coords, r, n, first_nodes=starts, greedy=True)
        multistart.append(length.min(dim=1).values.cpu().numpy())
    rollout.train()
    return {"greedy": np.concatenate(greedy), "multistart": np.concatenate(multistart)}


def validation_gaps(
    rollout: PolicyRollout, batches: list[InstanceBatch], cw_lengths: np.ndarray, sizes, device
) -> dict[str, float]:
    """Mean gap (%) to Clarke-Wright of the greedy and multistart rollouts, overall and per size."""
    lengths = evaluate_policy(rollout, batches, device)
    n_of = np.concatenate([np.full(len(b.coords), b.coords.shape[1] - 1) for b in batches])
    figures = {f"{k}_gap_cw_pct": float(np.mean(v / cw_lengths - 1.0) * 100.0) for k, v in lengths.items()}
    for kind, values in lengths.items():
        for n in sizes:
            pick = n_of == n
            figures[f"{kind}_gap_n{n}"] = float(np.mean(values[pick] / cw_lengths[pick] - 1.0) * 100.0)
    return figures


def validation_score(figures: dict[str, float]) -> float:
    """What `best.pt` minimises: the mean of the greedy and multistart gaps to Clarke-Wright."""
    return 0.5 * (figures["greedy_gap_cw_pct"] + figures["multistart_gap_cw_pct"])


class Trainer:
    """A training run of `cfg` (resumed from a checkpoint's state with `resume`): `run` trains
    to the end of the schedule, one process per rank under torchrun."""

    def __init__(self, cfg: TrainConfig, resume: str | None = None):
        self.cfg = cfg
        self.distributed = "WORLD_SIZE" in os.environ and int(os.environ["WORLD_SIZE"]) > 1
        if self.distributed:
            backend = "nccl" if torch.cuda.is_available() else "gloo"
            dist.init_process_group(backend)
            self.rank, self.world = dist.get_rank(), dist.get_world_size()
        else:
            self.rank, self.world = 0, 1
        if torch.cuda.is_available():
            self.device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        else:
            self.device = torch.device("cpu")
            torch.set_num_threads(max(1, cfg.threads // self.world))
        torch.manual_seed(cfg.seed + self.rank)
        self.rng = np.random.default_rng(cfg.seed + 1000 * self.rank)
        self.policy = AttentionPolicy(cfg.policy).to(self.device)
        self.rollout = PolicyRollout(self.policy)
        self.model: torch.nn.Module = self.rollout
        if self.distributed:
            self.model = torch.nn.parallel.DistributedDataParallel(self.rollout, find_unused_parameters=True)
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=cfg.lr)
        self.step = 0
        self.epoch = 0
        self.elapsed_s = 0.0
        self.best_score = float("inf")
        self.history: list[dict] = []
        self._phase_losses: list[tuple[Phase, PhaseLosses]] = []
        self.val_batches, self.val_cw = reference_set(cfg.val_seed, cfg.val_per_cell, cfg.val_sizes)
        self.labels: LabelPool | None = None  # loaded on the first step of a `labels` teacher
        self.dagger: DaggerLabeller | None = None  # started on the first step of a `dagger` teacher
        self.baseline_policy: AttentionPolicy | None = None
        self.baseline_greedy_gap = float("inf")  # the frozen copy's greedy gap (%) to Clarke-Wright
        self.run_dir = Path(cfg.run_dir)
        if resume:
            self.load(resume)
        if cfg.baseline == "rollout" and self.baseline_policy is None:
            self.baseline_policy = copy.deepcopy(self.policy).eval()
            if self.rank == 0 and resume:  # a trained copy: what the policy has to beat to replace it
                self.baseline_greedy_gap = self.validate()["greedy_gap_cw_pct"]

    # -- checkpoints ---------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "policy": self.policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "baseline_policy": self.baseline_policy.state_dict() if self.baseline_policy else None,
            "baseline_greedy_gap": self.baseline_greedy_gap,
            "step": self.step,
            "epoch": self.epoch,
            "elapsed_s": self.elapsed_s,
            "best_score": self.best_score,
            "history": self.history,
            "config": self.cfg.to_dict(),
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
        }

    def load(self, path: str) -> None:
        state = torch.load(path, map_location=self.device, weights_only=False)
        self.policy.load_state_dict(state["policy"])
        if "optimizer" in state:
            self.optimizer.load_state_dict(state["optimizer"])
            for group in self.optimizer.param_groups:
                group["lr"] = self.cfg.lr
        if state.get("baseline_policy") is not None:
            self.baseline_policy = copy.deepcopy(self.policy).eval()
            self.baseline_policy.load_state_dict(state["baseline_policy"])
            self.baseline_greedy_gap = state.get("baseline_greedy_gap", float("inf"))
        self.step = state.get("step", 0)
        self.epoch = state.get("epoch", 0)
        self.elapsed_s = state.get("elapsed_s", 0.0)
        self.best_score = state.get("best_score", float("inf"))
        self.history = state.get("history", [])
        if "rng" in state and self.rank == 0:
            self.rng.bit_generator.state = state["rng"]
        if "torch_rng" in state:
            torch.set_rng_state(state["torch_rng"])

    def save(self, name: str) -> None:
        if self.rank != 0:
            return
        self.run_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.run_dir / f".{name}.tmp"
        torch.save(self.state_dict(), tmp)
        tmp.replace(self.run_dir / name)

    # -- training ------------------------------------------------------------------
    def phase_now(self) -> Phase | None:
        """The phase the optimiser clock is in (None at the end)."""
        return self.phase_and_minutes_in()[0]

    def phase_and_minutes_in(self) -> tuple[Phase | None, float]:
        """The phase the optimiser clock is in and how many minutes into it (None at the end)."""
        minutes = self.elapsed_s / 60.0
        for phase in self.cfg.phases:
            if minutes < phase.minutes:
                return phase, minutes
            minutes -= phase.minutes
        return None, minutes

    def phase_losses(self, phase: Phase) -> PhaseLosses:
        """The loss objects of a phase (its objective and first-step target), built from its
        settings and the config's on the phase's first step."""
        for known, losses in self._phase_losses:
            if known is phase:
                return losses
        losses = PhaseLosses.of(lambda name: phase.setting(name, self.cfg))
        self._phase_losses.append((phase, losses))
        return losses

    def train_step(self, phase: Phase) -> dict:
        """One optimiser step of the phase's objective on instances of a size drawn from the
        phase's range: the size, summed loss, batch size and mean route length of the step."""
        n = int(self.rng.integers(phase.n_min, phase.n_max + 1))
        losses = self.phase_losses(phase)
        self.optimizer.zero_grad(set_to_none=True)
        term = losses.objective.backward(
            reinforce=lambda: self.reinforce_loss(losses, n),
            imitation=lambda: self.imitation_loss(n, phase.setting("teacher", self.cfg)),
        )
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.cfg.grad_clip)
        self.optimizer.step()
        return {"n": n, "loss": term.loss, "batch": term.batch, "cost": term.cost}

    def reinforce_loss(self, losses: PhaseLosses, n: int) -> tuple[torch.Tensor, int, float]:
        """REINFORCE loss of one batch of size n under the config's baseline, its batch size
        and mean rollout length."""
        cfg = self.cfg
        rollouts = min(n, cfg.max_rollouts)
        batch_size = max(2, cfg.rollout_budget // rollouts)
        if cfg.baseline == "rollout" and cfg.rollout_batch is not None:
            batch_size = cfg.rollout_batch
        coords, r = _tensor(sample_instances(self.rng, batch_size, n), self.device)
        if cfg.baseline == "pomo":
            loss, length = self.pomo_loss(losses, coords, r, rollouts)
        else:
            loss, length = self.rollout_baseline_loss(coords, r)
        return loss, batch_size, length.mean().item()

    def pomo_loss(
        self, losses: PhaseLosses, coords: torch.Tensor, r: torch.Tensor, rollouts: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The POMO loss from `rollouts` distinct forced first points per instance, plus the
        phase's first-step term; and the rollouts' lengths (B, R)."""
        batch_size, n = coords.shape[0], coords.shape[1] - 1
        starts = torch.stack(
            [torch.randperm(n, device=self.device)[:rollouts] + 1 for _ in range(batch_size)]
        )
        length, logp, first_logp, _ = self.model(coords, r, rollouts, first_nodes=starts)
        advantage = pomo_advantage(length, losses.leader_coef)
        loss = (advantage * logp).mean()
        greedy_length = None
        if losses.first_step.needs_greedy:  # greedy rollouts from the same starts
            with torch.no_grad():
                greedy_length, *_ = self.rollout(coords, r, rollouts, first_nodes=starts, greedy=True)
        first = losses.first_step.loss(first_logp, starts, advantage, greedy_length)
        return loss + losses.first_step_coef * first, length

    def rollout_baseline_loss(
        self, coords: torch.Tensor, r: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The loss of one rollout sampled from the base per instance against the frozen
        copy's greedy rollout; and the sampled rollouts' lengths (B, 1)."""
        length, logp, _, _ = self.model(coords, r, 1)
        with torch.no_grad():
            base_len, *_ = PolicyRollout(self.baseline_policy)(coords, r, 1, greedy=True)
        advantage = ((length - base_len) / base_len).detach()
        return (advantage * logp).mean(), length

    def imitation_loss(self, n: int, teacher: str = "local_search") -> tuple[torch.Tensor, int, float]:
        """Mean cross-entropy per decision of teacher-forced rollouts on `imitation_batch`
        instances of size n, the teacher being the policy's greedy route after local search;
        the batch size and the mean length of those greedy routes. With the `labels` teacher,
        `label_imitation_loss` instead."""
        if teacher == "labels":
            return self.label_imitation_loss()
        if teacher == "dagger":
            return self.dagger_imitation_loss(n)
        batch = sample_instances(self.rng, self.cfg.imitation_batch, n)
        coords, r = _tensor(batch, self.device)
        with torch.no_grad():
            greedy_length, _, _, actions = self.rollout(coords, r, 1, greedy=True, return_actions=True)
        teacher = TripTeacher(local_search_trips(batch, actions[:, 0].cpu().numpy()), n + 1, self.device)
        _, set_logp, _, _ = self.model(coords, r, 1, teacher=teacher)
        loss = -set_logp.sum() / teacher.decisions.sum().clamp_min(1.0)
        return loss, self.cfg.imitation_batch, greedy_length.mean().item()

    def label_pool(self) -> LabelPool:
        """The label set of the `labels` teacher, loaded on first use."""
        if self.labels is None:
            self.labels = LabelPool(self.cfg.label_dir, self.cfg.label_symmetries)
        return self.labels

    def label_imitation_loss(self) -> tuple[torch.Tensor, int, float]:
        """Mean cross-entropy per decision of teacher-forced rollouts towards the PyVRP trips
        of up to `imitation_batch` labelled instances of one size (`LabelPool.draw`); the
        batch size and the mean length of the teacher-forced rollouts."""
        batch, trips = self.label_pool().draw(self.rng, self.cfg.imitation_batch)
        coords, r = _tensor(batch, self.device)
        teacher = TripTeacher(trips, coords.shape[1], self.device)
        length, set_logp, _, _ = self.model(coords, r, 1, teacher=teacher)
        loss = -set_logp.sum() / teacher.decisions.sum().clamp_min(1.0)
        return loss, len(trips), length.mean().item()

    def dagger_imitation_loss(self, n: int) -> tuple[torch.Tensor, int, float]:
        """Mean cross-entropy per decision after the forced prefix of DAgger labels
        (model_export/dagger.py): `imitation_batch` fresh instances of size n are greedily
        rolled out and handed to the labeller, and the step trains on the oldest batch
        relabelled, keeping one batch in flight; the batch size and its mean greedy length."""
        if self.dagger is None:
            self.dagger = DaggerLabeller(
                self.cfg.dagger_workers, self.cfg.dagger_per_point_ms, self.cfg.dagger_floor_ms, self.cfg.seed
            )
        while len(self.dagger.in_flight) < 2:
            batch = sample_instances(self.rng, self.cfg.imitation_batch, n)
            coords, r = _tensor(batch, self.device)
            with torch.no_grad():
                greedy_length, _, _, actions = self.rollout(coords, r, 1, greedy=True, return_actions=True)
            self.dagger.submit(batch, actions[:, 0].cpu().numpy(), self.rng, greedy_length.mean().item())
        batch, labels, greedy_mean = self.dagger.take()
        coords, r = _tensor(batch, self.device)
        teacher = TripTeacher.after_prefix(labels, coords.shape[1], self.device)
        _, set_logp, _, _ = self.model(coords, r, 1, teacher=teacher)
        loss = -set_logp.sum() / teacher.decisions.sum().clamp_min(1.0)
        return loss, len(labels), greedy_mean

    def validate(self) -> dict:
        """The policy's validation figures (`validation_gaps`) on the run's fixed set."""
        return validation_gaps(self.rollout, self.val_batches, self.val_cw, self.cfg.val_sizes, self.device)

    def at_max_steps(self) -> bool:
        return self.cfg.max_steps is not None and self.step >= self.cfg.max_steps

    def run(self) -> None:
        """Train until the last phase's minutes (or `max_steps`) are spent, setting each step's
        learning rate from its phase and ending an epoch every `steps_per_epoch` steps and at
        the end."""
        cfg = self.cfg
        bar = self.progress_bar()
        log_path = self.run_dir / "log.csv"
        self.run_dir.mkdir(parents=True, exist_ok=True)
        window: list[dict] = []
        while True:
            phase, minutes_in = self.phase_and_minutes_in()
            if phase is None or self.at_max_steps():
                break
            lr = phase.lr_at(minutes_in, cfg)
            for group in self.optimizer.param_groups:
                group["lr"] = lr
            window.append(self.timed_step(phase))
            if bar:
                bar.update(int(self.elapsed_s) - bar.n)
                bar.set_postfix(n=window[-1]["n"], cost=f"{window[-1]['cost']:.3f}")
            if self.step % cfg.steps_per_epoch == 0 or self.phase_now() is None or self.at_max_steps():
                self.end_epoch(window, phase, log_path)
                window = []
        if bar:
            bar.close()
        if self.dagger is not None:
            self.dagger.close()
        if self.distributed:
            dist.destroy_process_group()

    def progress_bar(self):
        """A tqdm bar over the optimiser seconds of all phases (rank 0; None without tqdm)."""
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover
            return None
        total_s = sum(p.minutes for p in self.cfg.phases) * 60.0
        return tqdm(total=int(total_s), initial=int(self.elapsed_s), unit="s", disable=self.rank != 0)

    def timed_step(self, phase: Phase) -> dict:
        """`train_step`, its time (the slowest rank's) added to the optimiser clock."""
        start = time.perf_counter()
        out = self.train_step(phase)
        took = time.perf_counter() - start
        if self.distributed:
            took_t = torch.tensor([took], dtype=torch.float64)
            dist.all_reduce(took_t, op=dist.ReduceOp.MAX)
            took = float(took_t)
        self.elapsed_s += took
        self.step += 1
        return out

    def end_epoch(self, window: list[dict], phase: Phase, log_path: Path) -> None:
        """Rank 0 validates, logs the epoch's row, replaces the frozen rollout baseline when
        beaten and writes the checkpoints and curve; every rank then follows its decision."""
        self.epoch += 1
        replaced = False
        if self.labels is not None:  # the label job may have written shards since
            self.labels.refresh()
        if self.rank == 0:
            figures = self.validate()
            row = self.epoch_row(window, phase, figures)
            self.history.append(row)
            append_csv(log_path, row)
            if self.baseline_policy is not None and figures["greedy_gap_cw_pct"] < self.baseline_greedy_gap:
                self.baseline_policy.load_state_dict(self.policy.state_dict())
                self.baseline_greedy_gap = figures["greedy_gap_cw_pct"]
                replaced = True
            self.save_epoch(validation_score(figures))
            plot_curve(self.history, self.run_dir / "curve.png")
            print(json.dumps(row), flush=True)
        if self.distributed and self.baseline_policy is not None:
            self.follow_baseline_decision(replaced)
        if self.distributed:
            dist.barrier()

    def epoch_row(self, window: list[dict], phase: Phase, figures: dict[str, float]) -> dict:
        """The history and log row of the epoch just ended: its clock, phase, mean training
        loss and route length over its steps (`window`), and its validation figures."""
        return {
            "epoch": self.epoch,
            "step": self.step,
            "elapsed_min": round(self.elapsed_s / 60.0, 2),
            "phase_n": f"{phase.n_min}-{phase.n_max}",
            "train_loss": float(np.mean([w["loss"] for w in window])) if window else float("nan"),
            "train_cost": float(np.mean([w["cost"] for w in window])) if window else float("nan"),
            **{k: round(v, 3) for k, v in figures.items()},
            **({"labels": len(self.labels)} if self.labels is not None else {}),
        }

    def save_epoch(self, score: float) -> None:
        """`best.pt` when the validation score is the lowest yet, `last.pt`, and `epoch<N>.pt`
        with `keep_epochs`."""
        if score < self.best_score:
            self.best_score = score
            self.save("best.pt")
        self.save("last.pt")
        if self.cfg.keep_epochs:
            self.save(f"epoch{self.epoch}.pt")

    def follow_baseline_decision(self, replaced: bool) -> None:
        """Under torchrun: rank 0 validates; every other rank replaces its frozen copy when
        rank 0 did (the policies are in sync), with rank 0's greedy gap."""
        decision = torch.tensor(
            [float(replaced), self.baseline_greedy_gap], dtype=torch.float64, device=self.device
        )
        dist.broadcast(decision, 0)
        if self.rank != 0 and decision[0].item():
            self.baseline_policy.load_state_dict(self.policy.state_dict())
            self.baseline_greedy_gap = decision[1].item()


def append_csv(path: Path, row: dict) -> None:
    """Append a row to a CSV file, with a header row first when the file is new."""
    write_header = not path.exists()
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(row))
        if write_header:
            writer.writeheader()
        writer.writerow(row)


def plot_curve(history: list[dict], path: Path) -> None:
    """The validation gaps of a run's history against optimiser minutes, as a PNG (none
    without matplotlib)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover
        return
    minutes = [h["elapsed_min"] for h in history]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(minutes, [h["greedy_gap_cw_pct"] for h in history], label="greedy")
    ax.plot(minutes, [h["multistart_gap_cw_pct"] for h in history], label="multistart (no augmentation)")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set_xlabel("training time (min, 2 CPU threads)")
    ax.set_ylabel("validation gap to Clarke-Wright (%)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="uav-route train", description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="JSON file with TrainConfig fields")
    parser.add_argument("--run-dir")
    parser.add_argument("--resume", help="checkpoint (.pt) to resume from")
    parser.add_argument("--baseline", choices=BASELINES)
    parser.add_argument("--rollout-batch", type=int, help="instances per step of the rollout baseline")
    parser.add_argument("--minutes", type=float, help="scale every phase so the total is this long")
    parser.add_argument("--max-steps", type=int)
    parser.add_argument("--steps-per-epoch", type=int)
    parser.add_argument("--lr", type=float)
    parser.add_argument("--leader-coef", type=float, help="advantage factor of each instance's best rollout")
    parser.add_argument("--first-step-target", choices=CHOICES["first_step_target"])
    parser.add_argument("--first-step-coef", type=float)
    parser.add_argument("--first-step-temperature", type=float, help="of soft_greedy, a fraction of the mean")
    parser.add_argument(
        "--objective", choices=CHOICES["objective"], help="rl, imitation of local search, or both"
    )
    parser.add_argument("--imitation-batch", type=int, help="instances per step of the imitation term")
    parser.add_argument(
        "--teacher", choices=TEACHERS, help="of the imitation term: local search, labels or dagger"
    )
    parser.add_argument("--label-dir", help="label set of the labels teacher (uav-route label)")
    parser.add_argument("--threads", type=int)
    parser.add_argument("--keep-epochs", action="store_true", help="keep a checkpoint of every epoch")
    args = parser.parse_args(argv)
    cfg = TrainConfig()
    if args.config:
        cfg = TrainConfig.from_dict(json.loads(Path(args.config).read_text()))
    for name in (
        "run_dir",
        "baseline",
        "rollout_batch",
        "max_steps",
        "steps_per_epoch",
        "lr",
        "leader_coef",
        "first_step_target",
        "first_step_coef",
        "first_step_temperature",
        "objective",
        "imitation_batch",
        "teacher",
        "label_dir",
        "threads",
    ):
        if getattr(args, name) is not None:
            setattr(cfg, name, getattr(args, name))
    if args.keep_epochs:
        cfg.keep_epochs = True
    if args.minutes is not None:
        total = sum(p.minutes for p in cfg.phases)
        cfg.phases = [replace(p, minutes=p.minutes * args.minutes / total) for p in cfg.phases]
    Trainer(cfg, resume=args.resume).run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
