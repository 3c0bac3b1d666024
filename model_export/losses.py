"""The trainer's loss objects: first-step targets and objectives, chosen by name.

A first-step target (`FirstStepTarget`) is the loss of the policy's first move from the
base under the POMO baseline: every rollout of an instance is forced to start at one of
its points, so the rollouts give the cost of every first move, and the first-step
distribution is trained on them. This trains the single greedy rollout from the base,
which plain multi-start training never does.

An objective (`Objective`) says which loss terms an optimiser step backpropagates, and
with which weights: REINFORCE, imitation of local-search teachers
(model_export/imitation.py), or both.

`FIRST_STEP_TARGETS` and `OBJECTIVES` map the names used by the training config and the
CLI (`first_step_target`, `objective`) to a factory that builds the object from the
phase's settings; adding a target or an objective is one class and one entry there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import torch

# A phase's value of a training setting, by name (`Phase.setting` with the config bound).
Setting = Callable[[str], Any]


def pomo_advantage(length: torch.Tensor, leader_coef: float = 1.0) -> torch.Tensor:
    """Advantage (L - mean) / mean of each rollout against its instance's mean (B, R);
    the shortest rollout's (the leader's) is multiplied by `leader_coef` (Leader Reward,
    Wang et al. 2024: what is served is the best of several rollouts, not their mean)."""
    mean = length.mean(dim=1, keepdim=True)
    advantage = (length - mean) / mean
    if leader_coef != 1.0:
        leader = length.argmin(dim=1, keepdim=True)
        advantage = advantage.scatter(1, leader, advantage.gather(1, leader) * leader_coef)
    return advantage.detach()


def expected_advantage(
    first_logp: torch.Tensor, starts: torch.Tensor, advantage: torch.Tensor
) -> torch.Tensor:
    """The expected advantage sum_a p(a) A_a of the first move, p renormalised over the
    forced `starts` (B, R); `first_logp` (B, N+1) are the log-probs over all nodes."""
    p_first = first_logp.gather(1, starts).exp()
    p_first = p_first / p_first.sum(dim=1, keepdim=True).clamp_min(1e-12)
    return (p_first * advantage).sum(dim=1).mean()


# -- first-step targets -----------------------------------------------------------


class FirstStepTarget(Protocol):
    """The loss of the first move from the base, given its log-probs over all nodes
    `first_logp` (B, N+1), the forced `starts` (B, R) of the POMO rollouts, their
    advantage (B, R) and, where `needs_greedy`, the lengths (B, R) of greedy rollouts from
    the same starts (an extra rollout without gradients; None otherwise)."""

    needs_greedy: ClassVar[bool]

    def loss(
        self,
        first_logp: torch.Tensor,
        starts: torch.Tensor,
        advantage: torch.Tensor,
        greedy_length: torch.Tensor | None,
    ) -> torch.Tensor: ...


@dataclass(frozen=True)
class ExpectedAdvantage:
    """`expected`: the expected advantage of the sampled rollouts, sum_a p(a) A_a."""

    needs_greedy: ClassVar[bool] = False

    def loss(self, first_logp, starts, advantage, greedy_length=None) -> torch.Tensor:
        return expected_advantage(first_logp, starts, advantage)


@dataclass(frozen=True)
class ExpectedGreedyAdvantage:
    """`expected_greedy`: the expected advantage taken from the greedy lengths,
    sum_a p(a) (G_a - mean G) / mean G (no Leader Reward): the exact expected length of
    the served greedy route over the first-step distribution, the rest of the route held
    fixed."""

    needs_greedy: ClassVar[bool] = True

    def loss(self, first_logp, starts, advantage, greedy_length) -> torch.Tensor:
        return expected_advantage(first_logp, starts, pomo_advantage(greedy_length))


@dataclass(frozen=True)
class BestGreedy:
    """`best_greedy`: the cross-entropy -log p(a*) of the start a* whose greedy rollout is
    shortest, the very rollout the served greedy decoding would then make."""

    needs_greedy: ClassVar[bool] = True

    def loss(self, first_logp, starts, advantage, greedy_length) -> torch.Tensor:
        best = starts.gather(1, greedy_length.argmin(dim=1, keepdim=True))
        return -first_logp.gather(1, best).mean()


@dataclass(frozen=True)
class SoftGreedy:
    """`soft_greedy`: the cross-entropy towards the soft target
    q_a = softmax_a(-(G_a - min G) / (T mean G)) over the starts, G the greedy lengths and
    T the `temperature` (`first_step_temperature`). Greedy lengths, because they are what
    the served greedy decoding flies and a sampled rollout ranks the starts little better
    than chance from n = 50 up (`python -m model_export.first_step --sampled`); soft, so
    that near-ties share the target instead of one of them being singled out."""

    temperature: float
    needs_greedy: ClassVar[bool] = True

    def loss(self, first_logp, starts, advantage, greedy_length) -> torch.Tensor:
        spread = greedy_length - greedy_length.min(dim=1, keepdim=True).values
        scale = self.temperature * greedy_length.mean(dim=1, keepdim=True)
        q = torch.softmax(-spread / scale, dim=1)
        return -(q * first_logp.gather(1, starts)).sum(dim=1).mean()


FIRST_STEP_TARGETS: dict[str, Callable[[Setting], FirstStepTarget]] = {
    "expected": lambda setting: ExpectedAdvantage(),
    "best_greedy": lambda setting: BestGreedy(),
    "soft_greedy": lambda setting: SoftGreedy(setting("first_step_temperature")),
    "expected_greedy": lambda setting: ExpectedGreedyAdvantage(),
}


def first_step_target(name: str, setting: Setting) -> FirstStepTarget:
    """The first-step target called `name`, built from the phase's settings."""
    return FIRST_STEP_TARGETS[name](setting)


