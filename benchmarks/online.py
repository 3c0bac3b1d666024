"""`uav-route bench --suite online`: a simulated mission in which task points arrive and are cancelled
while the UAV flies, re-planned from the UAV's current state at every event.

A mission (`make_scenario`, seeded): n_total points uniform in a 7 km square, the base at the
centre, a hover time per point uniform in [0, hover_max_s]. A share of the points (`known_fraction`)
is known at t = 0; the others arrive as a Poisson stream over the mission's expected duration T
(the Clarke-Wright mission time of all the points from the base): given their number, their
arrival times are uniform in [0, T] (a Poisson process conditioned on its count). A share
(`cancel_fraction`) of the known points is cancelled, each at a time uniform between 0 and its
visit time in the Clarke-Wright plan of the known points (so "before being visited" by that plan;
a policy that reached it earlier has served it: a late cancellation, a no-op).

The UAV flies its current plan (`Plan`: the evaluator's legs as a timeline of fly / task hover /
charge / idle segments). Its state at time t (`Plan.state_at`): position interpolated along the
leg; energy interpolated along the leg with the evaluator's rules (P(V)/V per metre; on a final
leg also the approach harvest E_fly(d) - E_fly(r) of the metres flown so far, capped at full),
linear over a task hover at P(0), and at the base the hover charge rate
(`instance.hover_charge_rate_w`) up to full. The state is continuous across re-plans: the new
plan departs with exactly that position and soc.

Rules of the simulated UAV:

- It does not turn around mid-leg: the point it is flying to (or hovering at, with the hover
  time left as that point's `hover_s`) is `committed`. The one exception is a cancellation of
  that very point: the UAV is diverted from where it is.
- A point is visited when its task hover ends; a cancellation during the hover stops it.
- At the base it charges; a plan may start with "go home first" ([-1, 0, ...]).

Policies:

- `replan`: at every arrival and cancellation it posts its state to the planner (the service's
  `auto` at the budget) with every point not yet visited.
- `replan-trip`: the same, but the rest of the trip in flight is committed too (the UAV finishes
  the trip it is on; new points join later trips, which are re-planned at every event).
- `replan-best`: as `replan`, but it adopts the service's plan only when that ends earlier than
  its old plan repaired (a cancelled point dropped; an arrival inserted where it adds least,
  or as a trip of its own at the end); the repair is checked and costed by the evaluator.
- `replan-incumbent`: as `replan`, but it sends its old route from here as `incumbent`
  (`PlanOptions.incumbent`, the API's `incumbent`); the service repairs it (inserts what it
  misses) and answers with the better of it and the new plan: `replan-best` done by the service.
- `naive`: it finishes its current plan; arrivals wait in a queue until it is home (or are planned
  at once when it idles at the base); a cancelled point is skipped (dropped from the route, the
  rest flown as it was, no planner call).

The mission time is the clock when the last served point is visited and the UAV is home. The
clairvoyant bound: PyVRP (`--clairvoyant-ms`, default 10 s) on every point that is never cancelled,
all known at t = 0 at the base with a full battery, release times ignored: a lower bound on any
policy's mission (up to PyVRP's own gap to the optimum), not a feasible online plan.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SIDE_M = 7000.0
ONLINE_SEED = 20261217
DEFAULTS = {
    "missions": 20,
    "n_min": 50,
    "n_max": 200,
    "budget_ms": 100.0,
    "known_fraction": 0.4,
    "cancel_fraction": 0.1,
    "hover_max_s": 30.0,
    "clairvoyant_ms": 10000.0,
}
EPS_S = 1e-9
POLICIES = ("replan", "replan-trip", "replan-best", "replan-incumbent", "naive")
LABELS = {
    "replan": "re-plan",
    "replan-trip": "trip kept",
    "replan-best": "best of new and old",
    "replan-incumbent": "service keeps the better (incumbent)",
    "naive": "naive",
}


# --- the scenario ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """Points 1..N (global ids; row i-1 of the arrays): where, hover time, release, cancellation."""

    seed: int
    base: np.ndarray  # (2,)
    coords: np.ndarray  # (N, 2)
    hover_s: np.ndarray  # (N,)
    release_s: np.ndarray  # (N,), 0 for the points known at t = 0
    cancel_s: np.ndarray  # (N,), inf for the points never cancelled
    horizon_s: float  # the expected mission duration T the arrivals are spread over

    @property
    def n_total(self) -> int:
        return len(self.coords)

    @property
    def known(self) -> list[int]:
        return [int(i) + 1 for i in np.flatnonzero(self.release_s <= 0.0)]

    @property
    def never_cancelled(self) -> list[int]:
        return [int(i) + 1 for i in np.flatnonzero(~np.isfinite(self.cancel_s))]

    def events(self) -> list[tuple[float, str, int]]:
        """(time, "arrival" | "cancel", point) in time order (arrivals first at equal times)."""
        out = [
            (float(self.release_s[i]), "arrival", int(i) + 1) for i in np.flatnonzero(self.release_s > 0.0)
        ]
        out += [
            (float(self.cancel_s[i]), "cancel", int(i) + 1)
            for i in np.flatnonzero(np.isfinite(self.cancel_s))
        ]
        return sorted(out, key=lambda e: (e[0], e[1] != "arrival", e[2]))


def build_instance(base, coords, hover_s, start=None):
    from service.core.instance import Instance

    hover = np.asarray(hover_s, dtype=np.float64)
    return Instance.build(
        base, coords, hover_s=hover if hover.any() else None, start=start, max_points=max(1000, len(coords))
    )


def make_scenario(
    seed: int,
    n_total: int,
    known_fraction: float = DEFAULTS["known_fraction"],
    cancel_fraction: float = DEFAULTS["cancel_fraction"],
    hover_max_s: float = DEFAULTS["hover_max_s"],
    side_m: float = SIDE_M,
    n_known: int | None = None,
    n_cancel: int | None = None,
) -> Scenario:
    from service.solvers.clarke_wright import solve_clarke_wright

    rng = np.random.default_rng([ONLINE_SEED, seed, n_total])
    coords = rng.uniform(0.0, side_m, (n_total, 2))
    base = np.array([side_m / 2, side_m / 2])
    hover = rng.uniform(0.0, hover_max_s, n_total) if hover_max_s > 0 else np.zeros(n_total)
    k = int(round(known_fraction * n_total)) if n_known is None else int(n_known)
    k = min(max(k, 1), n_total)
    full = build_instance(base, coords, hover)
    horizon = float(evaluate(full, solve_clarke_wright(full)).mission_time_s)
    release = np.zeros(n_total)
    release[k:] = np.sort(rng.uniform(0.0, horizon, n_total - k))
    cancel = np.full(n_total, np.inf)
    n_c = int(round(cancel_fraction * k)) if n_cancel is None else int(n_cancel)
    if n_c:
        known = build_instance(base, coords[:k], hover[:k])
        plan = Plan.from_route(known, solve_clarke_wright(known), list(range(0, k + 1)), 0.0)
        chosen = rng.choice(k, size=min(n_c, k), replace=False)
        for i in chosen:
            cancel[i] = float(rng.uniform(0.0, plan.visit_s[int(i) + 1]))
    return Scenario(seed, base, coords, hover, release, cancel, horizon)


def evaluate(instance, route):
    from service.core.evaluate import evaluate_route

    return evaluate_route(instance, route)


# --- the timeline of one plan ------------------------------------------------------------------


@dataclass
class Segment:
    kind: str  # "fly" | "hover" | "charge" | "idle"
    t0: float
    t1: float
    node: int  # global id flown to / hovered at; 0: the base
    xy0: np.ndarray
    xy1: np.ndarray
    e0: float  # energy (J) at t0
    e1: float  # energy (J) at t1 (idle: at t0)
    final: bool = False  # a leg into the base (approach harvest)
    leg: int = -1  # the leg of the route (fly, hover, charge after it)


@dataclass
class UavState:
    t: float
    xy: np.ndarray
    energy_j: float
    soc: float
    kind: str
    target: int  # the point flown to or hovered at (0: none)
    hover_left_s: float
    remaining: list[int]  # the plan's global nodes after the current leg (0s between trips)


@dataclass
class Plan:
    """A route (global nodes, the first the start or the base) as a timeline from t_start."""

    t_start: float
    route: list[int]  # global ids; -1 the start
    segments: list[Segment]
    visit_s: dict[int, float]  # global id -> when its task hover ends
    end_s: float  # home after the last leg
    energy: object  # the EnergyModel
    instance: object = None  # what was evaluated (None: straight home, no point left)
    local_route: list[int] = field(default_factory=list)

    @classmethod
    def from_route(cls, instance, route, to_global, t_start: float) -> Plan:
        """The evaluator's legs of `route` (local indices; to_global[local] = global id, -1 kept)."""
        ev = evaluate(instance, route)
        legs = ev.legs
        em = instance.energy
        e_full = em.battery_j
        positions = np.vstack([instance.coords_m, instance.start_position_m[None, :]])
        hover = instance.hover_s if instance.hover_s is not None else np.zeros(instance.n_points + 1)
        g = [-1 if r == -1 else int(to_global[r]) for r in route]
        segs, visits, t = [], {}, t_start
        trip = 0
        for k in range(len(route) - 1):
            a, b = int(legs.from_node[k]), int(legs.to_node[k])
            xy0, xy1 = positions[a], positions[b]
            t1 = t + float(legs.flight_s[k])
            segs.append(
                Segment("fly", t, t1, g[k + 1], xy0, xy1, legs.soc_depart[k] * e_full,
                        legs.soc_arrive[k] * e_full, final=b == 0, leg=k)
            )  # fmt: skip
            t = t1
            if b != 0:
                h = float(hover[b])
                e_after = legs.soc_depart[k + 1] * e_full
                segs.append(
                    Segment(
                        "hover", t, t + h, g[k + 1], xy1, xy1, legs.soc_arrive[k] * e_full, e_after, leg=k
                    )
                )
                t += h
                visits[g[k + 1]] = t
            elif k < len(route) - 2:
                c = float(ev.trips[trip].hover_charge_s)
                segs.append(
                    Segment("charge", t, t + c, 0, xy1, xy1, legs.soc_arrive[k] * e_full, e_full, leg=k)
                )
                t += c
                trip += 1
        last = legs.soc_arrive[-1] * e_full
        base = instance.coords_m[0]
        segs.append(Segment("idle", t, math.inf, 0, base, base, last, last, leg=len(route) - 2))
        return cls(t_start, g, segs, visits, t, em, instance, [int(r) for r in route])

    @classmethod
    def home(cls, xy, energy_j: float, base, energy_model, t_start: float) -> Plan:
        """No point left: fly straight home from `xy` (the final-leg rules), then idle."""
        d = float(np.hypot(*(np.asarray(base) - xy)))
        t1 = t_start + float(energy_model.flight_time_s(d))
        e1 = min(energy_model.battery_j, energy_j - float(energy_model.flight_energy_j(d))
                 + float(energy_model.approach_harvest_j(d)))  # fmt: skip
        base = np.asarray(base, dtype=np.float64)
        segs = [
            Segment("fly", t_start, t1, 0, np.asarray(xy), base, energy_j, e1, final=True, leg=0),
            Segment("idle", t1, math.inf, 0, base, base, e1, e1, leg=0),
        ]
        return cls(t_start, [-1, 0], segs, {}, t1, energy_model)

    def segment_at(self, t: float) -> Segment:
        for seg in self.segments:
            if seg.t0 - EPS_S <= t < seg.t1 - EPS_S or seg.kind == "idle":
                return seg
        return self.segments[-1]

    def energy_at(self, seg: Segment, t: float) -> float:
        em = self.energy
        e_full = em.battery_j
        dt = min(max(t - seg.t0, 0.0), seg.t1 - seg.t0)
        if seg.kind == "fly":
            d = float(np.hypot(*(seg.xy1 - seg.xy0)))
            flown = min(d, em.speed_mps * dt)
            e = seg.e0 - float(em.flight_energy_j(flown))
            if seg.final:
                e += float(em.approach_harvest_j(d)) - float(em.approach_harvest_j(d - flown))
                e = min(e, e_full)
            return e
        if seg.kind == "hover":
            frac = dt / (seg.t1 - seg.t0) if seg.t1 > seg.t0 else 1.0
            return seg.e0 + (seg.e1 - seg.e0) * frac
        rate = em.hover_charge_rate_w
        return min(e_full, seg.e0 + rate * (t - seg.t0 if seg.kind == "idle" else dt))

    def state_at(self, t: float) -> UavState:
        seg = self.segment_at(t)
        e = self.energy_at(seg, t)
        if seg.kind == "fly":
            d_t = seg.t1 - seg.t0
            frac = min(max((t - seg.t0) / d_t, 0.0), 1.0) if d_t > 0 else 1.0
            xy = seg.xy0 + (seg.xy1 - seg.xy0) * frac
        else:
            xy = seg.xy0.copy()
        target = seg.node if seg.kind in ("fly", "hover") and seg.node > 0 else 0
        hover_left = max(0.0, seg.t1 - t) if seg.kind == "hover" else 0.0
        remaining = [n for n in self.route[seg.leg + 2 :]] if seg.kind != "idle" else []
        return UavState(t, np.asarray(xy, dtype=np.float64), e, min(1.0, e / self.energy.battery_j),
                        seg.kind, target, hover_left, remaining)  # fmt: skip

    def visited_by(self, t: float) -> set[int]:
        return {g for g, done in self.visit_s.items() if done <= t + EPS_S}


