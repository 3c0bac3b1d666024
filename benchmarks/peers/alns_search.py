"""Adaptive large neighbourhood search (Ropke & Pisinger 2006) on the `alns` library.

The paper's ALNS baseline (Azi et al. 2014), built on the maintained library by PyVRP's
authors instead of a hand-rolled loop: the library supplies the search (`alns.ALNS`),
roulette-wheel operator selection (`RouletteWheel`, scores 25/5/1/0, decay 0.8),
simulated annealing acceptance (`SimulatedAnnealing.autofit`: a candidate 5 % worse than
the start is accepted with probability 0.5 at first, the temperature falls to 1 m by the
deadline) and the stop (`MaxRuntime`, the time left). We supply the state and operators:

- `TripsState`: the trips (lists of point indices), their lengths in metres and the
  points removed; its objective is the total flight distance (as for the other peers;
  `order_trips` then orients and orders the trips for mission time).
- Destroy: random removal, worst removal (the points whose removal saves most, chosen
  with Ropke and Pisinger's randomisation, p = 3) and string removal (SISR, Christiaens &
  Vanden Berghe 2020: strings of consecutive points from the trips near a random point).
  Each removes q points, q uniform in [min(4, n), max(min(4, n), min(n / 4, 40))].
- Repair: greedy (cheapest insertion first) and regret-2 insertion. The battery limit is
  the repair's feasibility rule: a point is only inserted where its trip stays within R
  (`instance.max_trip_distance_m`); where it fits nowhere it opens a new trip (every
  point's round trip is within R, so repair always completes). So every state the search
  accepts is feasible.

The start is farthest-first cheapest insertion within R (`farthest_insertion`). The number of iterations the annealing is
fitted to is estimated from the time one destroy-repair pass takes at the start. An
iteration is not interrupted, so a call ends at most one iteration after its deadline.
"""

from __future__ import annotations

import time

import numpy as np
from alns import ALNS
from alns.accept import SimulatedAnnealing
from alns.select import RouletteWheel
from alns.stop import MaxRuntime

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import ordered_route, trips_to_route
from service.solvers.errors import SolverTimeout

SCORES = (25.0, 5.0, 1.0, 0.0)  # new best, better, accepted, rejected
DECAY = 0.8
SA_WORSE, SA_ACCEPT = 0.05, 0.5
WORST_P = 3.0  # randomisation of worst removal (Ropke & Pisinger's p_worst)
STRING_MEAN_REMOVED = 10  # SISR's c-bar
STRING_MAX_LENGTH = 10  # SISR's L_max
MIN_REMOVED, MAX_REMOVED, MAX_SHARE = 4, 40, 0.25
UNASSIGNED_PENALTY_M = 1e9


class Context:
    """What every state of one instance shares: distances in metres and the range R."""

    def __init__(self, instance: Instance):
        self.n = instance.n_points
        self.d = np.asarray(instance.distance_matrix_m, dtype=np.float64)
        self.limit_m = float(instance.max_trip_distance_m)

    def trip_length(self, trip) -> float:
        path = np.concatenate([[0], np.asarray(trip, dtype=np.int64), [0]])
        return float(self.d[path[:-1], path[1:]].sum())

    def removal_range(self) -> tuple[int, int]:
        low = min(MIN_REMOVED, self.n)
        return low, max(low, min(int(self.n * MAX_SHARE), MAX_REMOVED))


class TripsState:
    """An ALNS solution: trips of point indices, their lengths (m), and the points not in a trip."""

    def __init__(self, context: Context, trips: list[list[int]], lengths: list[float], removed: list[int]):
        self.context = context
        self.trips = trips
        self.lengths = lengths
        self.removed = removed

    def copy(self) -> TripsState:
        return TripsState(self.context, [list(t) for t in self.trips], list(self.lengths), list(self.removed))

    def objective(self) -> float:
        return float(sum(self.lengths)) + UNASSIGNED_PENALTY_M * len(self.removed)

    def feasible(self) -> bool:
        limit = self.context.limit_m * (1.0 + 1e-12)
        return not self.removed and all(length <= limit for length in self.lengths)

    def remove(self, points) -> TripsState:
        """A copy without `points` (appended to `removed`); emptied trips are dropped."""
        drop = set(int(p) for p in points)
        out = self.copy()
        trips, lengths = [], []
        for trip, length in zip(out.trips, out.lengths):
            kept = [p for p in trip if p not in drop]
            if len(kept) != len(trip):
                length = self.context.trip_length(kept) if kept else 0.0
            if kept:
                trips.append(kept)
                lengths.append(length)
        out.trips, out.lengths = trips, lengths
        out.removed = out.removed + [int(p) for p in points]
        return out


# Destroy operators -------------------------------------------------------------------


def _count(state: TripsState, rng) -> int:
    low, high = state.context.removal_range()
    return int(rng.integers(low, high + 1))


