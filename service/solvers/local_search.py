"""Deadline-aware local search on trips.

`local_search` is a granular first-node / best-move search in plain Python: for each
point u on a work queue and each of its k nearest points v it evaluates

- relocate u next to v (before or after; within a trip or between trips, or u alone),
- swap u and v,
- 2-opt inside a trip and the four 2-opt* tail exchanges between two trips that
  create the arc (u, v),

applies the best improving move, and re-queues the points whose arcs changed. Lengths
come from per-trip prefix sums, so a move costs O(1) to evaluate and O(trip) to apply.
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

NUM_NEIGHBOURS = 10
RANGE_GUARD_M = 1e-6
MIN_GAIN_M = 1e-7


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


class _Search:
    def __init__(self, instance: Instance, trips, k: int, mission_time_check: bool, seed: int):
        coords = instance.coords_m
        self.x = coords[:, 0].tolist()
        self.y = coords[:, 1].tolist()
        self.d0 = instance.depot_distance_m.tolist()
        self.limit = instance.max_trip_distance_m
        self.grow_limit = self.limit - RANGE_GUARD_M
        n = instance.n_points
        self.n = n
        self.deadline = math.inf  # set by run()
        self.trips = [list(map(int, t)) for t in trips if len(t)]
        self.tid = [0] * (n + 1)
        self.pos = [0] * (n + 1)
        self.dprev = [0.0] * (n + 1)  # length of the arc into each point, and out of it
        self.dnext = [0.0] * (n + 1)
        self.cum: list[list[float]] = []
        self.tlen: list[float] = []
        for t in range(len(self.trips)):
            self.cum.append([])
            self.tlen.append(0.0)
            self._refresh(t)
        nearest = point_neighbours(instance, k) + 1
        self.near = [[]] + nearest.tolist()
        gap = coords[nearest] - coords[1:, None, :]
        self.near_m = [[]] + np.hypot(gap[..., 0], gap[..., 1]).tolist()
        self.stats = SearchStats()
        self.rng = random.Random(seed)
        self.check = mission_time_check
        if mission_time_check:
            self.energy = instance.energy
            self.harvest = self.energy.approach_harvest_j(instance.depot_distance_m).tolist()
            self.rate = instance.hover_charge_rate_w
            self.thover = [self._hover(self.tlen[t], self.trips[t]) for t in range(len(self.trips))]

    # --- state -----------------------------------------------------------------
    def _refresh(self, t: int) -> None:
        trip = self.trips[t]
        x, y, tid, pos, dprev, dnext = self.x, self.y, self.tid, self.pos, self.dprev, self.dnext
        cum = []
        total = 0.0
        prev = 0
        for i, p in enumerate(trip):
            leg = math.hypot(x[p] - x[prev], y[p] - y[prev])
            total += leg
            cum.append(total)
            tid[p] = t
            pos[p] = i
            dprev[p] = leg
            dnext[prev] = leg
            prev = p
        dnext[prev] = self.d0[prev]
        dnext[0] = 0.0
        self.cum[t] = cum
        self.tlen[t] = total + self.d0[prev] if trip else 0.0

    def _hover(self, length: float, trip) -> float:
        if not trip:
            return 0.0
        gain = max(self.harvest[trip[0]], self.harvest[trip[-1]])
        return self.energy.recharge_s_scalar(length, gain, self.rate)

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
        moves = self._moves(u)
        if not moves:
            return None
        moves.sort(key=lambda m: m[0])
        for tried, move in enumerate(moves):
            # under a charge-power cap a move can be undone for mission time, and trying a
            # node's dozens of moves took up to 3 ms at n = 100: the deadline is checked here too
            if tried and time.perf_counter() >= self.deadline:
                return None
            touched = self._apply(move)
            if touched is not None:
                return touched
        return None

    def _moves(self, u: int) -> list:
        """Every improving, range-respecting move that puts u next to one of its neighbours."""
        X, Y, hyp = self.x, self.y, math.hypot
        trips, tid, pos, cum, tlen, d0 = self.trips, self.tid, self.pos, self.cum, self.tlen, self.d0
        dprev, dnext = self.dprev, self.dnext
        grow = self.grow_limit
        gain = -MIN_GAIN_M
        ta = tid[u]
        A = trips[ta]
        iu = pos[u]
        la = len(A)
        pu = A[iu - 1] if iu else 0
        nu = A[iu + 1] if iu + 1 < la else 0
        xu, yu, xpu, ypu, xnu, ynu = X[u], Y[u], X[pu], Y[pu], X[nu], Y[nu]
        d_pu_u = dprev[u]
        d_u_nu = dnext[u]
        remove_gain = hyp(xpu - xnu, ypu - ynu) - d_pu_u - d_u_nu  # A's change without u (<= 0)
        len_a = tlen[ta]
        pre_u = cum[ta][iu]  # depot .. u along A
        suf_u = len_a - pre_u  # u .. depot along A
        pre_pu = pre_u - d_pu_u
        suf_nu = suf_u - d_u_nu
        moves = []
        delta = remove_gain + 2.0 * d0[u]  # u alone in a new trip
        if delta < gain and la > 1:
            moves.append((delta, "alone", u, 0, ((ta, len_a + remove_gain), (-1, 2.0 * d0[u]))))
        for v, d_u_v in zip(self.near[u], self.near_m[u]):
            tb = tid[v]
            B = trips[tb]
            iv = pos[v]
            lb = len(B)
            pv = B[iv - 1] if iv else 0
            nv = B[iv + 1] if iv + 1 < lb else 0
            d_pv_v = dprev[v]
            d_v_nv = dnext[v]
            xv, yv, xpv, ypv, xnv, ynv = X[v], Y[v], X[pv], Y[pv], X[nv], Y[nv]
            if ta != tb:
                len_b = tlen[tb]
                d_u_nv = hyp(xu - xnv, yu - ynv)
                d_pv_u = hyp(xpv - xu, ypv - yu)
                # relocate u after v (between v and nv), before v (between pv and v)
                ins = d_u_v + d_u_nv - d_v_nv
                delta = remove_gain + ins
                if delta < gain and len_b + ins <= grow:
                    moves.append((delta, "after", u, v, ((ta, len_a + remove_gain), (tb, len_b + ins))))
                ins = d_pv_u + d_u_v - d_pv_v
                delta = remove_gain + ins
                if delta < gain and len_b + ins <= grow:
                    moves.append((delta, "before", u, v, ((ta, len_a + remove_gain), (tb, len_b + ins))))
                # swap u and v
                da = hyp(xpu - xv, ypu - yv) + hyp(xv - xnu, yv - ynu) - d_pu_u - d_u_nu
                db = d_pv_u + d_u_nv - d_pv_v - d_v_nv
                delta = da + db
                if delta < gain and (da <= 0 or len_a + da <= grow) and (db <= 0 or len_b + db <= grow):
                    moves.append((delta, "swap", u, v, ((ta, len_a + da), (tb, len_b + db))))
                # 2-opt* creating the arc (u, v); new lengths from prefix / suffix sums
                pre_v = cum[tb][iv]
                suf_v = len_b - pre_v
                pre_pv = pre_v - d_pv_v
                suf_nv = suf_v - d_v_nv
                old = len_a + len_b
                for tag, new_a, new_b in (
                    ("ta", pre_u + d_u_v + suf_v, pre_pv + hyp(xpv - xnu, ypv - ynu) + suf_nu),
                    ("tb", pre_u + d_u_v + pre_v, suf_nu + hyp(xnu - xnv, ynu - ynv) + suf_nv),
                    ("tc", pre_v + d_u_v + suf_u, pre_pu + hyp(xpu - xnv, ypu - ynv) + suf_nv),
                    ("td", pre_pu + hyp(xpu - xpv, ypu - ypv) + pre_pv, suf_u + d_u_v + suf_v),
                ):
                    delta = new_a + new_b - old
                    if (
                        delta < gain
                        and (new_a <= len_a or new_a <= grow)
                        and (new_b <= len_b or new_b <= grow)
                    ):
                        moves.append((delta, tag, u, v, ((ta, new_a), (tb, new_b))))
                continue
            # same trip: relocate, swap, 2-opt; an improving move shortens the trip
            if v != pu:
                delta = remove_gain + d_u_v + hyp(xu - xnv, yu - ynv) - d_v_nv
                if delta < gain:
                    moves.append((delta, "after", u, v, ((ta, len_a + delta),)))
            if v != nu:
                delta = remove_gain + hyp(xpv - xu, ypv - yu) + d_u_v - d_pv_v
                if delta < gain:
                    moves.append((delta, "before", u, v, ((ta, len_a + delta),)))
            if iu < iv:
                a, b, pa, na, pb, nb = u, v, pu, nu, pv, nv
            else:
                a, b, pa, na, pb, nb = v, u, pv, nv, pu, nu
            if na == b:
                continue
            xa, ya, xb, yb = X[a], Y[a], X[b], Y[b]
            xpa, ypa, xna, yna, xpb, ypb, xnb, ynb = X[pa], Y[pa], X[na], Y[na], X[pb], Y[pb], X[nb], Y[nb]
            d_pa_a, d_a_na, d_pb_b, d_b_nb = dprev[a], dnext[a], dprev[b], dnext[b]
            delta = (
                hyp(xpa - xb, ypa - yb) + hyp(xb - xna, yb - yna) + hyp(xpb - xa, ypb - ya) + hyp(xa - xnb, ya - ynb)
                - d_pa_a - d_a_na - d_pb_b - d_b_nb
            )  # fmt: skip
            if delta < gain:
                moves.append((delta, "swap", u, v, ((ta, len_a + delta),)))
            # 2-opt: reverse a+1..b (new arcs (a,b), (na,nb)) or a..b-1 (new arcs (pa,pb), (a,b))
            delta = d_u_v + hyp(xna - xnb, yna - ynb) - d_a_na - d_b_nb
            if delta < gain:
                moves.append((delta, "rev_after", a, b, ((ta, len_a + delta),)))
            delta = hyp(xpa - xpb, ypa - ypb) + d_u_v - d_pa_a - d_pb_b
            if delta < gain:
                moves.append((delta, "rev_before", a, b, ((ta, len_a + delta),)))
        return moves

    def _apply(self, move):
        """Apply a move if it passes the checks; return the points to re-queue, or None."""
        _, tag, u, v, lengths = move
        trips, tid, pos = self.trips, self.tid, self.pos
        ta = tid[u]
        tb = tid[v] if v else -1
        A = trips[ta]
        B = trips[tb] if tb >= 0 else None
        iu = pos[u]
        iv = pos[v] if v else 0
        touched = {u, v}
        touched.update(A[max(iu - 1, 0) : iu + 2])
        if B is not None:
            touched.update(B[max(iv - 1, 0) : iv + 2])
        if tag == "alone":
            new = {ta: A[:iu] + A[iu + 1 :], len(trips): [u]}
        elif ta != tb:
            if tag == "after":
                new = {ta: A[:iu] + A[iu + 1 :], tb: B[: iv + 1] + [u] + B[iv + 1 :]}
            elif tag == "before":
                new = {ta: A[:iu] + A[iu + 1 :], tb: B[:iv] + [u] + B[iv:]}
            elif tag == "swap":
                new = {ta: A[:iu] + [v] + A[iu + 1 :], tb: B[:iv] + [u] + B[iv + 1 :]}
            elif tag == "ta":
                new = {ta: A[: iu + 1] + B[iv:], tb: B[:iv] + A[iu + 1 :]}
            elif tag == "tb":
                new = {ta: A[: iu + 1] + B[iv::-1], tb: A[:iu:-1] + B[iv + 1 :]}
            elif tag == "tc":
                new = {ta: B[: iv + 1] + A[iu:], tb: A[:iu] + B[iv + 1 :]}
            else:  # "td"
                new = {ta: A[:iu] + B[:iv][::-1], tb: A[iu:][::-1] + B[iv:]}
        else:
            trip = list(A)
            if tag in ("after", "before"):
                trip.pop(iu)
                j = trip.index(v)
                trip.insert(j + 1 if tag == "after" else j, u)
            elif tag == "swap":
                trip[iu], trip[iv] = v, u
            else:
                i, j = (iu, iv) if tag == "rev_after" else (iu - 1, iv - 1)
                trip[i + 1 : j + 1] = trip[i + 1 : j + 1][::-1]
            new = {ta: trip}
        if self.check and not self._mission_time_ok(new, lengths):
            self.stats.rejected_by_mission_time += 1
            return None
        old = {t: trips[t] for t in new if t < len(trips)}
        old_len = {t: self.tlen[t] for t in old}
        for t, trip in new.items():
            if t == len(trips):
                trips.append(trip)
                self.cum.append([])
                self.tlen.append(0.0)
                if self.check:
                    self.thover.append(0.0)
            else:
                trips[t] = trip
            self._refresh(t)
        if any(self.tlen[t] > self.limit and self.tlen[t] > old_len.get(t, 0.0) for t in new):
            for t in new:  # rounding pushed a trip past R: undo
                trips[t] = old.get(t, [])
                self._refresh(t)
            return None
        if self.check:
            for t in new:
                self.thover[t] = self._hover(self.tlen[t], trips[t])
        for trip in new.values():
            if trip:
                touched.add(trip[0])
                touched.add(trip[-1])
        return touched

    def _mission_time_ok(self, new: dict, lengths) -> bool:
        """Mission time (oriented, longest hover flown last) does not grow with this move."""
        est = {(len(self.trips) if t < 0 else t): length for t, length in lengths}
        old_dist = sum(self.tlen[t] for t in new if t < len(self.trips))
        new_dist = sum(est[t] for t in new)
        hover = list(self.thover)
        old_total = self.energy.best_order_counted_recharge_s_scalar(hover)
        for t, trip in new.items():
            h = self._hover(est[t], trip)
            if t < len(hover):
                hover[t] = h
            else:
                hover.append(h)
        new_total = self.energy.best_order_counted_recharge_s_scalar(hover)
        return (new_dist - old_dist) / self.energy.speed_mps + (new_total - old_total) <= 1e-9


def total_distance_m(instance: Instance, trips) -> float:
    return float(trip_distances_m(instance, trips).sum()) if len(trips) else 0.0


__all__ = ["SearchStats", "local_search", "total_distance_m"]
