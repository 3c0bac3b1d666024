"""Deadline-aware local search on trips.

`local_search` is a granular first-node / best-move search in plain Python: for each
point u on a work queue and each of its k nearest points v it evaluates

- relocate u next to v (before or after; within a trip or between trips, or u alone),
- swap u and v,
- 2-opt inside a trip and the four 2-opt* exchanges between two trips that create the
  arc (u, v),

applies the best improving move, and re-queues the points whose arcs changed. Lengths
come from partial lengths along each trip, so a move costs O(1) to evaluate and O(trip)
to apply.

Task hovers (PROBLEM.md section 6) enter through the distance d'(i, j) = d(i, j) +
(hover_m[i] + hover_m[j]) / 2 (hover_m[0] = 0): a trip's d'-length is its flight plus its
task hovers as distance, so the range rule is "d'-length <= R", reversing a part of a
trip keeps its length, and the total d'-length is the total distance plus a constant.
Arcs are kept in real metres and only a trip's length and its partial lengths carry the
hovers (a move that takes a point into another trip adds its hover there), so without
hovers every figure is the same float as before. The recharge after a trip spends
P(V)/V times its d'-length (flight and hovers) and harvests on its real final leg.
The range is strict: a trip that grows must stay within R minus 1 micrometre (well
above any rounding drift), and each applied move is re-measured and undone if a trip
ends up longer than R. The objective is distance; when hover time matters (a charger
with a charge-power cap, the `limited` preset) a move must also not lengthen the exact
mission time of PROBLEM.md section 4 (trips oriented and ordered as `order_trips` does).
The result is ordered with `order_trips`.

How a deadline is shared between this search and PyVRP is `service.solvers.refine`.
"""

from __future__ import annotations

import math
import random
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from service.cancellation import cancelled
from service.core.instance import Instance
from service.core.trips import order_trips, trip_distances_m
from service.solvers.neighbours import point_neighbours
from service.solvers.search_moves import MoveKind, change_then_rank, improving_moves

NUM_NEIGHBOURS = 10
RANGE_GUARD_M = 1e-6


@dataclass
class SearchStats:
    evaluated_nodes: int = 0
    sweeps: int = 0
    applied_moves: int = 0
    rejected_by_mission_time: int = 0
    converged: bool = False


def local_search(
    instance: Instance,
    trips,
    deadline: float | None = None,
    neighbours: int = NUM_NEIGHBOURS,
    mission_time_check: bool | None = None,
    seed: int = 0,
    stats: SearchStats | None = None,
) -> list[list[int]]:
    """Improve feasible `trips` until a local optimum or `deadline` (time.perf_counter()).

    Returns trips ordered by `order_trips`; total distance never increases and no trip
    becomes longer than R. `mission_time_check` defaults to on when the charger caps
    its charge power (hover time then depends on the trips).
    """
    if mission_time_check is None:
        mission_time_check = instance.charger.max_charge_power_w is not None
    search = _Search(instance, trips, neighbours, mission_time_check, seed)
    search.run(math.inf if deadline is None else deadline)
    if stats is not None:
        stats.__dict__.update(search.stats.__dict__)
    return order_trips(instance, search.result())


def total_distance_m(instance: Instance, trips) -> float:
    return float(trip_distances_m(instance, trips).sum()) if len(trips) else 0.0


