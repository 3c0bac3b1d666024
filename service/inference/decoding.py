"""Decoding strategies over the ONNX policy: greedy, sampling, beam search, multistart.

Every strategy has the same interface (`DecodingStrategy.decode(context, deadline)`): the
encoder runs once per problem batch (`DecodeContext.cache`), then the numpy loop steps a
batch of rollouts with `service.core.state.DecodingState` masks and one decoder call per
step. Rollouts are scored by mission time after the optimal trip order and direction
(`row_mission_times`, the closed form of `service.core.trips.order_trips`), and the best
per problem is returned as trips in instance indices.

Anytime: `deadline` is an absolute `time.perf_counter()` time. A strategy stops before a
step that would cross it and returns the best complete rollout so far; when it has none,
it completes its most advanced partial rollout with the nearest feasible point
(`truncated: True`). Every step is vectorised over rollouts and nodes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from service.cancellation import cancelled
from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.state import MASK_RTOL, DecodingState
from service.core.trips import trips_to_route
from service.inference.onnx_policy import EncoderCache, OnnxPolicy
from service.inference.problems import RoutingBatch

NO_DEADLINE = float("inf")
# rollouts x nodes per decoder call when sampling (bounds memory and a single step's time)
SAMPLING_CHUNK_CELLS = 1280 * 201


class DecodingError(RuntimeError):
    """The policy could not produce a feasible route (the caller falls back)."""


@dataclass
class DecodeContext:
    """The policy and the problem batch; encoder outputs are computed once and kept."""

    policy: OnnxPolicy
    batch: RoutingBatch
    _caches: dict[int, EncoderCache] = field(default_factory=dict)

    def cache(self, transforms: int = 1) -> EncoderCache:
        """Encoder context for rows g * T + t (problem g under symmetry t)."""
        if transforms not in self._caches:
            coords = self.batch.policy_coords(transforms)
            range_norm = np.repeat(self.batch.range_norm, transforms)
            if transforms > 1 and 1 in self._caches:
                groups = self.batch.groups
                keep = np.arange(groups * transforms).reshape(groups, transforms)[:, 1:].ravel()
                rest = self.policy.encode(coords[keep], range_norm[keep])
                position = np.r_[np.arange(groups) * transforms, keep]
                merged = EncoderCache.concat([self._caches[1], rest])
                self._caches[transforms] = merged.take(np.argsort(position))
            else:
                self._caches[transforms] = self.policy.encode(coords, range_norm)
        return self._caches[transforms]


@dataclass(frozen=True)
class Decoded:
    """The best route a strategy found: trips in instance indices, in decoding order."""

    trips: list[list[int]]
    strategy: str
    width: int
    rollouts: int  # complete rollouts scored
    truncated: bool  # the deadline cut the search short
    mission_time_s: float  # after ordering the trips

    @classmethod
    def build(
        cls,
        instance: Instance,
        trips,
        strategy: str,
        width: int,
        rollouts: int,
        truncated: bool,
        mission_time_s: float | None = None,
    ):
        trips = [list(map(int, t)) for t in trips if len(t)]
        route = trips_to_route(trips)
        problems = route_problems(instance, route)
        if problems:
            raise DecodingError(f"{strategy} decoded an infeasible route: {'; '.join(problems)}")
        if mission_time_s is None:
            mission_time_s = best_order_mission_time_s(instance, route)
        return cls(trips, strategy, width, rollouts, truncated, mission_time_s)


class DecodingStrategy(Protocol):
    name: str

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded: ...


# --------------------------------------------------------------------------- rollout engine


def initial_state(batch: RoutingBatch, group_of_row: np.ndarray) -> DecodingState:
    """Every rollout (row g of `group_of_row`: a problem of the batch) at the base with a full
    range, dummy nodes already visited; distances from the batch's precomputed matrices."""
    group_of_row = np.asarray(group_of_row, dtype=np.int64)
    rows = len(group_of_row)
    depot = batch.distance_m[:, 0, :]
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
    )