# --- the simulator ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """One planning request: the base, the points (local order: committed first), their hovers,
    the start (None: at the base, full) with the committed local indices."""

    base: np.ndarray
    coords: np.ndarray
    hover_s: np.ndarray
    start_xy: np.ndarray | None
    soc: float
    committed: tuple[int, ...]
    global_ids: list[int]  # local index i (1-based) -> global_ids[i - 1]

    def instance(self):
        from service.core.start import StartState

        start = None
        if self.start_xy is not None:
            start = StartState.at(self.start_xy[0], self.start_xy[1], self.soc, committed=self.committed)
        return build_instance(self.base, self.coords, self.hover_s, start)


@dataclass(frozen=True)
class PlanCall:
    """A planner's answer: the route (local indices), the caller's wall time around the call, the
    planner's own compute time, the CPU time of the process (nan: not measured), a fallback."""

    route: list[int]
    wall_ms: float
    fallback: bool = False
    compute_ms: float = math.nan
    cpu_ms: float = math.nan


PlanFn = Callable[[Problem], PlanCall]


@dataclass
class Replan:
    t: float
    kind: str  # "start" | "arrival" | "cancel" | "home" (naive: its plan is done) | "drop" | "idle"
    point: int
    n_points: int
    committed: tuple[int, ...]
    xy: np.ndarray
    soc: float
    old_energy_j: float  # the old plan's energy at t (continuity)
    new_energy_j: float  # the new plan's departure energy
    old_xy: np.ndarray
    new_xy: np.ndarray
    wall_ms: float  # nan when no planner call (naive drops)
    cpu_ms: float
    fallback: bool
    planned: bool  # a planner call
    plan: Plan
    kept_old: bool = False  # `replan-best`: the old plan (repaired) ended earlier than the new one


