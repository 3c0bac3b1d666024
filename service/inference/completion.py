"""Salvage of truncated rollouts: the most advanced partial rollout, completed by nearest point.

When the deadline stops a strategy before any rollout is complete, `most_advanced_rows`
picks, per problem, the partial rollout with most points visited and `salvage` completes it
with `complete_nearest` (the nearest feasible point, else the base).
"""

from __future__ import annotations

import numpy as np

from service.core.state import DecodingState
from service.inference.contract import DecodingError
from service.inference.rollouts import NO_MOVE, Rollouts, Run

__all__ = ["complete_nearest", "count_moves", "most_advanced_rows", "salvage"]


def count_moves(mask: np.ndarray) -> np.ndarray:
    """Feasible moves per rollout; raises DecodingError when some rollout has none."""
    moves = np.count_nonzero(mask, axis=1)
    if not moves.all():
        raise DecodingError(NO_MOVE)
    return moves


def complete_nearest(state: DecodingState) -> list[np.ndarray]:
    """Finish rollouts greedily by distance: the nearest feasible point, else the base."""
    live = Rollouts(state)
    steps = []
    mask = np.empty(state.visited.shape, dtype=bool)
    while not live.finished_all():
        live.mask(out=mask)
        count_moves(mask)
        distance = np.where(mask, live.distances_from_current(), np.inf)
        distance[:, 0] = np.inf
        selected = distance.argmin(axis=1)
        selected[~np.isfinite(distance[live.rows, selected])] = 0
        live.update(selected)
        steps.append(selected)
    return steps


def most_advanced_rows(run: Run, groups: int) -> np.ndarray:
    """Per problem, the partial rollout with most points visited (shortest on ties)."""
    state = run.state
    key = state.n_visited * 1e12 - state.length / (state.length.max() + 1.0)
    best = np.full(groups, -1)
    best_key = np.full(groups, -np.inf)
    np.maximum.at(best_key, run.group_of_row, key)
    for g in range(groups):
        best[g] = np.flatnonzero((run.group_of_row == g) & (key == best_key[g]))[0]
    return best


def salvage(run: Run, rows: np.ndarray) -> np.ndarray:
    """Steps of the given rows, each completed by `complete_nearest`."""
    state = run.state.take(rows)
    head = run.steps_array()[rows]
    tail = complete_nearest(state)
    return np.concatenate([head, np.stack(tail, axis=1)], axis=1) if tail else head