class _Search:
    """The search's state (the trips, each point's trip and place in it, the arcs into and
    out of each point, each point's partial lengths along its trip, trip lengths) and how a
    move is applied; which moves improve is `search_moves.improving_moves`."""

    def __init__(self, instance: Instance, trips, k: int, mission_time_check: bool, seed: int):
        coords = instance.coords_m
        self.x = coords[:, 0].tolist()
        self.y = coords[:, 1].tolist()
        self.depot_m = instance.depot_distance_m.tolist()
        self.range_m = instance.max_trip_distance_m
        self.grow_limit_m = self.range_m - RANGE_GUARD_M
        n = instance.n_points
        self.n = n
        self.deadline = math.inf  # set by run()
        self.trips = [list(map(int, t)) for t in trips if len(t)]
        self.trip_of = [0] * (n + 1)  # each point's trip index
        self.position = [0] * (n + 1)  # and its place in that trip
        self.arc_in_m = [0.0] * (n + 1)  # the length of the arc into each point, and out of it
        self.arc_out_m = [0.0] * (n + 1)
        # each point's task hover as distance (zeros without hovers); trip lengths include it
        self.hovers = instance.hover_s is not None
        self.hover_m = instance.hover_m.tolist()
        self.to_m = [0.0] * (n + 1)  # along each point's trip: depot .. the point, its hover included
        self.trip_m: list[float] = []  # flight plus task hovers as distance
        for t in range(len(self.trips)):
            self.trip_m.append(0.0)
            self._refresh(t)
        nearest = point_neighbours(instance, k) + 1
        self.neighbours = [[]] + nearest.tolist()
        gap = coords[nearest] - coords[1:, None, :]
        self.neighbour_m = [[]] + np.hypot(gap[..., 0], gap[..., 1]).tolist()
        self.stats = SearchStats()
        self.rng = random.Random(seed)
        self.check_mission_time = mission_time_check
        if mission_time_check:
            self.energy = instance.energy
            self.approach_harvest_j = self.energy.approach_harvest_j(instance.depot_distance_m).tolist()
            self.hover_charge_rate_w = instance.hover_charge_rate_w
            recharge_s = self._recharge_s
            self.trip_recharge_s = [recharge_s(self.trip_m[t], trip) for t, trip in enumerate(self.trips)]

    # --- state -----------------------------------------------------------------
    def _refresh(self, t: int) -> None:
        """Recompute trip t's length and its points' places, arcs and partial lengths.

        A trip's length is its d'-length, d'(i, j) = d(i, j) + (hover_m[i] + hover_m[j]) / 2:
        its flight plus its task hovers as distance, the quantity the range bounds. Arcs are
        real distances; `to_m[p]` (depot .. p) counts p's hover."""
        trip = self.trips[t]
        x, y, trip_of, position, hover_m = self.x, self.y, self.trip_of, self.position, self.hover_m
        arc_in_m, arc_out_m, to_m, hovers = self.arc_in_m, self.arc_out_m, self.to_m, self.hovers
        total = 0.0
        prev = 0
        for i, p in enumerate(trip):
            leg = math.hypot(x[p] - x[prev], y[p] - y[prev])
            total += leg + hover_m[p] if hovers else leg
            to_m[p] = total
            trip_of[p] = t
            position[p] = i
            arc_in_m[p] = leg
            arc_out_m[prev] = leg
            prev = p
        arc_out_m[prev] = self.depot_m[prev]
        arc_out_m[0] = 0.0
        self.trip_m[t] = total + self.depot_m[prev] if trip else 0.0

    def _recharge_s(self, trip_m: float, trip) -> float:
        """The hover time to full after `trip` of length `trip_m`, flown from its better end."""
        if not trip:
            return 0.0
        harvest_j = max(self.approach_harvest_j[trip[0]], self.approach_harvest_j[trip[-1]])
        return self.energy.recharge_s_scalar(trip_m, harvest_j, self.hover_charge_rate_w)

    def result(self) -> list[list[int]]:
        return [list(t) for t in self.trips if t]

    # --- search ----------------------------------------------------------------
    def run(self, deadline: float) -> None:
        """Work through a queue of points; when it empties after changes, sweep all points
        again (lengths elsewhere may have changed), until a sweep changes nothing."""
        stats = self.stats
        clock = time.perf_counter
        self.deadline = deadline
        queued = bytearray(self.n + 1)
        while True:
            order = list(range(1, self.n + 1))
            self.rng.shuffle(order)
            queue = deque(order)
            queued[1:] = b"\x01" * self.n
            applied = 0
            while queue:
                if clock() >= deadline or cancelled():
                    return
                u = queue.popleft()
                queued[u] = 0
                stats.evaluated_nodes += 1
                touched = self._improve(u)
                if touched:
                    applied += 1
                    for p in touched:
                        if p and not queued[p]:
                            queued[p] = 1
                            queue.append(p)
            stats.applied_moves += applied
            stats.sweeps += 1
            if not applied:
                stats.converged = True
                return

    def _improve(self, u: int):
        """Apply the best feasible improving move around u; return the points to re-queue."""
        moves = improving_moves(self, u)
        if not moves:
            return None
        moves.sort(key=change_then_rank)
        for tried, move in enumerate(moves):
            # under a charge-power cap a move can be undone for mission time, and trying a
            # node's dozens of moves takes milliseconds: the deadline is checked here too
            if tried and time.perf_counter() >= self.deadline:
                return None
            touched = self._apply(move)
            if touched is not None:
                return touched
        return None

    # --- applying a move -------------------------------------------------------
    def _apply(self, move):
        """Apply a move if it passes the checks; return the points to re-queue, or None."""
        _, _, kind, u, v, lengths = move
        trips = self.trips
        at_u = self.position[u]
        visits_u = trips[self.trip_of[u]]
        touched = {u, v}
        touched.update(visits_u[max(at_u - 1, 0) : at_u + 2])
        if v:
            at_v = self.position[v]
            touched.update(trips[self.trip_of[v]][max(at_v - 1, 0) : at_v + 2])
        new = self._rearranged(kind, u, v)
        if self.check_mission_time and not self._mission_time_ok(new, lengths):
            self.stats.rejected_by_mission_time += 1
            return None
        if not self._install(new):
            return None
        if self.check_mission_time:
            for t in new:
                self.trip_recharge_s[t] = self._recharge_s(self.trip_m[t], trips[t])
        for trip in new.values():
            if trip:
                touched.add(trip[0])
                touched.add(trip[-1])
        return touched

    def _rearranged(self, kind: MoveKind, u: int, v: int) -> dict[int, list[int]]:
        """The trips the move changes, by index (len(trips): a new trip), as they become."""
        trips, trip_of, position = self.trips, self.trip_of, self.position
        trip_u = trip_of[u]
        visits_u = trips[trip_u]
        at_u = position[u]
        if kind is MoveKind.NEW_TRIP:
            return {trip_u: visits_u[:at_u] + visits_u[at_u + 1 :], len(trips): [u]}
        trip_v = trip_of[v]
        visits_v = trips[trip_v]
        at_v = position[v]
        if trip_u != trip_v:
            if kind is MoveKind.RELOCATE_AFTER:
                return {
                    trip_u: visits_u[:at_u] + visits_u[at_u + 1 :],
                    trip_v: visits_v[: at_v + 1] + [u] + visits_v[at_v + 1 :],
                }
            if kind is MoveKind.RELOCATE_BEFORE:
                return {
                    trip_u: visits_u[:at_u] + visits_u[at_u + 1 :],
                    trip_v: visits_v[:at_v] + [u] + visits_v[at_v:],
                }
            if kind is MoveKind.SWAP:
                return {
                    trip_u: visits_u[:at_u] + [v] + visits_u[at_u + 1 :],
                    trip_v: visits_v[:at_v] + [u] + visits_v[at_v + 1 :],
                }
            if kind is MoveKind.HEAD_U_TAIL_V:
                return {
                    trip_u: visits_u[: at_u + 1] + visits_v[at_v:],
                    trip_v: visits_v[:at_v] + visits_u[at_u + 1 :],
                }
            if kind is MoveKind.HEADS_JOINED:
                return {
                    trip_u: visits_u[: at_u + 1] + visits_v[at_v::-1],
                    trip_v: visits_u[:at_u:-1] + visits_v[at_v + 1 :],
                }
            if kind is MoveKind.HEAD_V_TAIL_U:
                return {
                    trip_u: visits_v[: at_v + 1] + visits_u[at_u:],
                    trip_v: visits_u[:at_u] + visits_v[at_v + 1 :],
                }
            return {  # MoveKind.TAILS_JOINED
                trip_u: visits_u[:at_u] + visits_v[:at_v][::-1],
                trip_v: visits_u[at_u:][::-1] + visits_v[at_v:],
            }
        trip = list(visits_u)
        if kind is MoveKind.RELOCATE_AFTER or kind is MoveKind.RELOCATE_BEFORE:
            trip.pop(at_u)
            j = trip.index(v)
            trip.insert(j + 1 if kind is MoveKind.RELOCATE_AFTER else j, u)
        elif kind is MoveKind.SWAP:
            trip[at_u], trip[at_v] = v, u
        else:  # 2-opt, u and v are (early, late)
            i, j = (at_u, at_v) if kind is MoveKind.REVERSE_AFTER_EARLY else (at_u - 1, at_v - 1)
            trip[i + 1 : j + 1] = trip[i + 1 : j + 1][::-1]
        return {trip_u: trip}

    def _install(self, new: dict[int, list[int]]) -> bool:
        """Put the changed trips in place; undo and return False if rounding pushed one that
        grew past R."""
        trips = self.trips
        old = {t: trips[t] for t in new if t < len(trips)}
        old_m = {t: self.trip_m[t] for t in old}
        for t, trip in new.items():
            if t == len(trips):
                trips.append(trip)
                self.trip_m.append(0.0)
                if self.check_mission_time:
                    self.trip_recharge_s.append(0.0)
            else:
                trips[t] = trip
            self._refresh(t)
        if any(self.trip_m[t] > self.range_m and self.trip_m[t] > old_m.get(t, 0.0) for t in new):
            for t in new:
                trips[t] = old.get(t, [])
                self._refresh(t)
            return False
        return True

    def _mission_time_ok(self, new: dict, lengths) -> bool:
        """Mission time (oriented, longest hover flown last) does not grow with this move."""
        estimated_m = {(len(self.trips) if t < 0 else t): length for t, length in lengths}
        old_m = sum(self.trip_m[t] for t in new if t < len(self.trips))
        new_m = sum(estimated_m[t] for t in new)
        recharge_s = list(self.trip_recharge_s)
        old_total = self.energy.best_order_counted_recharge_s_scalar(recharge_s)
        for t, trip in new.items():
            trip_recharge_s = self._recharge_s(estimated_m[t], trip)
            if t < len(recharge_s):
                recharge_s[t] = trip_recharge_s
            else:
                recharge_s.append(trip_recharge_s)
        new_total = self.energy.best_order_counted_recharge_s_scalar(recharge_s)
        return (new_m - old_m) / self.energy.speed_mps + (new_total - old_total) <= 1e-9


__all__ = ["MoveKind", "SearchStats", "local_search", "total_distance_m"]