def _forced(mask: np.ndarray) -> bool:
    """True when every rollout has exactly one feasible move; raises when some has none."""
    if len(mask) == 1:
        moves_one = int(np.add.reduce(mask[0], dtype=np.int64))
        if moves_one == 0:
            raise DecodingError("a rollout has no feasible move (a point is at the very edge of the range)")
        return moves_one == 1
    moves = np.add.reduce(mask, axis=1, dtype=np.int64)  # ufuncs directly: this runs every step
    if np.minimum.reduce(moves) == 0:
        raise DecodingError("a rollout has no feasible move (a point is at the very edge of the range)")
    return bool(np.maximum.reduce(moves) == 1)


def _count_moves(mask: np.ndarray) -> np.ndarray:
    """Feasible moves per rollout; raises DecodingError when some rollout has none."""
    moves = np.count_nonzero(mask, axis=1)
    if not moves.all():
        raise DecodingError("a rollout has no feasible move (a point is at the very edge of the range)")
    return moves


class _Rollouts:
    """The per-step hot path: DecodingState's rules on arrays updated in place.

    Keeps `unvisited` (column 0 unused: the base's mask entry is always set explicitly) and
    writes masks into a caller's buffer (the decoder's bound input). `state` gives an
    immutable DecodingState snapshot (for completion, scoring, tests).
    """

    def __init__(self, state: DecodingState):
        self.state0 = state
        self.distance = state.distance
        self.shared = state.distance.shape[0] == 1
        self.group = state.group
        self.depot = state.depot_distance
        self.max_trip = state.max_trip
        self.slack = state.max_trip * MASK_RTOL
        self.points = state.n_points
        self.rows = np.arange(state.batch_size)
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
        out = np.empty(self.unvisited.shape, dtype=bool) if out is None else out
        np.add(self.distances_from_current(), self.depot, out=self._reach)
        np.less_equal(self._reach, (self.remaining + self.slack)[:, None], out=out)
        out &= self.unvisited
        if len(self.rows) == 1:
            out[0, 0] = self.current[0] != 0 or self.n_visited[0] >= self.points
        else:
            out[:, 0] = (self.current != 0) | (self.n_visited >= self.points)
        return out

    def update(self, selected: np.ndarray) -> None:
        if len(self.rows) == 1:  # one rollout: scalar updates, the same arithmetic
            node = int(selected[0])
            step = self.distances_from_current()[0, node]
            if node == 0:
                self.remaining[0] = self.max_trip[0]
            else:
                self.remaining[0] -= step
                if self.unvisited[0, node]:
                    self.n_visited[0] += 1
                    self.unvisited[0, node] = False
            self.length[0] += step
            self.current = selected
            self._dist = None
            return
        step = self.distances_from_current()[self.rows, selected]
        at_base = selected == 0
        self.n_visited += self.unvisited[self.rows, selected] & ~at_base
        self.unvisited[self.rows, selected] = False
        self.remaining = np.where(at_base, self.max_trip, self.remaining - step)
        self.length += step
        self.current = selected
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
        )


@dataclass
class _Run:
    """A batch of rollouts: their state, the nodes chosen so far, and the problem of each row."""

    state: DecodingState
    steps: list[np.ndarray]
    group_of_row: np.ndarray

    def steps_array(self) -> np.ndarray:
        if not self.steps:
            return np.zeros((self.state.batch_size, 0), dtype=np.int64)
        return np.stack(self.steps, axis=1)


class _Clock:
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
) -> tuple[_Run, bool]:
    """Step `rollouts` rollouts per cache row until all finish (True) or the deadline (False)."""
    batch = context.batch
    single = batch.groups == 1 and rollouts == 1 and len(cache_group) == 1 and first_nodes is None
    if single and choose is greedy_choice:
        return _single_greedy(context, cache, deadline)
    group_of_row = np.repeat(cache_group, rollouts)
    live = _Rollouts(initial_state(batch, group_of_row))
    steps: list[np.ndarray] = []
    inv_scale = 1.0 / batch.scale_m[group_of_row]
    stepper = context.policy.stepper(cache, rollouts)
    rows, nodes = len(group_of_row), batch.n_nodes
    if first_nodes is not None:
        first_nodes = np.asarray(first_nodes, dtype=np.int64)
        live.update(first_nodes)
        steps.append(first_nodes)
    clock = _Clock(deadline)
    done = True
    mask = stepper.mask.reshape(rows, nodes)  # masks are written straight into the decoder's input
    last_node, remaining = stepper.last_node.reshape(rows), stepper.remaining.reshape(rows)
    while not live.finished_all():
        if not clock.may_step():
            done = False
            break
        live.mask(out=mask)
        if _forced(mask):  # every rollout has one move: no need to ask the policy
            selected = mask.argmax(axis=1)
        else:
            last_node[:] = live.current
            np.multiply(live.remaining, inv_scale, out=remaining, casting="same_kind")
            selected = choose(stepper.run().reshape(rows, nodes), mask)
        live.update(selected)
        steps.append(selected)
    return _Run(live.state, steps, group_of_row), done


