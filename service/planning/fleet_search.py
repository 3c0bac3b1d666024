"""The local search between a fleet's UAVs (PROBLEM.md section 7).

Move a trip to another UAV, swap two trips, split a trip in two for an idle UAV, move one point
between trips, merge two trips of one UAV into one (saving the recharge between them), fly a
trip straight from a UAV's start, and shorten one trip by the single-UAV local search (2-opt,
relocations and swaps inside it); first improvement, critical UAV (the
one finishing last) first; then kicks (random trip moves) and search again, keeping the best
(iterated local search).
"""

from __future__ import annotations

import time

import numpy as np

from service.planning.fleet_schedule import Scheduler, State, better

POINT_KICK_SHARE = 0.5  # of the kicks while the critical UAV flies one trip: its points moved


class LocalSearch(Scheduler):
    """A `Scheduler` with the search to a deadline."""

    deadline: float | None = None  # the running search's (also bounds the moves' own searches)

    def search(self, s: State, deadline: float) -> State:
        self.deadline = deadline
        best = self.key(s)
        improved = True
        while improved and time.perf_counter() < deadline:
            improved = False
            _, finish = self.cost(s)
            order = sorted(range(self.fleet.n_uavs), key=lambda u: -finish[u])
            for move in self.neighbourhoods():
                found = self._first_improvement(move(s, order), best, deadline)
                if found is not None:
                    s, best = found
                    improved = True
                    break
        return s

    def neighbourhoods(self) -> tuple:
        """The moves tried in turn, each `move(s, order)` yielding candidate states in the order
        they are tried."""
        return (
            self._moves,
            self._swaps,
            self._splits,
            self._points,
            self._merges,
            self._starts,
            self._reorders,
        )

    def iterated_search(self, s: State, deadline: float, rng: np.random.Generator) -> State:
        """`search`, then kicks (one or two trips, mostly the critical UAV's, to random UAVs that can
        fly them) each followed by `search`, to the deadline; the best state found."""
        best_s = self.search(s, deadline)
        best_c = self.key(best_s)
        n_uavs = self.fleet.n_uavs
        while time.perf_counter() < deadline and n_uavs > 1:
            t = best_s.copy()
            _, finish = self.cost(t)
            critical = max(range(n_uavs), key=lambda u: finish[u])
            single = len(t.assign[critical]) <= 1  # trip kicks cannot shorten a UAV's only trip
            if single and rng.random() < POINT_KICK_SHARE and self._point_kick(t, critical, rng):
                t = self.search(t, deadline)
                c = self.key(t)
                if better(c, best_c):
                    best_s, best_c = t, c
                continue
            for _ in range(int(rng.integers(1, 3))):
                src = critical if rng.random() < 0.7 else int(rng.integers(n_uavs))
                if not t.assign[src]:
                    continue
                pos = int(rng.integers(len(t.assign[src])))
                k = t.assign[src][pos]
                targets = [u for u in range(n_uavs) if u != src and self.can(u, t.trips[k])]
                if targets:
                    t.assign[src].pop(pos)
                    t.assign[targets[int(rng.integers(len(targets)))]].append(k)
            t = self.search(t, deadline)
            c = self.key(t)
            if better(c, best_c):
                best_s, best_c = t, c
        return best_s

    def _point_kick(self, t: State, critical: int, rng: np.random.Generator) -> bool:
        """Move 2-4 random points of the critical UAV's trips, each to its cheapest place in another
        UAV's trip that can take it; whether any moved."""
        moved = False
        for _ in range(int(rng.integers(2, 5))):
            mine = [k for k in t.assign[critical] if len(t.trips[k]) >= 2]
            if not mine:
                break
            k = mine[int(rng.integers(len(mine)))]
            trip = t.trips[k]
            idx = int(rng.integers(len(trip)))
            point = trip[idx]
            best = None
            for b in range(self.fleet.n_uavs):
                if b == critical:
                    continue
                for kb in t.assign[b]:
                    target = t.trips[kb]
                    grown = self._grown(b, target, point)
                    if grown is None:
                        continue
                    extra = self.t.path_m(self.t.xy[0], grown)[0] - self.t.path_m(self.t.xy[0], target)[0]
                    if best is None or extra < best[0]:
                        best = (extra, kb, grown)
            if best is None:
                continue
            _, kb, grown = best
            t.trips[k] = tuple(self.t.orient(list(trip[:idx] + trip[idx + 1 :])))
            t.trips[kb] = grown
            moved = True
        return moved

    def _first_improvement(self, candidates, best, deadline):
        """(state, key) of the first candidate better than `best`, or None (none, or the deadline)."""
        for t in candidates:
            if time.perf_counter() >= deadline:
                return None
            c = self.key(t)
            if better(c, best):
                return t, c
        return None

    def _moves(self, s, order):
        for a in order:
            for pos, k in enumerate(s.assign[a]):
                for b in reversed(order):
                    if b == a or not self.can(b, s.trips[k]):
                        continue
                    t = s.copy()
                    t.assign[a].pop(pos)
                    t.assign[b].append(k)
                    yield t
            if self.fleet.objective == "makespan":
                break  # only the critical UAV's trips move

    def _swaps(self, s, order):
        a = order[0]
        for pa, ka in enumerate(s.assign[a]):
            for b in order[1:]:
                for pb, kb in enumerate(s.assign[b]):
                    if not (self.can(b, s.trips[ka]) and self.can(a, s.trips[kb])):
                        continue
                    t = s.copy()
                    t.assign[a][pa], t.assign[b][pb] = kb, ka
                    yield t

    def _insert_at(self, trip: tuple[int, ...], point: int) -> int:
        """The cheapest position to insert `point` into `trip` (base at both ends)."""
        xy = self.t.xy
        nodes = np.array([0, *trip, 0])
        a, b = xy[nodes[:-1]], xy[nodes[1:]]
        p = xy[point]
        delta = np.hypot(*(a - p).T) + np.hypot(*(b - p).T) - np.hypot(*(a - b).T)
        return int(np.argmin(delta))

    def _grown(self, u: int, trip: tuple[int, ...], point: int) -> tuple[int, ...] | None:
        """`trip` with `point` at its cheapest position, oriented; None when UAV u cannot fly it."""
        pos = self._insert_at(trip, point)
        grown = tuple(self.t.orient([*trip[:pos], point, *trip[pos:]]))
        return grown if self.can(u, grown) else None

    def _points(self, s, order):
        """Move one point of the critical UAV's trips into another UAV's trip (cheapest position)."""
        a = order[0]
        for k in s.assign[a]:
            trip = s.trips[k]
            if len(trip) < 2:
                continue
            for idx, point in enumerate(trip):
                rest = tuple(self.t.orient(list(trip[:idx] + trip[idx + 1 :])))
                for b in order[1:]:
                    for kb in s.assign[b]:
                        grown = self._grown(b, s.trips[kb], point)
                        if grown is None:
                            continue
                        t = s.copy()
                        t.trips[k], t.trips[kb] = rest, grown
                        yield t

    def _splits(self, s, order):
        a = order[0]
        ids = sorted(s.assign[a], key=lambda k: -self.t.get(a, s.trips[k])[1])
        for k in ids[:3]:
            trip = s.trips[k]
            for cut in range(1, len(trip)):
                head, tail = self.t.orient(list(trip[:cut])), self.t.orient(list(trip[cut:]))
                for b in order[::-1]:
                    if not (self.can(a, tuple(head)) and self.can(b, tuple(tail))):
                        continue
                    t = s.copy()
                    t.trips[k] = tuple(head)
                    t.trips.append(tuple(tail))
                    t.assign[b].append(len(t.trips) - 1)
                    yield t

    def _merges(self, s, order):
        """Two trips of one UAV flown as one (either way round the second), when that fits its
        range: the recharge between them is saved."""
        for u in order:
            ids = s.assign[u]
            for i in range(len(ids)):
                for j in range(i + 1, len(ids)):
                    a, b = s.trips[ids[i]], s.trips[ids[j]]
                    for joined in (a + b, a + b[::-1]):
                        merged = tuple(self.t.orient(list(joined)))
                        if not self.can(u, merged):
                            continue
                        t = s.copy()
                        t.trips[ids[i]] = merged
                        t.trips[ids[j]] = ()
                        t.assign[u] = [k for k in t.assign[u] if k != ids[j]]
                        yield t

    def trip_instance(self, u: int, trip: tuple[int, ...]):
        """UAV u's single-UAV instance of one trip's points from the base (local order = the trip's)."""
        return self.fleet.uav_instance(u, trip, with_start=False)

    def _reorders(self, s, order):
        """One base trip flown in a shorter order (`service.solvers.local_search` on that UAV's
        instance of the trip), critical UAV first; trips found locally optimal are remembered."""
        from service.solvers.local_search import local_search

        optimal = self.__dict__.setdefault("_optimal_trips", set())
        for u in order:
            for k in s.assign[u]:
                trip = s.trips[k]
                if len(trip) < 3 or (u, trip) in optimal:
                    continue
                instance = self.trip_instance(u, trip)
                found = local_search(instance, [list(range(1, len(trip) + 1))], deadline=self.deadline)
                shorter = tuple(self.t.orient([trip[i - 1] for t in found for i in t]))
                if self.deadline is not None and time.perf_counter() >= self.deadline:
                    return  # cut short: not known to be optimal
                optimal.add((u, trip))
                if len(found) != 1 or shorter == trip or not self.can(u, shorter):
                    continue
                optimal.add((u, shorter))
                t = s.copy()
                t.trips[k] = shorter
                yield t

    def _starts(self, s, order):
        """A UAV with a start flies another trip straight from it (after its committed points, which
        stay first), the trip it flew from there going back to the base's; or flies home from its
        start (after its committed points) and that trip from the base."""
        for u in order:
            if not self.has_start[u]:
                continue
            head = self.committed[u]
            current = s.first[u]
            tail = s.trips[current][len(head) :] if current is not None else ()
            for v in order:
                for pos, k in enumerate(s.assign[v]):
                    for trip in (s.trips[k], s.trips[k][::-1]):
                        flown = head + tuple(trip)
                        if not self.can(u, flown, True):
                            continue
                        t = s.copy()
                        t.assign[v].pop(pos)
                        t.trips[k] = flown
                        t.first[u] = k
                        if tail:
                            self._back_to_base(t, u, current, tail)
                        elif current is not None:
                            t.trips[current] = ()
                        yield t
            if tail:
                t = s.copy()
                if head:
                    t.trips[current] = head
                    t.trips.append(())
                    self._back_to_base(t, u, len(t.trips) - 1, tail)
                else:
                    t.first[u] = None
                    self._back_to_base(t, u, current, tail)
                yield t

    def _back_to_base(self, t, u: int, k: int, points) -> None:
        """Trip k becomes `points` flown from the base by UAV u."""
        t.trips[k] = tuple(self.t.orient(list(points)))
        t.assign[u].append(k)
