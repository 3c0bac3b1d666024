"""The decoding strategies over the ONNX policy: greedy, sampling, beam search, multistart.

Each implements `DecodingStrategy.decode(context, deadline)`: it steps rollouts with the
engine of `service.inference.rollouts`, scores the complete ones by mission time after the
best trip order (`service.inference.scoring`) and returns the best per problem. When the
deadline leaves no complete rollout for a problem, its most advanced partial one is finished
with the nearest feasible point (`truncated: True`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.state import DecodingState
from service.inference.completion import most_advanced_rows, salvage
from service.inference.contract import NO_DEADLINE, DecodeContext, Decoded, DecodingError, DecodingStrategy
from service.inference.rollouts import (
    Clock,
    Rollouts,
    Run,
    first_moves,
    greedy_choice,
    initial_state,
    run_rollouts,
    sampling_choice,
)
from service.inference.scoring import Best

__all__ = [
    "SAMPLING_CHUNK_CELLS",
    "BeamSearch",
    "Greedy",
    "Multistart",
    "Sampling",
    "backtrack",
    "strategy_for",
]

# rollouts x nodes per decoder call when sampling (bounds memory and a single step's time)
SAMPLING_CHUNK_CELLS = 1280 * 201


def _finish(
    context: DecodeContext, best: Best, run: Run | None, name: str, width: int, truncated: bool
) -> Decoded:
    batch = context.batch
    if not best.complete:
        if run is None:
            raise DecodingError(f"{name} produced no rollout before the deadline")
        rows = most_advanced_rows(run, batch.groups)
        best.offer(batch, run.group_of_row[rows], salvage(run, rows))
        truncated = True
    known = float(best.cost[0]) if batch.groups == 1 else None  # the ordered mission time already
    return Decoded.build(batch.instance, best.trips(batch), name, width, best.rollouts, truncated, known)


@dataclass(frozen=True)
class Greedy:
    """One rollout per problem from the base, the most likely node at every step."""

    name: str = "greedy"

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded:
        groups = context.batch.groups
        run, done = run_rollouts(context, context.cache(1), np.arange(groups), 1, greedy_choice, deadline)
        best = Best(groups)
        if done:
            best.offer(context.batch, run.group_of_row, run.steps_array())
        return _finish(context, best, run, self.name, 1, not done)


@dataclass(frozen=True)
class Sampling:
    """`samples` rollouts per problem drawn from the policy (seeded), the best by mission time."""

    samples: int = 1280
    seed: int = 0
    name: str = "sample"

    def __post_init__(self):
        if self.samples < 1:
            raise ValueError(f"samples must be >= 1, got {self.samples}")

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded:
        batch = context.batch
        groups = batch.groups
        rng = np.random.default_rng(self.seed)
        choose = sampling_choice(rng)
        chunk = max(1, min(self.samples, SAMPLING_CHUNK_CELLS // (groups * batch.n_nodes)))
        best = Best(groups)
        run, left, truncated = None, self.samples, False
        while left > 0:
            size = min(chunk, left)
            run, done = run_rollouts(context, context.cache(1), np.arange(groups), size, choose, deadline)
            if not done:
                truncated = True
                break
            best.offer(batch, run.group_of_row, run.steps_array())
            left -= size
        return _finish(context, best, None if best.complete else run, self.name, self.samples, truncated)


@dataclass(frozen=True)
class Multistart:
    """One greedy rollout per first point (POMO), over the 8 symmetric transforms unless not `augment`.

    The transforms are isometries of the base-centred map, so every rollout's state and mask
    use the untransformed coordinates; only the encoder sees the transformed ones.
    """

    augment: bool = True
    name: str = "multistart"

    @property
    def transforms(self) -> int:
        return 8 if self.augment else 1

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded:
        batch = context.batch
        groups, nodes, transforms = batch.groups, batch.n_nodes, self.transforms
        points = nodes - 1
        cache_group = np.repeat(np.arange(groups), transforms)
        group_of_row = np.repeat(cache_group, points)
        first = np.tile(np.arange(1, nodes), groups * transforms)
        first[batch.padding[group_of_row, first]] = 1  # a dummy start becomes a duplicate of point 1
        cache = context.cache(transforms)
        run, done = run_rollouts(context, cache, cache_group, points, greedy_choice, deadline, first)
        best = Best(groups)
        if done:
            best.offer(batch, run.group_of_row, run.steps_array())
        return _finish(context, best, run, self.name, points * transforms, not done)


@dataclass(frozen=True)
class BeamSearch:
    """Width-W beam over partial-route log-probabilities; the best complete beam by mission time.

    Finished beams stay in the beam (their only move, the base, has log-prob 0). With one
    parent the ranking is by the step's log-probs alone, so width 1 is exactly greedy.
    """

    beam_width: int = 64
    name: str = "beam"

    def __post_init__(self):
        if self.beam_width < 1:
            raise ValueError(f"beam_width must be >= 1, got {self.beam_width}")

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded:
        beam = _Beam(context, self.beam_width)
        clock = Clock(deadline)
        done = True
        while not beam.finished():
            if not clock.may_step():
                done = False
                break
            beam.step()
        best, run = beam.result()
        return _finish(context, best, run, self.name, self.beam_width, not done)


class _Beam:
    """A beam search between steps: G problems x `beams` partial routes (rows g * beams + b of
    the in-place `Rollouts`), their log-probability scores (G, beams), and per step the parent
    row and node of every beam (for `backtrack`). Masks go straight into the decoder's input."""

    def __init__(self, context: DecodeContext, width: int):
        self.context, self.batch, self.width = context, context.batch, width
        self.groups = self.batch.groups
        self.cache = context.cache(1)
        self.beams = 1
        self.group_of_row = np.arange(self.groups)
        self.live = Rollouts(initial_state(self.batch, self.group_of_row))
        self.parents: list[np.ndarray] = []  # per step: the row each beam came from
        self.nodes: list[np.ndarray] = []
        self.score = np.zeros((self.groups, 1))
        self.stepper = context.policy.stepper(self.cache, self.beams)

    @property
    def state(self) -> DecodingState:
        return self.live.state

    def finished(self) -> bool:
        return self.live.finished_all()

    def step(self) -> None:
        live, stepper = self.live, self.stepper
        rows, nodes = len(live.rows), self.batch.n_nodes
        mask = stepper.mask.reshape(rows, nodes)
        live.mask(out=mask)
        only, first = first_moves(mask, live.offsets)
        if only:  # one move per beam: scores unchanged
            live.update(first)
            self.parents.append(np.arange(rows))
            self.nodes.append(first)
            return
        inv_scale = 1.0 / self.batch.scale_m[self.group_of_row]
        np.copyto(stepper.last_node.reshape(rows), live.current)
        np.multiply(live.remaining, inv_scale, out=stepper.remaining.reshape(rows), casting="same_kind")
        parent, node = self._rank(stepper.run())
        chosen = (parent + np.arange(self.groups)[:, None] * self.beams).ravel()
        live.take(chosen)
        live.update(node.ravel())
        self.parents.append(chosen)
        self.nodes.append(node.ravel())
        width = node.shape[1]
        if width != self.beams:
            self.group_of_row = np.repeat(np.arange(self.groups), width)
            self.beams = width
            self.stepper = self.context.policy.stepper(self.cache, width)

    def _rank(self, log_probs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The surviving (parent, node) pairs (G, width) by score; updates `score`."""
        groups, nodes = self.groups, self.batch.n_nodes
        g = np.arange(groups)[:, None]
        flat_logp = log_probs.reshape(groups, self.beams * nodes)
        # with one parent the step's log-probs alone rank the moves (width 1 == greedy)
        flat = flat_logp if self.beams == 1 else (self.score[:, :, None] + log_probs).reshape(groups, -1)
        width = int(min(self.width, np.isfinite(flat).sum(axis=1).max()))
        if width == 1:
            pick = flat.argmax(axis=1)[:, None]
        else:
            pick = np.argpartition(-flat, width - 1, axis=1)[:, :width]
        ranked = flat[g, pick]
        dead = ~np.isfinite(ranked)
        if dead.any():  # fewer feasible moves than beams in some problem: copy its best move
            top = pick[g, np.argmax(ranked, axis=1)[:, None]]
            pick = np.where(dead, top, pick)
        parent, node = np.divmod(pick, nodes)
        step_logp = flat_logp[g, pick].astype(np.float64)
        self.score = np.where(dead, -np.inf, self.score[g, parent] + step_logp)
        return parent, node

    def result(self) -> tuple[Best, Run | None]:
        """The best finished beam per problem; where none finished, the best-scored one salvaged."""
        batch, groups = self.batch, self.groups
        state = self.state
        best = Best(groups)
        finished = np.flatnonzero(state.finished)
        if len(finished):
            best.offer(batch, self.group_of_row[finished], backtrack(self.parents, self.nodes, finished))
        run = None
        if not best.complete:
            rows = np.argmax(self.score, axis=1) + np.arange(groups) * self.beams
            all_rows = np.arange(state.batch_size)
            run = Run(state, list(backtrack(self.parents, self.nodes, all_rows).T), self.group_of_row)
            best.offer(batch, self.group_of_row[rows], salvage(run, rows))
        return best, run


def backtrack(parents: list[np.ndarray], nodes: list[np.ndarray], rows: np.ndarray) -> np.ndarray:
    """The chosen nodes (len(rows), T) of the final beams `rows`, followed back through their parents."""
    out = np.zeros((len(rows), len(nodes)), dtype=np.int64)
    rows = np.asarray(rows, dtype=np.int64)
    for t in range(len(nodes) - 1, -1, -1):
        out[:, t] = nodes[t][rows]
        rows = parents[t][rows]
    return out


def strategy_for(
    name: str, samples: int | None = None, beam_width: int | None = None, augment: bool = True, seed: int = 0
) -> DecodingStrategy:
    """The named strategy with its options (API.md names: greedy, sample, beam, multistart)."""
    if name == "greedy":
        return Greedy()
    if name == "sample":
        return Sampling(samples=samples or 1280, seed=seed)
    if name == "beam":
        return BeamSearch(beam_width=beam_width or 64)
    if name == "multistart":
        return Multistart(augment=augment)
    raise ValueError(f"unknown decoding strategy {name!r}; choose greedy, sample, beam or multistart")
