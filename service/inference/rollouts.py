"""The rollout engine: batches of rollouts stepped through the ONNX decoder until they finish.

`run_rollouts` steps `rollouts` rollouts per encoder row with one decoder call per step
(none when every rollout has a single feasible move), writing each step's mask straight
into the decoder's bound input; `single_greedy` is its latency-critical special case (one
greedy rollout on Python scalars). Both apply the rules of `service.core.state`
(`feasible_mask`, `advance`, `advance_one`). `Clock` stops a loop before a step that would
cross the deadline. The choice functions live in `service.inference.choices` (re-exported
here); `service.inference.completion` salvages partial rollouts with the nearest feasible point.

Per step (docs/decoding-profile.md): a mask gathers each rollout's row of the batch's
precomputed reach matrix into a reused buffer, `first_moves` tells forced steps without
counting every row, a move reads its step from the flat distance matrix, and sampling sums
its cdf down the columns when the rollouts outnumber the nodes; every one the same
arithmetic as the plain formulation (tests/test_decoding_fast_paths.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from service.cancellation import cancelled
from service.core.state import DecodingState, advance, advance_one, feasible_mask, home_cost, reach
from service.inference.choices import column_cdf, greedy_choice, sampling_choice
from service.inference.contract import DecodeContext, DecodingError
from service.inference.onnx_policy import EncoderCache
from service.inference.problems import RoutingBatch

__all__ = [
    "Clock",
    "Rollouts",
    "Run",
    "first_moves",
    "forced",
    "greedy_choice",
    "initial_state",
    "column_cdf",
    "run_rollouts",
    "sampling_choice",
    "single_greedy",
]

NO_MOVE = "a rollout has no feasible move (a point is at the very edge of the range)"


def initial_state(batch: RoutingBatch, group_of_row: np.ndarray) -> DecodingState:
    """Every rollout (row g of `group_of_row`: a problem of the batch) at the base with a full
    range, dummy nodes already visited; distances and reaches from the batch's precomputed
    matrices, task hovers from the batch (none without hover times)."""
    group_of_row = np.asarray(group_of_row, dtype=np.int64)
    rows = len(group_of_row)
    depot = batch.distance_m[:, 0, :]
    hover = batch.hover_m
    if hover is not None and batch.groups > 1:
        hover = hover[group_of_row]
    max_trip = np.full(rows, batch.max_trip_m)
    visited = batch.padding[group_of_row].copy()
    return DecodingState(
        coords=batch.coords_m,
        depot_distance=depot if batch.groups == 1 else depot[group_of_row],
        max_trip=max_trip,
        current=np.zeros(rows, dtype=np.int64),
        remaining=max_trip.copy(),
        visited=visited,
        n_visited=visited.sum(axis=1).astype(np.int64),
        length=np.zeros(rows),
        distance=batch.distance_m,
        group=group_of_row,
        hover_m=hover,
        reach_m=batch.reach_m,
    )


def forced(mask: np.ndarray) -> bool:
    """True when every rollout has exactly one feasible move; raises when some has none."""
    return first_moves(mask)[0]


def first_moves(mask: np.ndarray, offsets: np.ndarray | None = None) -> tuple[bool, np.ndarray]:
    """(`forced(mask)`, each rollout's first feasible node): the latter is every move when forced.

    Without counting every row: a row with no move has False at its first index; the moves
    are forced when, with each row's first feasible node cleared, nothing is left (the mask is
    restored before returning). `offsets` = arange(B) * (N+1), if the caller keeps it.
    """
    first = mask.argmax(axis=1)
    flat = mask.reshape(-1)  # a view for the C-contiguous masks of the engine
    at = (np.arange(len(mask)) * mask.shape[1] if offsets is None else offsets) + first
    if not flat[at].all():
        raise DecodingError(NO_MOVE)
    flat[at] = False
    others = flat.any()
    flat[at] = True
    return not others, first


class Rollouts:
    """The per-step hot path: DecodingState's rules on arrays updated in place.

    Keeps `unvisited` (column 0 unused: the base's mask entry is always set explicitly) and
    writes masks into a caller's buffer (the decoder's bound input). With the state's `reach_m`
    a mask gathers one precomputed row per rollout, and a move reads its step from the flat
    distance matrix (the same numbers as DecodingState's). `state` gives an immutable
    DecodingState snapshot (for completion, scoring, tests).
    """

    def __init__(self, state: DecodingState):
        self.state0 = state
        self.distance = state.distance
        self.shared = state.distance.shape[0] == 1
        self.group = state.group
        self.depot = state.depot_distance
        self.hover = state.hover_m  # (1, N+1) or (B, N+1); None without hovers
        self.home = home_cost(self.depot, self.hover)
        self.reach_m = state.reach_m
        self.max_trip = state.max_trip
        self.points = state.n_points
        self.rows = np.arange(state.batch_size)
        self.nodes = state.visited.shape[1]
        self.offsets = self.rows * self.nodes  # row r's cells of a flat (B, N+1) array
        # row of the flat (G * (N+1), N+1) matrices where each rollout's problem starts
        self.base_row = 0 if self.shared else self.group * self.nodes
        self._flat_distance = np.ascontiguousarray(self.distance).reshape(-1)
        self._flat_reach = None if self.reach_m is None else self.reach_m.reshape(-1, self.nodes)
        self.current = state.current.copy()
        self.remaining = state.remaining.copy()
        self.unvisited = ~state.visited
        self.n_visited = state.n_visited.copy()
        self.length = state.length.copy()
        self._reach = np.empty(state.visited.shape)
        self._dist: np.ndarray | None = None

    def distances_from_current(self) -> np.ndarray:
        if self._dist is None:
            if self.shared:
                self._dist = self.distance[0, self.current]
            else:
                self._dist = self.distance[self.group, self.current]
        return self._dist

    def finished_all(self) -> bool:
        if len(self.rows) == 1:
            return self.current[0] == 0 and self.n_visited[0] >= self.points
        return not np.logical_or.reduce(self.current) and np.minimum.reduce(self.n_visited) >= self.points

    def mask(self, out: np.ndarray | None = None) -> np.ndarray:
        if self._flat_reach is not None:  # (mode "clip": no bounds buffering; the rows exist)
            reach_m = self._flat_reach.take(
                self.base_row + self.current, axis=0, out=self._reach, mode="clip"
            )
        else:
            reach_m = reach(self.distances_from_current(), self.home, out=self._reach)
        all_visited = self.n_visited >= self.points
        return feasible_mask(
            reach_m, self.remaining, self.max_trip, self.unvisited, self.current, all_visited, out
        )

    def update(self, selected: np.ndarray) -> None:
        # d(current, selected) of each rollout: distance[group, current, selected], flat
        step = self._flat_distance.take((self.base_row + self.current) * self.nodes + selected)
        if len(self.rows) == 1:  # one rollout: scalar updates, the same arithmetic
            node = int(selected[0])
            hover = 0.0 if self.hover is None else self.hover[0, node]
            self.remaining[0], newly = advance_one(
                node, step[0], self.remaining[0], self.max_trip[0], self.unvisited[0], hover
            )
            self.n_visited[0] += newly
            self.length[0] += step[0]
        else:
            hover = None
            if self.hover is not None:
                hover = (
                    self.hover[0, selected]
                    if self.hover.shape[0] == 1
                    else self.hover.reshape(-1)[self.offsets + selected]
                )
            advance(
                selected,
                step,
                self.max_trip,
                self.remaining,
                self.unvisited,
                self.n_visited,
                self.length,
                hover,
                self.rows,
            )
        self.current = selected
        self._dist = None

    def take(self, index: np.ndarray) -> None:
        """Keep the rows `index`, in that order (repeats allowed): `DecodingState.take` in place."""
        self.current = self.current[index]
        self.remaining = self.remaining[index]
        self.unvisited = self.unvisited[index]
        self.n_visited = self.n_visited[index]
        self.length = self.length[index]
        self.max_trip = self.max_trip[index]
        self.group = self.group[index]
        if self.depot.shape[0] > 1:
            self.depot, self.home = self.depot[index], self.home[index]
        if self.hover is not None and self.hover.shape[0] > 1:
            self.hover = self.hover[index]
        if not self.shared:
            self.base_row = self.group * self.nodes
        if len(index) != len(self.rows):
            self.rows = np.arange(len(index))
            self.offsets = self.rows * self.nodes
            self._reach = np.empty(self.unvisited.shape)
        self._dist = None

    @property
    def state(self) -> DecodingState:
        visited = ~self.unvisited
        visited[:, 0] = False
        return DecodingState(
            coords=self.state0.coords,
            depot_distance=self.depot,
            max_trip=self.max_trip,
            current=self.current.copy(),
            remaining=self.remaining.copy(),
            visited=visited,
            n_visited=self.n_visited.copy(),
            length=self.length.copy(),
            distance=self.distance,
            group=self.group,
            hover_m=self.hover,
            reach_m=self.reach_m,
        )


@dataclass
class Run:
    """A batch of rollouts: their state, the nodes chosen so far, and the problem of each row."""

    state: DecodingState
    steps: list[np.ndarray]
    group_of_row: np.ndarray
    array: np.ndarray | None = field(default=None, repr=False)  # steps_array(), when known

    def steps_array(self) -> np.ndarray:
        if self.array is not None:
            return self.array
        if not self.steps:
            return np.zeros((self.state.batch_size, 0), dtype=np.int64)
        return np.stack(self.steps, axis=1)


class Clock:
    """Stops a loop before a step that would end past the deadline (predicted by the last step),
    or at once when the request was cancelled (service.cancellation: the client went away)."""

    def __init__(self, deadline: float):
        self.deadline = deadline
        self.last = time.perf_counter()
        self.step_s = 0.0

    def may_step(self) -> bool:
        now = time.perf_counter()
        self.step_s, self.last = now - self.last, now
        return now + self.step_s <= self.deadline and not cancelled()


def run_rollouts(
    context: DecodeContext,
    cache: EncoderCache,
    cache_group: np.ndarray,
    rollouts: int,
    choose,
    deadline: float,
    first_nodes: np.ndarray | None = None,
) -> tuple[Run, bool]:
    """Step `rollouts` rollouts per cache row until all finish (True) or the deadline (False)."""
    batch = context.batch
    single = batch.groups == 1 and rollouts == 1 and len(cache_group) == 1 and first_nodes is None
    if single and choose is greedy_choice:
        return single_greedy(context, cache, deadline)
    group_of_row = np.repeat(cache_group, rollouts)
    live = Rollouts(initial_state(batch, group_of_row))
    steps: list[np.ndarray] = []
    inv_scale = 1.0 / batch.scale_m[group_of_row]
    stepper = context.policy.stepper(cache, rollouts)
    rows, nodes = len(group_of_row), batch.n_nodes
    if first_nodes is not None:
        first_nodes = np.asarray(first_nodes, dtype=np.int64)
        live.update(first_nodes)
        steps.append(first_nodes)
    clock = Clock(deadline)
    done = True
    mask = stepper.mask.reshape(rows, nodes)  # masks are written straight into the decoder's input
    last_node, remaining = stepper.last_node.reshape(rows), stepper.remaining.reshape(rows)
    log_probs = stepper.log_probs.reshape(rows, nodes)  # the decoder's bound output
    while not live.finished_all():
        if not clock.may_step():
            done = False
            break
        live.mask(out=mask)
        only, first = first_moves(mask, live.offsets)
        if only:  # every rollout has one move: no need to ask the policy
            selected = first
        else:
            np.copyto(last_node, live.current)
            np.multiply(live.remaining, inv_scale, out=remaining, casting="same_kind")
            stepper.run()
            selected = choose(log_probs, mask)
        live.update(selected)
        steps.append(selected)
    return Run(live.state, steps, group_of_row), done


def single_greedy(context: DecodeContext, cache: EncoderCache, deadline: float) -> tuple[Run, bool]:
    """One greedy rollout (the latency-critical request): `Rollouts`' rules on Python scalars.

    The same floating-point operations as the batched path, so the same route (tested).
    """
    start = initial_state(context.batch, np.zeros(1, dtype=np.int64))
    steps, state, done = _greedy_walk(context, cache, start, deadline)
    array = np.asarray(steps, dtype=np.int64).reshape(1, -1)
    return Run(state, list(array.T), start.group, array), done


def _greedy_walk(
    context: DecodeContext, cache: EncoderCache, start: DecodingState, deadline: float
) -> tuple[list[int], DecodingState, bool]:
    """`single_greedy`'s loop on local variables: the chosen nodes, the end state, finished."""
    distance = context.batch.distance_m[0]
    # [i, j]: d(i, j) + hover_m[j] + d(j, 0), the same numbers as a batched step's
    reach_from = context.batch.reach_m[0]
    hover_of = [0.0] * len(distance) if start.hover_m is None else start.hover_m[0].tolist()
    unvisited = ~start.visited[0]
    max_trip = float(start.max_trip[0])
    points = start.n_points
    n_visited, current, remaining, length = int(start.n_visited[0]), 0, max_trip, 0.0
    inv_scale = float(1.0 / context.batch.scale_m[0])
    stepper = context.policy.stepper(cache, 1)
    mask, last_node, remaining_in = (
        stepper.mask.reshape(-1),
        stepper.last_node.reshape(-1),
        stepper.remaining.reshape(-1),
    )
    steps: list[int] = []
    done = True
    # `Clock.may_step` inline: stop before a step predicted to end past the deadline, or cancelled
    clock, count_nonzero, run = time.perf_counter, np.count_nonzero, stepper.run
    last = clock()
    while current != 0 or n_visited < points:
        now = clock()
        if now + (now - last) > deadline or cancelled():
            done = False
            break
        last = now
        feasible_mask(reach_from[current], remaining, max_trip, unvisited, current, n_visited >= points, mask)
        moves = count_nonzero(mask)
        if moves == 0:
            raise DecodingError(NO_MOVE)
        if moves == 1:
            node = int(mask.argmax())
        else:
            last_node[0] = current
            remaining_in[0] = remaining * inv_scale
            node = int(run().argmax())
        step = float(distance[current, node])
        remaining, newly = advance_one(node, step, remaining, max_trip, unvisited, hover_of[node])
        n_visited += newly
        length += step
        current = node
        steps.append(node)
    return steps, _walk_end(start, current, remaining, unvisited, n_visited, length), done


def _walk_end(
    start: DecodingState, current: int, remaining: float, unvisited: np.ndarray, n_visited: int, length: float
) -> DecodingState:
    """`_greedy_walk`'s end state (built once, after the loop) from its local variables."""
    visited = ~unvisited
    visited[0] = False
    return DecodingState(
        coords=start.coords,
        depot_distance=start.depot_distance,
        max_trip=start.max_trip,
        current=np.array([current], dtype=np.int64),
        remaining=np.array([remaining]),
        visited=visited[None],
        n_visited=np.array([n_visited], dtype=np.int64),
        length=np.array([length]),
        distance=start.distance,
        group=start.group,
        hover_m=start.hover_m,
    )