def random_removal(state: TripsState, rng) -> TripsState:
    points = [p for trip in state.trips for p in trip]
    chosen = rng.choice(len(points), size=min(_count(state, rng), len(points)), replace=False)
    return state.remove([points[k] for k in chosen])


def worst_removal(state: TripsState, rng) -> TripsState:
    """The points whose removal saves most distance, picked with Ropke-Pisinger randomisation."""
    d = state.context.d
    points, savings = [], []
    for trip in state.trips:
        path = np.concatenate([[0], np.asarray(trip, dtype=np.int64), [0]])
        before, here, after = path[:-2], path[1:-1], path[2:]
        savings.append(d[before, here] + d[here, after] - d[before, after])
        points.extend(trip)
    order = [points[k] for k in np.argsort(-np.concatenate(savings), kind="stable")]
    chosen = []
    for _ in range(min(_count(state, rng), len(order))):
        k = int(len(order) * rng.random() ** WORST_P)
        chosen.append(order.pop(k))
    return state.remove(chosen)


def string_removal(state: TripsState, rng) -> TripsState:
    """SISR's string removal: from the trips of a random point's nearest neighbours, one string each."""
    context = state.context
    where = {p: k for k, trip in enumerate(state.trips) for p in trip}
    mean_size = context.n / max(1, len(state.trips))
    max_length = min(STRING_MAX_LENGTH, mean_size)
    max_strings = 4.0 * min(STRING_MEAN_REMOVED, _count(state, rng)) / (1.0 + max_length) - 1.0
    strings = max(1, int(rng.uniform(1.0, max(1.0, max_strings) + 1.0)))
    seed = int(rng.integers(1, context.n + 1))
    nearest = np.argsort(context.d[seed, 1:], kind="stable") + 1  # the seed first
    chosen: list[int] = []
    done: set[int] = set()
    for p in nearest.tolist():
        if len(done) >= strings:
            break
        k = where[p]
        if k in done:
            continue
        trip = state.trips[k]
        length = int(rng.uniform(1.0, min(len(trip), max_length) + 1.0))
        at = trip.index(p)
        first = int(rng.integers(max(0, at - length + 1), min(at, len(trip) - length) + 1))
        chosen.extend(trip[first : first + length])
        done.add(k)
    return state.remove(chosen)


# Repair operators --------------------------------------------------------------------


class _Insertion:
    """Best feasible insertion of each point to insert into each trip, kept up to date as points go in."""

    def __init__(self, state: TripsState, points: list[int]):
        self.state = state
        self.d = state.context.d
        self.limit = state.context.limit_m
        self.points = np.array(points, dtype=np.int64)
        self.alive = np.ones(len(self.points), dtype=bool)
        self.rows = self.d[self.points]  # each point's distances to every node
        self.index = np.arange(len(self.points))
        width = len(state.trips) + len(self.points)  # every point may open a trip
        self.cost = np.full((len(self.points), width), np.inf)
        self.where = np.zeros((len(self.points), width), dtype=np.int64)
        self.open_cost = 2.0 * self.d[0, self.points]
        for k in range(len(state.trips)):
            self._update(k)

    def _update(self, k: int) -> None:
        """Column k: the cheapest feasible insertion of every point still out into trip k (inf: none)."""
        path = np.array([0, *self.state.trips[k], 0])
        a, b = path[:-1], path[1:]
        delta = self.rows[:, a] + self.rows[:, b] - self.d[a, b]
        delta[self.state.lengths[k] + delta > self.limit] = np.inf
        best = delta.argmin(axis=1)
        cost = delta[self.index, best]
        cost[~self.alive] = np.inf
        self.cost[:, k] = cost
        self.where[:, k] = best

    def options(self) -> tuple[np.ndarray, np.ndarray]:
        """(cheapest, second-cheapest) cost per point over the trips and a new trip (inf once inserted)."""
        costs = np.concatenate([self.cost[:, : len(self.state.trips)], self.open_cost[:, None]], axis=1)
        if costs.shape[1] == 1:
            return costs[:, 0], np.full(len(costs), np.inf)
        two = np.partition(costs, 1, axis=1)
        return two[:, 0], two[:, 1]

    def insert(self, i: int) -> None:
        """Point i (an index into `points`) where it is cheapest, in a new trip if that is cheapest."""
        state, p = self.state, int(self.points[i])
        trips = len(state.trips)
        k = int(np.argmin(self.cost[i, :trips])) if trips else -1
        if k < 0 or not self.cost[i, k] <= self.open_cost[i]:
            state.trips.append([p])
            state.lengths.append(float(self.open_cost[i]))
            k = trips
        else:
            state.trips[k].insert(int(self.where[i, k]), p)
            state.lengths[k] += float(self.cost[i, k])
        self.alive[i] = False
        self.cost[i, :] = np.inf
        self.open_cost[i] = np.inf
        if self.alive.any():
            self._update(k)