@dataclass
class Mission:
    policy: str
    scenario: Scenario
    mission_s: float
    replans: list[Replan]
    visited: dict[int, float]  # global id -> visit time
    cancelled: set[int]  # cancellations that took effect (before the visit)
    late_cancels: int
    plans: list[Plan]

    @property
    def planner_calls(self) -> list[Replan]:
        return [r for r in self.replans if r.planned and r.kind != "start"]


def simulate(scenario: Scenario, policy: str, plan_fn: PlanFn) -> Mission:
    """Fly the mission under `policy` ("replan" or "naive"); every plan passes the evaluator."""
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    from service.core.charging import ChargerParams
    from service.core.energy import EnergyModel
    from service.core.uav import UavParams

    energy_model = EnergyModel(UavParams(), ChargerParams())
    e_full = energy_model.battery_j
    visited: dict[int, float] = {}
    cancelled: set[int] = set()
    queue: list[int] = []  # naive: arrivals not yet planned
    replans: list[Replan] = []
    plans: list[Plan] = []
    late = 0

    def make_problem(state: UavState | None, points: list[int], commits: list[int]) -> Problem:
        ids = list(commits) + sorted(p for p in points if p not in commits)
        idx = np.array(ids) - 1
        hover = scenario.hover_s[idx].copy()
        if state is None:
            return Problem(scenario.base, scenario.coords[idx], hover, None, 1.0, (), ids)
        if commits and state.kind == "hover" and state.target == commits[0]:
            hover[0] = state.hover_left_s
        local = tuple(range(1, len(commits) + 1))
        return Problem(scenario.base, scenario.coords[idx], hover, state.xy, state.soc, local, ids)

    def commits_for(plan: Plan, state: UavState) -> list[int]:
        """The point flown to or hovered at; `replan-trip`: and the rest of the trip in flight."""
        out = [state.target] if state.target and state.target not in cancelled else []
        if policy == "replan-trip" and state.kind in ("fly", "hover") and state.target:
            for n in state.remaining:
                if n == 0:
                    break
                if n not in visited and n not in cancelled:
                    out.append(n)
        return out

    def adopt(t, kind, point, state, problem, route, call: PlanCall | None):
        if problem is None:
            plan = Plan.home(state.xy, state.energy_j, scenario.base, energy_model, t)
            new_e, new_xy, n_pts, committed = state.energy_j, state.xy, 0, ()
        else:
            instance = problem.instance()
            plan = Plan.from_route(instance, route, [0, *problem.global_ids], t)
            new_e, new_xy = plan.segments[0].e0, plan.segments[0].xy0
            n_pts, committed = (
                len(problem.global_ids),
                tuple(problem.global_ids[c - 1] for c in problem.committed),
            )
        old_e = state.energy_j if state is not None else e_full
        old_xy = state.xy if state is not None else scenario.base
        replans.append(Replan(t, kind, point, n_pts, committed, new_xy, new_e / e_full, old_e, new_e,
                              old_xy, new_xy, call.wall_ms if call else math.nan,
                              call.cpu_ms if call else math.nan, bool(call and call.fallback),
                              call is not None, plan))  # fmt: skip
        plans.append(plan)
        return plan

    def call_planner(t, kind, point, state, points, commits):
        if not points and not commits:
            return adopt(t, kind, point, state, None, None, None)
        problem = make_problem(state, points, commits)
        incumbent = None
        if policy == "replan-incumbent" and state is not None and kind in ("arrival", "cancel"):
            incumbent = incumbent_route(state, commits[0] if commits else 0, scenario, problem, point, kind)
        call = plan_fn(problem, incumbent) if incumbent is not None else plan_fn(problem)
        if policy == "replan-best" and kind in ("arrival", "cancel"):
            commit = commits[0] if commits else 0
            repaired = repair(state, commit, scenario, remove=point if kind == "cancel" else None,
                              insert=point if kind == "arrival" else None)  # fmt: skip
            new = Plan.from_route(problem.instance(), call.route, [0, *problem.global_ids], t)
            if repaired is not None:
                old_problem, old_route = repaired
                old = Plan.from_route(old_problem.instance(), old_route, [0, *old_problem.global_ids], t)
                if old.end_s < new.end_s - 1e-9:
                    adopted = adopt(t, kind, point, state, old_problem, old_route, call)
                    replans[-1].kept_old = True
                    return adopted
        return adopt(t, kind, point, state, problem, call.route, call)

    def advance(plan: Plan, t: float) -> None:
        for g, done in plan.visit_s.items():
            if done <= t + EPS_S and g not in visited and g not in cancelled:
                visited[g] = done

    def open_points(plan: Plan, state: UavState) -> list[int]:
        """The plan's points not yet visited (the target included)."""
        pts = [n for n in state.remaining if n > 0]
        if state.target:
            pts.append(state.target)
        return [p for p in dict.fromkeys(pts) if p not in visited and p not in cancelled]

    plan = call_planner(0.0, "start", 0, None, scenario.known, [])
    for t, kind, point in scenario.events():
        if policy == "naive":  # finish the plan, then plan the queue from the base
            while queue and plan.end_s <= t:
                advance(plan, plan.end_s)
                state = plan.state_at(plan.end_s)
                plan = call_planner(plan.end_s, "home", 0, state, list(queue), [])
                queue.clear()
        advance(plan, t)
        state = plan.state_at(t)
        if kind == "arrival":
            idle = state.kind == "idle"
            if policy != "naive" or idle:
                commits = commits_for(plan, state)
                points = [p for p in open_points(plan, state) if p not in commits] + [point]
                if policy == "naive":
                    points += queue
                    queue.clear()
                plan = call_planner(
                    t, "arrival" if policy != "naive" else "idle", point, state, points, commits
                )
            else:
                queue.append(point)
            continue
        # a cancellation
        if point in visited:
            late += 1
            continue
        if point in queue:
            queue.remove(point)
            cancelled.add(point)
            continue
        in_plan = point in open_points(plan, state)
        cancelled.add(point)
        if not in_plan:
            continue  # not in this policy's plan (never: cancellations are of known points)
        if policy != "naive":
            commits = commits_for(plan, state)
            points = [p for p in open_points(plan, state) if p not in commits]
            plan = call_planner(t, "cancel", point, state, points, commits)
        else:  # drop the point, fly the rest of the route as it was
            commit = state.target if state.target not in cancelled else 0
            plan = drop_point(plan, state, commit, scenario, adopt, t, point)
    if policy == "naive" and queue:
        advance(plan, plan.end_s)
        state = plan.state_at(plan.end_s)
        plan = call_planner(plan.end_s, "home", 0, state, list(queue), [])
        queue.clear()
    advance(plan, math.inf)
    return Mission(policy, scenario, plan.end_s, replans, visited, cancelled, late, plans)