def _single_greedy(context: DecodeContext, cache: EncoderCache, deadline: float) -> tuple[_Run, bool]:
    """One greedy rollout (the latency-critical request): `_Rollouts`' rules on Python scalars.

    The same floating-point operations as the batched path, so the same route (tested).
    """
    batch = context.batch
    start = initial_state(batch, np.zeros(1, dtype=np.int64))
    distance = batch.distance_m[0]
    depot = distance[0]
    unvisited = ~start.visited[0]
    max_trip = float(start.max_trip[0])
    slack = float(start.max_trip[0] * MASK_RTOL)
    points = start.n_points
    n_visited, current, remaining, length = int(start.n_visited[0]), 0, max_trip, 0.0
    inv_scale = float(1.0 / batch.scale_m[0])
    stepper = context.policy.stepper(cache, 1)
    mask, last_node, remaining_in = (
        stepper.mask.reshape(-1),
        stepper.last_node.reshape(-1),
        stepper.remaining.reshape(-1),
    )
    reach_from = distance + depot  # [i, j]: d(i, j) + d(j, 0), the same additions as a step's
    steps: list[int] = []
    clock = _Clock(deadline)
    done = True
    while current != 0 or n_visited < points:
        if not clock.may_step():
            done = False
            break
        np.less_equal(reach_from[current], remaining + slack, out=mask)
        mask &= unvisited
        mask[0] = current != 0 or n_visited >= points
        moves = np.count_nonzero(mask)
        if moves == 0:
            raise DecodingError("a rollout has no feasible move (a point is at the very edge of the range)")
        if moves == 1:
            node = int(mask.argmax())
        else:
            last_node[0] = current
            remaining_in[0] = remaining * inv_scale
            node = int(stepper.run().argmax())
        step = float(distance[current, node])
        if node == 0:
            remaining = max_trip
        else:
            remaining = remaining - step
            if unvisited[node]:
                n_visited += 1
                unvisited[node] = False
        length += step
        current = node
        steps.append(node)
    visited = ~unvisited
    visited[0] = False
    state = DecodingState(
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
    )
    return _Run(state, list(np.asarray(steps, dtype=np.int64).reshape(-1, 1)), start.group), done