# -- objectives -------------------------------------------------------------------


@dataclass(frozen=True)
class Term:
    """A backpropagated loss term: its value, the instances it was computed on and
    their mean route length."""

    loss: float
    batch: int
    cost: float


# Computes a loss term on fresh instances: (loss, batch size, mean route length).
TermFn = Callable[[], tuple[torch.Tensor, int, float]]


def backpropagate(term: TermFn, weight: float = 1.0) -> Term:
    """Compute a loss term, backpropagate `weight` times it, and free its graph."""
    loss, batch, cost = term()
    loss = loss * weight
    loss.backward()
    return Term(loss.item(), batch, cost)


class Objective(Protocol):
    """What one optimiser step minimises: `backward` computes and backpropagates its
    terms one at a time, in order (each graph is freed before the next term draws its
    instances), and returns their summed loss with the first term's batch size and mean
    route length."""

    def backward(self, reinforce: TermFn, imitation: TermFn) -> Term: ...


@dataclass(frozen=True)
class Reinforce:
    """`rl`: the REINFORCE loss of the configured baseline alone."""

    def backward(self, reinforce: TermFn, imitation: TermFn) -> Term:
        return backpropagate(reinforce)


@dataclass(frozen=True)
class Imitation:
    """`imitation`: the cross-entropy to local-search teachers alone."""

    def backward(self, reinforce: TermFn, imitation: TermFn) -> Term:
        return backpropagate(imitation)


@dataclass(frozen=True)
class ReinforceAndImitation:
    """`both`: the REINFORCE loss, then `imitation_coef` times the imitation loss (on
    instances drawn after the REINFORCE term's)."""

    imitation_coef: float

    def backward(self, reinforce: TermFn, imitation: TermFn) -> Term:
        rl = backpropagate(reinforce)
        imitated = backpropagate(imitation, self.imitation_coef)
        return Term(rl.loss + imitated.loss, rl.batch, rl.cost)


OBJECTIVES: dict[str, Callable[[Setting], Objective]] = {
    "rl": lambda setting: Reinforce(),
    "imitation": lambda setting: Imitation(),
    "both": lambda setting: ReinforceAndImitation(setting("imitation_coef")),
}


def objective(name: str, setting: Setting) -> Objective:
    """The objective called `name`, built from the phase's settings."""
    return OBJECTIVES[name](setting)


# -- a phase's losses -------------------------------------------------------------


@dataclass(frozen=True)
class PhaseLosses:
    """What a phase's optimiser steps minimise, built once from its settings."""

    objective: Objective
    first_step: FirstStepTarget  # under the `pomo` baseline
    first_step_coef: float
    leader_coef: float

    @classmethod
    def of(cls, setting: Setting) -> PhaseLosses:
        return cls(
            objective=objective(setting("objective"), setting),
            first_step=first_step_target(setting("first_step_target"), setting),
            first_step_coef=setting("first_step_coef"),
            leader_coef=setting("leader_coef"),
        )