def repair(
    state: UavState, commit: int, scenario: Scenario, remove: int | None = None, insert: int | None = None
) -> tuple[Problem, list[int]] | None:
    """The old route from here (the UAV's state) without `remove` and with `insert` where it adds
    least mission time (after the committed point; or as a trip of its own at the end): the
    problem and its local route; None when no point is left."""
    rest = [n for n in state.remaining if n != remove]
    nodes = ([commit] if commit else []) + rest
    if state.kind == "charge" or (state.kind == "fly" and state.target == 0):
        nodes = [0, *nodes]  # flying home or charging to full before its next trip: keep doing so
    route: list[int] = [-1]
    for n in nodes:
        if not (n == 0 and route[-1] == 0):
            route.append(n)
    if route[-1] != 0:
        route.append(0)
    ids = [n for n in route if n > 0] + ([insert] if insert else [])
    if not ids:
        return None
    local = {g: i + 1 for i, g in enumerate(ids)}
    idx = np.array(ids) - 1
    hover = scenario.hover_s[idx].copy()
    if commit and state.kind == "hover":
        hover[0] = state.hover_left_s
    problem = Problem(scenario.base, scenario.coords[idx], hover, state.xy, state.soc,
                      (1,) if commit else (), ids)  # fmt: skip
    local_route = [-1 if n == -1 else 0 if n == 0 else local[n] for n in route]
    if insert:
        from service.core.evaluate import route_problems

        instance = problem.instance()
        q = local[insert]
        base_route = local_route if len(local_route) > 2 else [-1, 0]
        first = 2 if commit else 1
        candidates = [base_route[:k] + [q] + base_route[k:] for k in range(first, len(base_route))]
        candidates.append(base_route + [q, 0])
        feasible = [c for c in candidates if not route_problems(instance, c)]
        local_route = min(feasible, key=lambda c: evaluate(instance, c).mission_time_s)
    return problem, local_route


