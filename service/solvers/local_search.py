"""Deadline-aware local search on trips, and the `refine` entry point.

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

`refine_with_pyvrp` seeds PyVRP with the trips and runs it to the deadline; `refine`
picks a method.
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
from service.core.trips import order_trips, trip_distances_m, trips_mission_time_s
from service.solvers.neighbours import point_neighbours

NUM_NEIGHBOURS = 10
RANGE_GUARD_M = 1e-6
MIN_GAIN_M = 1e-7
REFINE_METHODS = ("auto", "numpy", "pyvrp")
PYVRP_FIRST_MAX_POINTS = 100  # up to this size a short budget goes to PyVRP before our search
COLD_START_MIN_S = 0.4  # below this much PyVRP time a warm start alone does better (measured)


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


def refine_with_pyvrp(
    instance: Instance,
    trips,
    deadline: float,
    seed: int = 0,
    patience_s: float | None = None,
    setup=None,
    ordered: bool = False,
) -> list[list[int]]:
    """Seed PyVRP with `trips`, run it until `deadline`; the better (mission time) of seed and
    result, ordered by `order_trips` (`ordered`: the trips already are; not done again).

    PyVRP's search stops `pyvrp_overrun_s` before the deadline, or earlier when its
    slowest pass so far would run past that (`run_pyvrp(look_ahead=True)`), or after
    `patience_s` without a better route (None: never). When too
    little time is left to set PyVRP up, the seed comes back unchanged. `setup`
    (pyvrp_adapter.PyvrpSetup) reuses an earlier run's PyVRP data and local search.
    """
    from service.solvers.pyvrp_adapter import run_pyvrp

    seed_trips = [list(t) for t in trips] if ordered else order_trips(instance, trips)
    search_deadline = pyvrp_stop(instance, deadline)
    if not pyvrp_worthwhile(instance, search_deadline):
        return seed_trips
    run = run_pyvrp(
        instance,
        search_deadline,
        seed=seed,
        initial_routes=seed_trips,
        patience_s=patience_s,
        setup=setup,
        look_ahead=True,
    )
    if run.trips is None:
        return seed_trips
    found = order_trips(instance, run.trips)
    if trips_mission_time_s(instance, found) < trips_mission_time_s(instance, seed_trips):
        return found
    return seed_trips


def pyvrp_overrun_s(n_points: int) -> float:
    """How long before the deadline PyVRP's search must stop: it checks its stop between
    iterations and then converts and checks the route. Measured from a Clarke-Wright start
    (3-6 ms runs, 8 instances each): up to 0.9 / 1.9 / 3.7 / 4.7 ms late at n = 20 / 50 /
    100 / 200. This is 1.5 / 2.25 / 3.5 ms at n = 20 / 50 / 100 and 3.5 ms from n = 100 up
    (until session 12 a flat 3.5 ms, which kept PyVRP out of a 10 ms budget at n = 20).
    Larger instances run later still (15-150 ms runs: median 2.1 / 4.2 / 7.3 ms, at most
    7.3 / 10 / 33 ms at n = 200 / 500 / 1000), but there the planner's own reserve (per
    point and a share of the budget) absorbs it: the large suite keeps every budget with
    3.5 ms, and a reserve growing with n only cost PyVRP time (0.1-0.5 % longer missions)."""
    return min(0.001 + 2.5e-5 * n_points, 0.0035)


def pyvrp_stop(instance: Instance, deadline: float) -> float:
    """When PyVRP's search must stop for its route to be back by `deadline`."""
    return deadline - pyvrp_overrun_s(instance.n_points)


def pyvrp_setup_s(n_points: int) -> float:
    """PyVRP's set-up time (data, neighbours, operators), with margin. Measured median /
    most: 0.7 / 1.3, 1.3 / 1.8, 2.3 / 3.0 and 5.0 / 5.9 ms at n = 20 / 50 / 100 / 200, ~35
    ms at n = 1000, on an idle core. Up to n = 100: 0.5 ms + 35 us per point (1.2 / 2.25 /
    4 ms); above, 1 ms + 50 us per point (the estimate at every size until session 12; the
    tighter one let PyVRP overrun 300 ms budgets at n = 1000)."""
    if n_points <= PYVRP_FIRST_MAX_POINTS:
        return 0.0005 + 3.5e-5 * n_points
    return 0.001 + 5e-5 * n_points


def pyvrp_worthwhile(instance: Instance, deadline: float) -> bool:
    """Enough time left to set PyVRP up and then search at least as long."""
    return deadline - time.perf_counter() > 2.0 * pyvrp_setup_s(instance.n_points) and not cancelled()