def greedy_choice(log_probs: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return log_probs.argmax(axis=1)


def sampling_choice(rng: np.random.Generator):
    """Inverse-CDF sampling from each row's distribution; never picks a masked node."""

    def choose(log_probs: np.ndarray, mask: np.ndarray) -> np.ndarray:
        cdf = np.cumsum(np.exp(log_probs), axis=1, dtype=np.float64)
        u = rng.random(len(cdf)) * cdf[:, -1]
        selected = np.minimum((cdf <= u[:, None]).sum(axis=1), cdf.shape[1] - 1)
        bad = ~mask[np.arange(len(selected)), selected]
        if bad.any():
            selected[bad] = log_probs[bad].argmax(axis=1)
        return selected

    return choose


def complete_nearest(state: DecodingState) -> list[np.ndarray]:
    """Finish rollouts greedily by distance: the nearest feasible point, else the base."""
    live = _Rollouts(state)
    steps = []
    mask = np.empty(state.visited.shape, dtype=bool)
    while not live.finished_all():
        live.mask(out=mask)
        _count_moves(mask)
        distance = np.where(mask, live.distances_from_current(), np.inf)
        distance[:, 0] = np.inf
        selected = distance.argmin(axis=1)
        selected[~np.isfinite(distance[live.rows, selected])] = 0
        live.update(selected)
        steps.append(selected)
    return steps


def most_advanced_rows(run: _Run, groups: int) -> np.ndarray:
    """Per problem, the partial rollout with most points visited (shortest on ties)."""
    state = run.state
    key = state.n_visited * 1e12 - state.length / (state.length.max() + 1.0)
    best = np.full(groups, -1)
    best_key = np.full(groups, -np.inf)
    np.maximum.at(best_key, run.group_of_row, key)
    for g in range(groups):
        best[g] = np.flatnonzero((run.group_of_row == g) & (key == best_key[g]))[0]
    return best


def salvage(run: _Run, rows: np.ndarray) -> np.ndarray:
    """Steps of the given rows, each completed by `complete_nearest`."""
    state = run.state.take(rows)
    head = run.steps_array()[rows]
    tail = complete_nearest(state)
    return np.concatenate([head, np.stack(tail, axis=1)], axis=1) if tail else head


# --------------------------------------------------------------------------- scoring


def row_mission_times(batch: RoutingBatch, group_of_row: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Mission time (s) of every rollout after the best trip order and directions, (B,).

    The same closed form as `order_trips`: each trip flown in the direction with the lower
    hover time, and the trip with the largest hover flown last (its recharge is free).
    """
    instance = batch.instance
    rows, length = steps.shape
    path = np.concatenate([np.zeros((rows, 1), dtype=np.int64), steps], axis=1)
    coords = batch.coords_m[0][path] if batch.groups == 1 else batch.coords_m[group_of_row[:, None], path]
    leg = np.hypot(*np.moveaxis(coords[:, 1:] - coords[:, :-1], -1, 0))
    frm, to = path[:, :-1], path[:, 1:]
    trip_id = np.cumsum(frm == 0, axis=1) - 1
    flat = (np.arange(rows)[:, None] * length + trip_id).ravel()
    cells = rows * length

    def per_trip(values):
        return np.bincount(flat, weights=values.ravel(), minlength=cells).reshape(rows, length)

    final = (to == 0) & (frm != 0)
    first = (frm == 0) & (to != 0)
    trip_m = per_trip(leg)
    final_m = per_trip(np.where(final, leg, 0.0))
    first_m = per_trip(np.where(first, leg, 0.0))
    real = per_trip(final.astype(np.float64)) > 0
    energy = instance.energy
    recharge = np.minimum(energy.trip_recharge_s(trip_m, final_m), energy.trip_recharge_s(trip_m, first_m))
    recharge = np.where(real, recharge, 0.0)
    return energy.mission_time_s(leg.sum(axis=1), energy.best_order_counted_recharge_s(recharge))


def best_order_mission_time_s(instance: Instance, route) -> float:
    """Mission time of a route after the best trip order and directions (vectorised)."""
    batch = RoutingBatch.whole(instance)
    steps = np.asarray(route, dtype=np.int64)[None, 1:]
    return float(row_mission_times(batch, np.zeros(1, dtype=np.int64), steps)[0])


def steps_to_trips(steps_row: np.ndarray, node_index: np.ndarray) -> list[list[int]]:
    """One rollout's chosen local nodes -> trips in instance indices."""
    path = np.concatenate([[0], np.asarray(steps_row, dtype=np.int64)])
    pieces = np.split(path, np.flatnonzero(path == 0))
    return [node_index[p[1:]].tolist() for p in pieces if len(p) > 1]


@dataclass
class _Best:
    """The best complete rollout per problem so far."""

    groups: int
    cost: np.ndarray = field(init=False)
    steps: list = field(init=False)
    rollouts: int = 0

    def __post_init__(self):
        self.cost = np.full(self.groups, np.inf)
        self.steps = [None] * self.groups

    def offer(self, batch: RoutingBatch, group_of_row: np.ndarray, steps: np.ndarray) -> None:
        cost = row_mission_times(batch, group_of_row, steps)
        self.rollouts += len(cost)
        for g in range(self.groups):
            rows = np.flatnonzero(group_of_row == g)
            if not len(rows):
                continue
            row = rows[int(np.argmin(cost[rows]))]
            if cost[row] < self.cost[g]:
                self.cost[g] = cost[row]
                self.steps[g] = steps[row]

    @property
    def complete(self) -> bool:
        return all(s is not None for s in self.steps)

    def trips(self, batch: RoutingBatch) -> list[list[int]]:
        out: list[list[int]] = []
        for g, steps in enumerate(self.steps):
            out += steps_to_trips(steps, batch.node_index[g])
        return out


def backtrack(parents: list[np.ndarray], nodes: list[np.ndarray], rows: np.ndarray) -> np.ndarray:
    """The chosen nodes (len(rows), T) of the final beams `rows`, followed back through their parents."""
    out = np.zeros((len(rows), len(nodes)), dtype=np.int64)
    rows = np.asarray(rows, dtype=np.int64)
    for t in range(len(nodes) - 1, -1, -1):
        out[:, t] = nodes[t][rows]
        rows = parents[t][rows]
    return out


def _finish(
    context: DecodeContext, best: _Best, run: _Run | None, name: str, width: int, truncated: bool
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


# --------------------------------------------------------------------------- strategies


@dataclass(frozen=True)
class Greedy:
    """One rollout per problem from the base, the most likely node at every step."""

    name: str = "greedy"

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded:
        groups = context.batch.groups
        run, done = run_rollouts(context, context.cache(1), np.arange(groups), 1, greedy_choice, deadline)
        best = _Best(groups)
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
        best = _Best(groups)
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
        best = _Best(groups)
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
        batch = context.batch
        policy = context.policy
        groups, nodes = batch.groups, batch.n_nodes
        cache = context.cache(1)
        beams = 1
        group_of_row = np.arange(groups)
        state = initial_state(batch, group_of_row)
        parents: list[np.ndarray] = []  # per step: the row each beam came from
        chosen_nodes: list[np.ndarray] = []
        score = np.zeros((groups, 1))
        stepper = policy.stepper(cache, beams)
        clock = _Clock(deadline)
        done = True
        while not state.finished.all():
            if not clock.may_step():
                done = False
                break
            mask = state.mask()
            if _forced(mask):  # one move per beam: scores unchanged
                node = mask.argmax(axis=1)
                state = state.update(node)
                parents.append(np.arange(len(node)))
                chosen_nodes.append(node)
                continue
            inv_scale = 1.0 / batch.scale_m[group_of_row]
            log_probs = stepper(state.current, state.remaining * inv_scale, mask)
            flat_logp = log_probs.reshape(groups, beams * nodes)
            # with one parent the step's log-probs alone rank the moves (width 1 == greedy)
            flat = flat_logp if beams == 1 else (score[:, :, None] + log_probs).reshape(groups, -1)
            width = int(min(self.beam_width, np.isfinite(flat).sum(axis=1).max()))
            if width == 1:
                pick = flat.argmax(axis=1)[:, None]
            else:
                pick = np.argpartition(-flat, width - 1, axis=1)[:, :width]
            ranked = np.take_along_axis(flat, pick, axis=1)
            dead = ~np.isfinite(ranked)
            if dead.any():  # fewer feasible moves than beams in some problem: copy its best move
                top = np.take_along_axis(pick, np.argmax(ranked, axis=1)[:, None], axis=1)
                pick = np.where(dead, top, pick)
            parent, node = np.divmod(pick, nodes)  # (G, width)
            step_logp = np.take_along_axis(flat_logp, pick, axis=1).astype(np.float64)
            score = np.where(dead, -np.inf, np.take_along_axis(score, parent, axis=1) + step_logp)
            rows = (parent + np.arange(groups)[:, None] * beams).ravel()
            state = state.take(rows).update(node.ravel())
            parents.append(rows)
            chosen_nodes.append(node.ravel())
            group_of_row = np.repeat(np.arange(groups), width)
            if width != beams:
                beams = width
                stepper = policy.stepper(cache, beams)
        best = _Best(groups)
        finished = np.flatnonzero(state.finished)
        if len(finished):
            best.offer(batch, group_of_row[finished], backtrack(parents, chosen_nodes, finished))
        run = None
        if not best.complete:
            rows = np.argmax(score, axis=1) + np.arange(groups) * beams
            all_rows = np.arange(state.batch_size)
            run = _Run(state, list(backtrack(parents, chosen_nodes, all_rows).T), group_of_row)
            best.offer(batch, group_of_row[rows], salvage(run, rows))
        return _finish(context, best, run, self.name, self.beam_width, not done)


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