def incumbent_route(
    state: UavState, commit: int, scenario: Scenario, problem: Problem, point: int, kind: str
):
    """The old route from here in `problem`'s local indices (a cancelled point dropped, an arrival
    left out: the service inserts what the incumbent misses); None when there is none."""
    repaired = repair(state, commit, scenario, remove=point if kind == "cancel" else None)
    if repaired is None:
        return None
    old_problem, old_route = repaired
    local = {g: i + 1 for i, g in enumerate(problem.global_ids)}
    out = []
    for n in old_route:
        if n <= 0:
            out.append(n)
        elif old_problem.global_ids[n - 1] in local:
            out.append(local[old_problem.global_ids[n - 1]])
    return out


def drop_point(
    plan: Plan, state: UavState, commit: int, scenario: Scenario, adopt, t: float, point: int
) -> Plan:
    """The naive policy's answer to a cancellation: the old route from here without the point."""
    repaired = repair(state, commit, scenario, remove=point)
    if repaired is None:
        return adopt(t, "drop", point, state, None, None, None)
    problem, local_route = repaired
    return adopt(t, "drop", point, state, problem, local_route, None)


# --- planners --------------------------------------------------------------------------------


def in_process_plan_fn(planner, budget_ms: float) -> PlanFn:
    """The service's `auto` in this process: Instance.build and plan inside the budget's clock."""
    from service.planning import PlanOptions
    from service.timing import Budget

    def plan_fn(problem: Problem, incumbent: list[int] | None = None) -> PlanCall:
        options = PlanOptions(incumbent=None if incumbent is None else tuple(incumbent))
        cpu0 = time.process_time()
        started = time.perf_counter()
        budget = Budget.start(budget_ms, started)
        instance = problem.instance()
        result = planner.plan(instance, options, budget)
        wall_ms = (time.perf_counter() - started) * 1000.0
        cpu_ms = (time.process_time() - cpu0) * 1000.0
        return PlanCall(list(result.route), wall_ms, bool(result.decoding.fallback),
                        float(result.decoding.compute_ms), cpu_ms)  # fmt: skip

    return plan_fn


def clairvoyant_bound(scenario: Scenario, time_limit_ms: float) -> float:
    """PyVRP on every never-cancelled point from the base, all known at t = 0 (release ignored)."""
    from service.solvers.pyvrp_adapter import solve_pyvrp

    ids = scenario.never_cancelled
    idx = np.array(ids) - 1
    instance = build_instance(scenario.base, scenario.coords[idx], scenario.hover_s[idx])
    route = solve_pyvrp(instance, time_limit_ms=time_limit_ms, seed=0)
    return float(evaluate(instance, route).mission_time_s)


# --- the suite -------------------------------------------------------------------------------


def add_online_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("suite online")
    group.add_argument("--missions", type=int, default=None, help="`online`: missions (default 20)")
    group.add_argument(
        "--n-range", default=None, help="`online`: n_total per mission, MIN,MAX (default 50,200)"
    )
    group.add_argument("--known-fraction", type=float, default=None, help="`online`: known at t = 0 (0.4)")
    group.add_argument(
        "--cancel-fraction", type=float, default=None, help="`online`: known points cancelled (0.1)"
    )
    group.add_argument(
        "--hover-max-s", type=float, default=None, help="`online`: task hovers U(0, this) (30)"
    )
    group.add_argument(
        "--clairvoyant-ms",
        type=float,
        default=None,
        help="`online`: PyVRP limit of the bound (10000; 0: none)",
    )
    group.add_argument("--first-seed", type=int, default=0, help="`online`: seed of the first mission")


def online_config(args: argparse.Namespace) -> dict:
    cfg = dict(DEFAULTS)
    if getattr(args, "missions", None) is not None:
        cfg["missions"] = args.missions
    if getattr(args, "n_range", None):
        lo, _, hi = str(args.n_range).partition(",")
        cfg["n_min"], cfg["n_max"] = int(lo), int(hi or lo)
    elif getattr(args, "sizes", None):
        cfg["n_min"], cfg["n_max"] = min(args.sizes), max(args.sizes)
    if getattr(args, "budgets", None):
        cfg["budget_ms"] = float(args.budgets[0])
    for key in ("known_fraction", "cancel_fraction", "hover_max_s", "clairvoyant_ms"):
        if getattr(args, key, None) is not None:
            cfg[key] = getattr(args, key)
    cfg["first_seed"] = getattr(args, "first_seed", 0) or 0
    return cfg


def mission_sizes(cfg: dict) -> list[int]:
    rng = np.random.default_rng([ONLINE_SEED, cfg["n_min"], cfg["n_max"]])
    sizes = rng.integers(cfg["n_min"], cfg["n_max"] + 1, cfg["missions"] + cfg["first_seed"])
    return [int(n) for n in sizes[cfg["first_seed"] :]]


def pct(values, q):
    v = [x for x in values if not math.isnan(x)]
    return float(np.percentile(v, q)) if v else math.nan


def release_bound_s(scenario: Scenario) -> float:
    """A second lower bound that release times give: the latest (arrival + hover + flight home) of
    a never-cancelled point (every policy must still visit it after it arrives and come home)."""
    ids = np.array(scenario.never_cancelled) - 1
    home_s = np.hypot(*(scenario.coords[ids] - scenario.base).T) / _speed_mps()
    return float(np.max(scenario.release_s[ids] + scenario.hover_s[ids] + home_s))


def _speed_mps() -> float:
    from service.core.uav import UavParams

    return float(UavParams().speed_mps)