def refine(
    instance: Instance,
    trips,
    deadline: float,
    method: str = "auto",
    seed: int = 0,
    patience_s: float | None = None,
) -> list[list[int]]:
    """Improve feasible trips until `deadline`; returns ordered trips, never worse in mission time.

    "numpy": our local search; "pyvrp": PyVRP seeded with the trips; "auto": our local
    search to a local optimum, then PyVRP seeded with it for the time left when that
    is long enough to pay for PyVRP's set-up (with 0.4 s or more, PyVRP first runs from
    its own start for half of it, and the better route seeds the second half; up to 100
    points our search stops early enough to leave PyVRP its minimum, see
    `_local_search_deadline`). PyVRP stops early after `patience_s` without improvement
    (None: it runs to the deadline).
    """
    if method not in REFINE_METHODS:
        raise ValueError(f"unknown refine method {method!r}; choose one of {', '.join(REFINE_METHODS)}")
    if method == "pyvrp":
        return refine_with_pyvrp(instance, trips, deadline, seed, patience_s)
    improved = local_search(instance, trips, _local_search_deadline(instance, deadline, method), seed=seed)
    if method == "auto":
        setup = None
        if cold_start_pays(instance, deadline):
            from service.solvers.pyvrp_adapter import pyvrp_setup

            setup = pyvrp_setup(instance, seed)  # one set-up for both halves
            improved = _better_of_a_cold_start(instance, improved, deadline, seed, patience_s, setup)
        return refine_with_pyvrp(instance, improved, deadline, seed, patience_s, setup, ordered=True)
    return improved


def _local_search_deadline(instance: Instance, deadline: float, method: str) -> float:
    """When our local search must stop. For "auto" up to `PYVRP_FIRST_MAX_POINTS` points,
    early enough to leave PyVRP three times its set-up and its stop reserve, whenever
    PyVRP fits at all: with 10 ms at n = 50 PyVRP then gets nearly all of it (1.4-2.3 %
    shorter missions than our search's local optimum; at n = 1000 the same rule was
    worse). With long budgets our search reaches its local optimum first, as before."""
    n = instance.n_points
    if method != "auto" or n > PYVRP_FIRST_MAX_POINTS:
        return deadline
    pyvrp_from = pyvrp_stop(instance, deadline)
    if not pyvrp_worthwhile(instance, pyvrp_from):
        return deadline  # PyVRP will not run: our search has it all
    return pyvrp_from - 3.0 * pyvrp_setup_s(n)


def cold_start_pays(instance: Instance, deadline: float) -> bool:
    """Long budgets: half of PyVRP's time from its own start, then warm from the better route.

    A warm start from Clarke-Wright + local search keeps its number of trips (one trip too
    many at a corner base costs ~8 %), which PyVRP's own construction avoids; measured at
    n = 100-200 with 1 s, the two halves give 0.4-0.7 % from the best known against 0.8-1.5 %
    for the warm start alone. PyVRP's construction (~0.2 ms per point) cannot be cut short.
    """
    left_s = pyvrp_stop(instance, deadline) - time.perf_counter()
    return left_s >= max(COLD_START_MIN_S, 8 * 2.5e-4 * instance.n_points) and not cancelled()


def _better_of_a_cold_start(
    instance: Instance,
    trips: list[list[int]],
    deadline: float,
    seed: int,
    patience_s: float | None,
    setup=None,
) -> list[list[int]]:
    """PyVRP from its own start for half the time left; the better (mission time) of it and
    `trips` (ordered, as `local_search` returns them), ordered."""
    from service.solvers.pyvrp_adapter import run_pyvrp

    now = time.perf_counter()
    middle = now + (pyvrp_stop(instance, deadline) - now) / 2.0
    run = run_pyvrp(instance, middle, seed=seed, patience_s=patience_s, setup=setup, look_ahead=True)
    if run.trips is None:
        return trips
    cold = order_trips(instance, run.trips)
    return cold if trips_mission_time_s(instance, cold) < trips_mission_time_s(instance, trips) else trips


__all__ = [
    "COLD_START_MIN_S",
    "PYVRP_FIRST_MAX_POINTS",
    "REFINE_METHODS",
    "SearchStats",
    "cold_start_pays",
    "local_search",
    "pyvrp_overrun_s",
    "pyvrp_setup_s",
    "pyvrp_stop",
    "pyvrp_worthwhile",
    "refine",
    "refine_with_pyvrp",
    "total_distance_m",
]