def _repair(state: TripsState, rng, regret: bool) -> TripsState:
    """Every removed point back into a trip (`state` is the destroy operator's fresh copy)."""
    points = list(state.removed)
    state.removed = []
    if not points:
        return state
    rng.shuffle(points)  # ties broken at random
    insertion = _Insertion(state, points)
    for _ in range(len(points)):
        best, second = insertion.options()
        live = insertion.alive
        if regret:
            with np.errstate(invalid="ignore"):
                score = np.where(live, second - best, -np.inf)
            score[np.isposinf(score)] = np.finfo(float).max  # one option left: insert it now
            top = np.flatnonzero(score == score.max())
            i = int(top[np.argmin(best[top])])
        else:
            i = int(np.argmin(np.where(live, best, np.inf)))
        insertion.insert(i)
    return state


def greedy_repair(state: TripsState, rng) -> TripsState:
    """Cheapest insertion first, until every removed point is in a trip."""
    return _repair(state, rng, regret=False)


def regret_repair(state: TripsState, rng) -> TripsState:
    """Regret-2 insertion: first the point that loses most if it cannot go where it is cheapest."""
    return _repair(state, rng, regret=True)


def farthest_insertion(context: Context) -> TripsState:
    """The start: points from the farthest from the base in, each where it is cheapest within R
    (else in a new trip). One vector pass over every leg per point: ~20 ms at n = 1000."""
    n, d, limit = context.n, context.d, context.limit_m
    size = 2 * n + 1
    tail, head, trip_of = (np.zeros(size, dtype=np.int64) for _ in range(3))
    lengths = np.zeros(n + 1)
    edges = trips = 0
    for p in np.argsort(-d[0, 1:], kind="stable") + 1:
        a, b = tail[:edges], head[:edges]
        delta = d[p, a] + d[p, b] - d[a, b]
        delta[lengths[trip_of[:edges]] + delta > limit] = np.inf
        e = int(np.argmin(delta)) if edges else -1
        if e >= 0 and delta[e] <= 2.0 * d[0, p]:
            tail[edges], head[edges], trip_of[edges] = p, head[e], trip_of[e]
            head[e] = p
            lengths[trip_of[e]] += delta[e]
            edges += 1
        else:
            tail[edges : edges + 2], head[edges : edges + 2] = (0, p), (p, 0)
            trip_of[edges : edges + 2] = trips
            lengths[trips] = 2.0 * d[0, p]
            edges, trips = edges + 2, trips + 1
    successor = np.zeros(n + 1, dtype=np.int64)
    firsts = []
    for a, b in zip(tail[:edges].tolist(), head[:edges].tolist()):
        if a:
            successor[a] = b
        else:
            firsts.append(b)
    routes = []
    for p in firsts:
        trip = []
        while p:
            trip.append(p)
            p = int(successor[p])
        routes.append(trip)
    return TripsState(context, routes, [context.trip_length(t) for t in routes], [])


DESTROY = (random_removal, worst_removal, string_removal)
REPAIR = (greedy_repair, regret_repair)


def run_alns(instance: Instance, time_limit_ms: float, seed: int = 0) -> tuple[list[list[int]], int]:
    """ALNS's best trips within the time limit (from the call), and the iterations it ran."""
    start = time.perf_counter()
    deadline = start + time_limit_ms / 1000.0
    if instance.hover_s is not None or instance.start is not None:
        raise ValueError("the ALNS adapter models plain instances (no task hovers, no start state)")
    context = Context(instance)
    rng = np.random.default_rng(seed)
    initial = farthest_insertion(context)
    probe_start = time.perf_counter()
    greedy_repair(random_removal(initial, rng), rng)
    pass_s = max(time.perf_counter() - probe_start, 1e-5)
    left_s = max(0.0, deadline - time.perf_counter())
    search = ALNS(rng)
    for op in DESTROY:
        search.add_destroy_operator(op)
    for op in REPAIR:
        search.add_repair_operator(op)
    select = RouletteWheel(list(SCORES), DECAY, len(DESTROY), len(REPAIR))
    iterations = max(1, int(left_s / pass_s))
    accept = SimulatedAnnealing.autofit(initial.objective(), SA_WORSE, SA_ACCEPT, iterations)
    with np.errstate(over="ignore"):  # SA's exp() of a much better candidate: accepted all the same
        result = search.iterate(initial, select, accept, MaxRuntime(left_s))
    best = result.best_state
    if not best.feasible():
        raise AssertionError("ALNS returned an infeasible state")  # repair never does that
    return best.trips, len(result.statistics.objectives) - 1


def solve(instance: Instance, time_limit_ms: float, seed: int = 0) -> list[int]:
    """ALNS's route within `time_limit_ms`, ordered for mission time."""
    trips, _ = run_alns(instance, time_limit_ms, seed)
    if route_problems(instance, trips_to_route(trips)):
        raise SolverTimeout("alns", time_limit_ms, instance.n_points)  # not expected: repair keeps R
    return ordered_route(instance, trips_to_route(trips))