def mission_row(missions: dict[str, Mission], bound_s: float, budget_ms: float) -> dict:
    s = missions["naive"].scenario
    gap = lambda t: 100.0 * (t / bound_s - 1.0) if bound_s and not math.isnan(bound_s) else math.nan  # noqa: E731
    row = {
        "seed": s.seed,
        "n_total": s.n_total,
        "known": len(s.known),
        "arrivals": s.n_total - len(s.known),
        "cancels": int(np.isfinite(s.cancel_s).sum()),
        "horizon_s": round(s.horizon_s, 1),
        "bound_s": round(bound_s, 1),
        "release_bound_s": round(release_bound_s(s), 1),
    }
    naive_s = missions["naive"].mission_s
    for name, m in missions.items():
        key = name.replace("-", "_")
        lat = [r.wall_ms for r in m.planner_calls]
        row[f"{key}_s"] = round(m.mission_s, 1)
        row[f"{key}_gap_pct"] = round(gap(m.mission_s), 2)
        row[f"{key}_served"] = len(m.visited)
        row[f"{key}_late_cancels"] = m.late_cancels
        row[f"{key}_plans"] = len(m.planner_calls)
        if name != "naive":
            row[f"{key}_vs_naive_pct"] = round(100.0 * (m.mission_s / naive_s - 1.0), 2)
            row[f"{key}_fallbacks"] = sum(r.fallback for r in m.planner_calls)
            row[f"{key}_kept_old"] = sum(r.kept_old for r in m.planner_calls)
            row[f"{key}_p50_ms"] = round(pct(lat, 50), 1)
            row[f"{key}_p99_ms"] = round(pct(lat, 99), 1)
            row[f"{key}_max_ms"] = round(max(lat), 1) if lat else math.nan
            row[f"{key}_over_budget"] = sum(x > budget_ms for x in lat)
    return row


def results_table(
    rows: list[dict],
    latencies: dict[str, list[float]],
    budget_ms: float,
    cpu: dict[str, list[float]] | None = None,
) -> str:
    """The per-mission table and the mean (minutes; gaps to the clairvoyant bound)."""
    online = [p for p in POLICIES if p != "naive" and f"{p.replace('-', '_')}_s" in rows[0]]
    shown = [*online, "naive"]
    key = {p: p.replace("-", "_") for p in shown}
    head = (
        "| mission | n | known + arrivals, cancels | bound | "
        + " | ".join(f"{LABELS[p]}: min (gap)" for p in shown)
        + " | "
        + " | ".join(f"{LABELS[p]} vs naive" for p in online)
        + " | re-plans | "
        + " | ".join(f"{LABELS[p]}: p50 / p99 ms" for p in online)
        + " |"
    )
    lines = [head, "|" + "---:|" * (5 + len(shown) + 2 * len(online))]
    for r in rows:
        cells = [f"{r['seed']}", f"{r['n_total']}", f"{r['known']} + {r['arrivals']}, {r['cancels']}"]
        cells.append(f"{r['bound_s'] / 60:.1f}")
        cells += [f"{r[key[p] + '_s'] / 60:.1f} ({r[key[p] + '_gap_pct']:.0f} %)" for p in shown]
        cells += [f"{r[key[p] + '_vs_naive_pct']:+.1f} %" for p in online]
        cells.append(f"{r['replan_plans']}")
        cells += [f"{r[key[p] + '_p50_ms']:.0f} / {r[key[p] + '_p99_ms']:.0f}" for p in online]
        lines.append("| " + " | ".join(cells) + " |")
    mean = lambda k: float(np.mean([r[k] for r in rows]))  # noqa: E731
    cells = ["**mean**", f"{mean('n_total'):.0f}", "", f"**{mean('bound_s') / 60:.1f}**"]
    cells += [f"**{mean(key[p] + '_s') / 60:.1f}** ({mean(key[p] + '_gap_pct'):.0f} %)" for p in shown]
    cells += [f"**{mean(key[p] + '_vs_naive_pct'):+.1f} %**" for p in online]
    cells.append(f"{mean('replan_plans'):.0f}")
    cells += [f"**{pct(latencies[p], 50):.0f} / {pct(latencies[p], 99):.0f}**" for p in online]
    lines.append("| " + " | ".join(cells) + " |")
    out = ["\n".join(lines), ""]
    for p in online:
        name = key[p]
        better = sum(r[f"{name}_s"] < r["naive_s"] for r in rows)
        lat = latencies[p]
        over = sum(x > budget_ms for x in lat)
        kept = sum(r.get(f"{name}_kept_old", 0) for r in rows)
        out.append(
            f"- `{p}` ({LABELS[p]}): shorter than naive on {better} of {len(rows)} missions, mean mission time "
            f"{mean(f'{name}_vs_naive_pct'):+.1f} % against naive (mean of ratios), "
            f"{mean(f'{name}_gap_pct'):.1f} % above the clairvoyant bound; its {len(lat)} re-plans took "
            f"p50 {pct(lat, 50):.1f} ms, p99 {pct(lat, 99):.1f} ms, max {max(lat, default=math.nan):.1f} ms "
            f"({over} over the {budget_ms:g} ms budget); {sum(r[f'{name}_fallbacks'] for r in rows)} classical fallbacks"
            + (f"; the old plan (repaired) kept at {kept} of them" if p == "replan-best" else "")
            + "."
            + (
                f" CPU time of the process: p50 {pct(cpu[p], 50):.1f} ms, "
                f"p99 {pct(cpu[p], 99):.1f} ms (wall time above it is waiting for a core)."
                if cpu
                else ""
            )
        )
    floor = [max(r["bound_s"], r["release_bound_s"]) for r in rows]
    to_floor = {
        p: float(np.mean([100.0 * (r[f"{key[p]}_s"] / f - 1.0) for r, f in zip(rows, floor)])) for p in shown
    }
    out.append(
        f"- `naive`: {mean('naive_gap_pct'):.1f} % above the bound, {mean('naive_plans'):.1f} planner calls per mission. "
        f"The release-time bound (the latest arrival + hover + flight home of a served point) is "
        f"{mean('release_bound_s') / 60:.1f} min on average against the clairvoyant bound's {mean('bound_s') / 60:.1f}: "
        "the arrivals, not the routing, set the floor; both are lower bounds, neither an online plan."
    )
    out.append(
        f"- Against the larger of the two bounds per mission (mean {np.mean(floor) / 60:.1f} min): "
        + ", ".join(f"{LABELS[p]} {to_floor[p]:.1f} %" for p in shown)
        + " above it."
    )
    return "\n".join(out) + "\n"


def rerender(out: Path) -> str:
    """Re-render results.md's table and summary from raw.csv and replans.csv (the header kept):
    for a change of the table's layout without flying the missions again."""
    with (out / "raw.csv").open(encoding="utf-8") as handle:
        rows = [
            {k: float(v) if k != "seed" else int(v) for k, v in r.items()} for r in csv.DictReader(handle)
        ]
    counts = ("_plans", "_fallbacks", "_kept_old", "_over_budget", "_served", "_late_cancels")
    for r in rows:
        for k in r:
            if k in ("n_total", "known", "arrivals", "cancels") or k.endswith(counts):
                r[k] = int(r[k])
    latencies: dict[str, list[float]] = {p: [] for p in POLICIES if p != "naive"}
    cpu: dict[str, list[float]] = {p: [] for p in latencies}
    with (out / "replans.csv").open(encoding="utf-8") as handle:
        for r in csv.DictReader(handle):
            if r["policy"] in latencies and r["event"] != "start" and r["wall_ms"]:
                latencies[r["policy"]].append(float(r["wall_ms"]))
                cpu[r["policy"]].append(float(r["cpu_ms"]) if r.get("cpu_ms") else math.nan)
    text = (out / "results.md").read_text(encoding="utf-8")
    title = "**Mission time: re-planning, naive, the clairvoyant bound**"
    header = text[: text.index(title)]
    budget_ms = float(re.search(r"`auto` at ([0-9.]+) ms", header).group(1))
    text = header + title + "\n\n" + results_table(rows, latencies, budget_ms, cpu)
    (out / "results.md").write_text(text, encoding="utf-8")
    return text


def write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def replan_rows(mission: Mission) -> list[dict]:
    return [
        {
            "seed": mission.scenario.seed,
            "policy": mission.policy,
            "t_s": round(r.t, 2),
            "event": r.kind,
            "point": r.point,
            "n_points": r.n_points,
            "committed": " ".join(map(str, r.committed)),
            "x_m": round(float(r.xy[0]), 2),
            "y_m": round(float(r.xy[1]), 2),
            "soc": round(r.soc, 6),
            "continuity_j": round(abs(r.old_energy_j - r.new_energy_j), 9),
            "wall_ms": round(r.wall_ms, 2) if not math.isnan(r.wall_ms) else "",
            "cpu_ms": round(r.cpu_ms, 2) if not math.isnan(r.cpu_ms) else "",
            "fallback": int(r.fallback),
            "kept_old": int(r.kept_old),
            "planned_end_s": round(r.plan.end_s, 1),
        }
        for r in mission.replans
    ]


def run_online(
    args: argparse.Namespace, out: Path, command: str, machine: str = "", versions: str = "", log=print
) -> int:
    """The suite (called by benchmarks.cli with its machine and versions lines): results.md, raw.csv
    (one row per mission), replans.csv (one row per plan adopted) and one mission's plot into `out`."""
    from service.planning.learned import LearnedPlanner

    cfg = online_config(args)
    out.mkdir(parents=True, exist_ok=True)
    model_dir = Path(getattr(args, "model_dir", "checkpoints"))
    planner = LearnedPlanner.load(model_dir / "policy" if (model_dir / "policy").is_dir() else model_dir,
                                  threads=getattr(args, "threads", 1))  # fmt: skip
    planner.warm_up()
    from service.api.planning import freeze_loaded_objects

    freeze_loaded_objects()  # as the server does: no full collection walks the model mid-plan
    plan_fn = in_process_plan_fn(planner, cfg["budget_ms"])
    rows, events, missions = [], [], []
    latencies: dict[str, list[float]] = {p: [] for p in POLICIES if p != "naive"}
    cpu: dict[str, list[float]] = {p: [] for p in latencies}
    started = time.perf_counter()
    for k, n in enumerate(mission_sizes(cfg)):
        seed = cfg["first_seed"] + k
        scenario = make_scenario(seed, n, cfg["known_fraction"], cfg["cancel_fraction"], cfg["hover_max_s"])
        flown = {policy: simulate(scenario, policy, plan_fn) for policy in POLICIES}
        bound = clairvoyant_bound(scenario, cfg["clairvoyant_ms"]) if cfg["clairvoyant_ms"] > 0 else math.nan
        row = mission_row(flown, bound, cfg["budget_ms"])
        rows.append(row)
        for policy, m in flown.items():
            events += replan_rows(m)
            if policy in latencies:
                latencies[policy] += [r.wall_ms for r in m.planner_calls]
                cpu[policy] += [r.cpu_ms for r in m.planner_calls]
        missions.append(flown)
        log(
            f"online: mission {seed} n={n}: "
            + ", ".join(f"{p} {flown[p].mission_s:.0f} s" for p in POLICIES)
            + f", bound {row['bound_s']:.0f} s; {row['replan_plans']} re-plans, p99 {row['replan_p99_ms']:.0f} ms"
        )
    elapsed = time.perf_counter() - started
    write_csv(out / "raw.csv", rows)
    write_csv(out / "replans.csv", events)
    info = planner.model
    header = "\n".join(
        [
            "# Benchmark `online`",
            "",
            f"- command: `{command}`",
            f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, run time {elapsed:.0f} s, "
            f"load average at the end {os.getloadavg()[0]:.1f} (1 min)",
            f"- machine: {machine}; inference threads {getattr(args, 'threads', 1)}",
            f"- versions: {versions}",
            f"- policy: {info.name} version {info.version} (sha256 {str(info.sha256)[:12]})",
            f"- missions: {cfg['missions']} (seeds {cfg['first_seed']}..{cfg['first_seed'] + cfg['missions'] - 1}), "
            f"n_total uniform in [{cfg['n_min']}, {cfg['n_max']}], {SIDE_M / 1000:g} km square, base at the centre, "
            f"task hovers U(0, {cfg['hover_max_s']:g}) s, preset paper; {100 * cfg['known_fraction']:g} % known at "
            f"t = 0, the rest a Poisson stream over the Clarke-Wright mission time of all points; "
            f"{100 * cfg['cancel_fraction']:g} % of the known points cancelled before their visit in the "
            "Clarke-Wright plan of the known points",
            f"- re-planning: the service's `auto` at {cfg['budget_ms']:g} ms (in process: Instance.build + "
            "LearnedPlanner.plan, timed around both) at every arrival and cancellation, from the UAV's "
            "interpolated state, the point it flies to (or hovers at) committed (`replan`), or that point and "
            "the rest of the trip in flight committed (`replan-trip`: new points join later trips), or as "
            "`replan` but keeping its old plan repaired (point dropped or inserted) when that ends earlier "
            "(`replan-best`); naive: "
            "finish the plan, then plan the arrivals from the base (the same planner); cancelled points "
            "dropped from its route, no planner call",
            f"- clairvoyant bound: PyVRP {cfg['clairvoyant_ms'] / 1000:g} s on the never-cancelled points, all at "
            "t = 0 from the base, release times ignored (a lower bound, not an online plan)",
            "- every plan passes evaluate_route; gaps are to the bound; mission time = the clock when the last "
            "served point is visited and the UAV is home",
            "",
        ]
    )
    text = (
        header
        + "**Mission time: re-planning, naive, the clairvoyant bound**\n\n"
        + results_table(rows, latencies, cfg["budget_ms"], cpu)
    )
    (out / "results.md").write_text(text, encoding="utf-8")
    if not getattr(args, "no_plots", False) and missions:
        pick = min(range(len(missions)), key=lambda i: abs(missions[i]["replan"].scenario.n_total - 80))
        m = missions[pick]["replan"]
        path = plot_mission(m, out / f"replans_mission{m.scenario.seed}.png")
        log(f"wrote {path}")
    print(text)
    log(f"wrote {out}/raw.csv, replans.csv, results.md")
    return 0


# --- the plot ----------------------------------------------------------------------------------


def plot_mission(mission: Mission, path: Path, panels: int = 8) -> Path:
    """One mission's re-plans on the map: in each panel the path flown so far (solid), the plan
    adopted at that event (dashed), the UAV (triangle), points known then, and the event's point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = mission.scenario
    picks = [0] + [int(round(x)) for x in np.linspace(1, len(mission.replans) - 1, panels - 1)][: panels - 1]
    picks = sorted(dict.fromkeys(i for i in picks if 0 <= i < len(mission.replans)))
    cols = 3
    rows = math.ceil((len(picks) + 1) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 5 * rows), squeeze=False)
    flown = flown_path(mission)
    for ax, i in zip(axes.flat, picks):
        r = mission.replans[i]
        known = [p for p in range(1, s.n_total + 1) if s.release_s[p - 1] <= r.t + EPS_S]
        done = [p for p in known if mission.visited.get(p, math.inf) <= r.t + EPS_S]
        gone = [p for p in known if p in mission.cancelled and s.cancel_s[p - 1] <= r.t + EPS_S]
        todo = [p for p in known if p not in done and p not in gone]
        _scatter(ax, s, todo, "o", "tab:blue", "to visit")
        _scatter(ax, s, done, "o", "lightgrey", "visited")
        _scatter(ax, s, gone, "x", "tab:red", "cancelled")
        path_xy = np.vstack([flown_until(flown, r.t), r.xy[None, :]])
        ax.plot(path_xy[:, 0], path_xy[:, 1], "-", color="black", lw=1.0, label="flown")
        plan_xy = np.array([seg.xy0 for seg in r.plan.segments if seg.kind == "fly"] + [s.base])
        ax.plot(plan_xy[:, 0], plan_xy[:, 1], "--", color="tab:orange", lw=0.9, label="plan")
        if r.point:
            ax.plot(
                *s.coords[r.point - 1], "*", ms=14, color="tab:green" if r.kind == "arrival" else "tab:red"
            )
        ax.plot(*r.xy, "^", ms=10, color="tab:purple", label=f"UAV (soc {r.soc:.2f})")
        ax.plot(*s.base, "s", ms=9, color="black")
        ax.set_title(f"t = {r.t / 60:.1f} min: {r.kind} {r.point or ''} ({r.n_points} points)", fontsize=10)
        _frame(ax)
    ax = axes.flat[len(picks)]
    _scatter(ax, s, list(mission.visited), "o", "tab:blue", "visited")
    _scatter(ax, s, sorted(mission.cancelled), "x", "tab:red", "cancelled")
    ax.plot(flown[:, 1], flown[:, 2], "-", color="black", lw=0.8)
    ax.plot(*s.base, "s", ms=9, color="black")
    ax.set_title(
        f"flown: mission {mission.mission_s / 60:.1f} min, {len(mission.planner_calls)} re-plans", fontsize=10
    )
    _frame(ax)
    axes.flat[0].legend(loc="lower left", fontsize=7)
    for extra in list(axes.flat)[len(picks) + 1 :]:
        extra.axis("off")
    fig.suptitle(f"online mission {s.seed}: n = {s.n_total}, {mission.policy}", fontsize=12)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _scatter(ax, s, ids, marker, colour, label):
    if ids:
        xy = s.coords[np.array(ids) - 1]
        ax.scatter(xy[:, 0], xy[:, 1], s=12, marker=marker, color=colour, label=label)


def _frame(ax):
    ax.set_xlim(0, SIDE_M)
    ax.set_ylim(0, SIDE_M)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)


def flown_path(mission: Mission) -> np.ndarray:
    """(t, x, y) of the path actually flown: each plan's fly segments up to the next re-plan."""
    points = []
    for k, plan in enumerate(mission.plans):
        until = mission.plans[k + 1].t_start if k + 1 < len(mission.plans) else math.inf
        for seg in plan.segments:
            if seg.kind != "fly" or seg.t0 >= until:
                continue
            points.append((seg.t0, *seg.xy0))
            if seg.t1 <= until:
                points.append((seg.t1, *seg.xy1))
            else:
                st = plan.state_at(until)
                points.append((until, *st.xy))
    return np.array(points) if points else np.zeros((0, 3))


def flown_until(flown: np.ndarray, t: float) -> np.ndarray:
    return flown[flown[:, 0] <= t + EPS_S][:, 1:] if len(flown) else np.zeros((0, 2))
