"""Several UAVs sharing the charging pads at the base (PROBLEM.md section 7).

`FleetInstance` holds the shared points, the UAVs (each with an id, its own `UavParams` and an
optional start) and the number of pads at the base. `evaluate_fleet` is the independent fleet
evaluator: each UAV's route is checked and costed by the single-UAV evaluator on a per-UAV
`Instance` (the base and that UAV's points), then the pad schedule is simulated event by event
(first come, first served by arrival time at the base, ties by the UAV's place in the list; a
UAV that finds every pad busy waits landed, spending no energy), and the schedule is checked:
never more UAVs charging than pads at any instant, nobody waiting while a pad is free, nobody
served before an earlier arrival. It reports waits, finish times, the makespan and the total.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from service.core.charging import ChargerParams
from service.core.energy import EnergyModel
from service.core.evaluate import (
    InfeasibleRouteError,
    LegFigures,
    RouteEvaluation,
    TripFigures,
    evaluate_route,
)
from service.core.instance import DEFAULT_MAX_POINTS, FEASIBILITY_RTOL, Instance, InstanceError
from service.core.physics import ParameterError
from service.core.start import START_NODE, StartState
from service.core.uav import UavParams

OBJECTIVES: tuple[str, ...] = ("makespan", "total_time")
TIME_TOL_S = 1e-6  # slack of the schedule checks (sums of floats in another order)


class FleetError(InstanceError):
    """A fleet request that cannot be planned; names the field, the UAV indices (0-based, in
    `uavs`) and the point indices (1-based route indices)."""

    def __init__(self, field: str, message: str, point_indices=None, uav_indices=None):
        super().__init__(field, message, point_indices)
        self.uav_indices = list(uav_indices or [])


@dataclass(frozen=True, eq=False)
class FleetUav:
    """One UAV of the fleet: its id, parameters and where it is now (None: at the base, full)."""

    id: str
    uav: UavParams = field(default_factory=UavParams)
    start: StartState | None = None


@dataclass(frozen=True, eq=False)
class FleetInstance:
    """The base (row 0), the task points (rows 1..n), the UAVs and the pads at the base."""

    coords_m: np.ndarray
    uavs: tuple[FleetUav, ...]
    charger: ChargerParams = field(default_factory=ChargerParams)
    pads: int = 1
    hover_s: np.ndarray | None = None  # (n+1,), 0 at the base; None: no task hovers
    recharge_after_last_trip: bool = False
    objective: str = "makespan"

    @classmethod
    def build(
        cls,
        base_xy_m,
        points_xy_m,
        uavs,
        charger: ChargerParams | None = None,
        pads: int = 1,
        hover_s=None,
        recharge_after_last_trip: bool = False,
        objective: str = "makespan",
        max_points: int = DEFAULT_MAX_POINTS,
    ) -> FleetInstance:
        """Validate and build; raises FleetError (an InstanceError) naming the field and indices."""
        uavs = tuple(uavs)
        # the points, hovers and base by the single-UAV rules, with a UAV of unlimited range (each
        # UAV's range and charging are checked below)
        unlimited = UavParams(battery_wh=1e30, flight_power_override_w=1e-9, hover_power_override_w=1e-9)
        probe = Instance.build(
            base_xy_m, points_xy_m, charger=charger, max_points=max_points, hover_s=hover_s, uav=unlimited
        )
        fleet = cls(
            coords_m=probe.coords_m,
            uavs=uavs,
            charger=charger or ChargerParams(),
            pads=pads,
            hover_s=probe.hover_s,
            recharge_after_last_trip=recharge_after_last_trip,
            objective=objective,
        )
        fleet.validate()
        return fleet

    def validate(self) -> None:
        if not self.uavs:
            raise FleetError("uavs", "at least one UAV is required")
        if isinstance(self.pads, bool) or not isinstance(self.pads, (int, np.integer)) or self.pads < 1:
            raise FleetError("pads", f"must be an integer >= 1, got {self.pads!r}")
        if self.objective not in OBJECTIVES:
            raise FleetError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        seen: dict[str, int] = {}
        for i, u in enumerate(self.uavs):
            if u.id in seen:
                j = seen[u.id]
                raise FleetError(
                    f"uavs[{i}].id", f"uavs[{j}] and uavs[{i}] share the id {u.id!r}", uav_indices=[j, i]
                )
            seen[u.id] = i
        for i in range(len(self.uavs)):
            try:
                self.energy(i).hover_charge_rate_w  # noqa: B018 - raises when the charger cannot recharge it
            except ParameterError as err:
                raise FleetError(
                    err.field, f"uavs[{i}] ({self.uavs[i].id!r}): {err.message}", uav_indices=[i]
                ) from None
            self._validate_start(i)
        none = np.flatnonzero(~self.reach().any(axis=0)[1:]) + 1
        if len(none):
            idx = none.tolist()
            raise FleetError(
                "points",
                f"no UAV can serve task points {idx[:20]}{' and more' if len(idx) > 20 else ''}: "
                "a round trip from the base (with its hover) is beyond every UAV's safe range",
                idx,
            )

    def _validate_start(self, i: int) -> None:
        start = self.uavs[i].start
        if start is None:
            return
        where = f"uavs[{i}].start"
        if not start.finite:
            raise FleetError(where, "the position and soc must be finite numbers", uav_indices=[i])
        if not 0.0 < start.soc <= 1.0:
            raise FleetError(f"{where}.soc", f"must be in (0, 1], got {start.soc!r}", uav_indices=[i])
        if start.committed:
            raise FleetError(f"{where}", "committed points are not supported in a fleet", uav_indices=[i])
        home_m = float(np.hypot(*(start.position_m - self.coords_m[0])))
        range_m = self.energy(i).trip_range_m(start.soc)
        if home_m > range_m * (1.0 + FEASIBILITY_RTOL) + 1e-9:
            raise FleetError(
                where,
                f"UAV {self.uavs[i].id!r} cannot reach the base: {home_m:.1f} m away with energy for "
                f"{max(0.0, range_m):.1f} m above soc_min (soc {start.soc:g})",
                uav_indices=[i],
            )

    @property
    def n_points(self) -> int:
        return len(self.coords_m) - 1

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    def energy(self, i: int) -> EnergyModel:
        return EnergyModel(self.uavs[i].uav, self.charger, self.recharge_after_last_trip)

    def hover_m(self, i: int) -> np.ndarray:
        """(n+1,) each node's task hover energy as UAV i's flight distance."""
        if self.hover_s is None:
            return np.zeros(self.n_points + 1)
        return self.energy(i).hover_equivalent_m(self.hover_s)

    def reach(self) -> np.ndarray:
        """(n_uavs, n+1) bool: UAV i can serve node j in a round trip from the base (section 4)."""
        depot = np.hypot(*(self.coords_m - self.coords_m[0]).T)
        rows = []
        for i in range(self.n_uavs):
            limit = self.energy(i).max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
            rows.append(2.0 * depot + self.hover_m(i) <= limit)
        return np.array(rows, dtype=bool).reshape(self.n_uavs, self.n_points + 1)

    def uav_instance(self, i: int, points) -> Instance:
        """UAV i's single-UAV instance over `points` (global 1-based indices, local order = given)."""
        pts = np.asarray(list(points), dtype=np.int64)
        hover = None if self.hover_s is None else self.hover_s[pts]
        return Instance(
            coords_m=self.coords_m[np.r_[0, pts]],
            uav=self.uavs[i].uav,
            charger=self.charger,
            recharge_after_last_trip=self.recharge_after_last_trip,
            hover_s=None if hover is None or not hover.any() else np.r_[0.0, hover],
            start=self.uavs[i].start,
        )

    def single(self) -> Instance:
        """The fleet of one as the single-UAV instance (validated)."""
        if self.n_uavs != 1:
            raise ValueError("single() needs a fleet of one")
        instance = self.uav_instance(0, range(1, self.n_points + 1))
        instance.validate()
        return instance


@dataclass(frozen=True)
class PadUse:
    """One stretch of a UAV's day: `kind` is "flight" (a trip, task hovers included), "wait" (landed,
    every pad busy) or "charge" (hovering over pad `pad`)."""

    uav: int
    kind: str
    trip: int
    start_s: float
    end_s: float
    pad: int | None = None


@dataclass(frozen=True)
class UavFigures:
    """One UAV's evaluated route (global indices) and its times in the fleet schedule."""

    index: int
    id: str
    evaluation: RouteEvaluation
    wait_s: tuple[float, ...]  # per trip: waiting for a pad after it returns (0 when none needed)
    charge_start_s: tuple[float, ...]  # per trip: when its recharge starts (nan: no recharge counted)
    finish_s: float

    @property
    def total_wait_s(self) -> float:
        return float(sum(self.wait_s))


@dataclass(frozen=True)
class FleetEvaluation:
    uavs: tuple[UavFigures, ...]
    timeline: tuple[PadUse, ...]
    makespan_s: float
    total_time_s: float  # sum of every UAV's finish time
    flight_time_s: float  # sum of every UAV's flight time
    objective: str

    @property
    def cost(self) -> tuple[float, float]:
        """What the objective minimises, lexicographically (PROBLEM.md section 7)."""
        if self.objective == "total_time":
            return (self.total_time_s, self.makespan_s)
        return (self.makespan_s, self.flight_time_s)


def _empty_evaluation(fleet: FleetInstance, i: int) -> RouteEvaluation:
    """An idle UAV: [0] at the base, or [-1, 0] straight home from its start."""
    start = fleet.uavs[i].start
    none = np.zeros(0)
    if start is None:
        legs = LegFigures(none.astype(np.int64), none.astype(np.int64), none, none, none, none, none)
        return RouteEvaluation([0], legs, [], 0.0, 0.0, 0.0, 0.0)
    energy = fleet.energy(i)
    e_full = energy.battery_j
    d = float(np.hypot(*(start.position_m - fleet.coords_m[0])))
    e_dep = start.soc * e_full
    e_no = e_dep - float(energy.flight_energy_j(d))
    gain = float(min(energy.approach_harvest_j(np.array([d]))[0], e_full - e_no))
    e_arr = e_no + gain
    hover = float(energy.recharge_s(e_full - e_arr, 0.0))
    flight = float(energy.flight_time_s(d))
    legs = LegFigures(
        np.array([START_NODE]),
        np.array([0]),
        np.array([d]),
        np.array([flight]),
        np.array([start.soc]),
        np.array([e_arr / e_full]),
        np.array([gain]),
    )
    trip = TripFigures([], d, flight, e_arr / e_full, hover)
    counted = hover if fleet.recharge_after_last_trip else 0.0
    return RouteEvaluation([START_NODE, 0], legs, [trip], d, flight, counted, hover)


def _evaluate_uav(fleet: FleetInstance, i: int, route) -> RouteEvaluation:
    """UAV i's route (global indices) by the single-UAV evaluator on its own instance."""
    r = [int(x) for x in route]
    first = START_NODE if fleet.uavs[i].start is not None else 0
    if not r or r[0] != first or r[-1] != 0:
        raise InfeasibleRouteError([f"uavs[{i}]: the route must start at {first} and end at 0"])
    points = [x for x in r if x > 0]
    if not points:
        if r != ([0] if first == 0 else [START_NODE, 0]):
            empty = "[0]" if first == 0 else "[-1, 0]"
            raise InfeasibleRouteError([f"uavs[{i}]: a route without points is {empty}"])
        return _empty_evaluation(fleet, i)
    if len(set(points)) != len(points) or min(points) < 1 or max(points) > fleet.n_points:
        raise InfeasibleRouteError([f"uavs[{i}]: points out of range or visited twice"])
    local_of = {p: k + 1 for k, p in enumerate(points)}
    instance = fleet.uav_instance(i, points)
    try:
        ev = evaluate_route(instance, [local_of.get(x, x) for x in r])
    except InfeasibleRouteError as err:
        raise InfeasibleRouteError([f"uavs[{i}] ({fleet.uavs[i].id}): {p}" for p in err.problems]) from None
    to_global = np.array([0, *points], dtype=np.int64)

    def glob(a):
        a = np.asarray(a, dtype=np.int64)
        return np.where(a == START_NODE, START_NODE, to_global[np.maximum(a, 0)])

    legs = LegFigures(
        glob(ev.legs.from_node),
        glob(ev.legs.to_node),
        ev.legs.distance_m,
        ev.legs.flight_s,
        ev.legs.soc_depart,
        ev.legs.soc_arrive,
        ev.legs.harvested_j,
    )
    trips = [
        TripFigures(
            [int(to_global[p]) for p in t.points], t.distance_m, t.flight_s, t.soc_at_return, t.hover_charge_s
        )
        for t in ev.trips
    ]
    return RouteEvaluation(
        r,
        legs,
        trips,
        ev.distance_m,
        ev.flight_time_s,
        ev.hover_charge_time_s,
        ev.final_recharge_s,
        ev.task_hover_time_s,
    )


def fleet_route_problems(fleet: FleetInstance, routes) -> list[str]:
    """Every rule the routes break, each UAV's by the single-UAV rules, plus the coverage rules."""
    try:
        _evaluate_all(fleet, routes)
    except InfeasibleRouteError as err:
        return err.problems
    return []


def _evaluate_all(fleet: FleetInstance, routes) -> list[RouteEvaluation]:
    routes = [list(r) for r in routes]
    if len(routes) != fleet.n_uavs:
        raise InfeasibleRouteError([f"{len(routes)} routes for {fleet.n_uavs} UAVs"])
    problems: list[str] = []
    evaluations = []
    for i, route in enumerate(routes):
        try:
            evaluations.append(_evaluate_uav(fleet, i, route))
        except InfeasibleRouteError as err:
            problems.extend(err.problems)
    counts = np.zeros(fleet.n_points + 1, dtype=np.int64)
    for route in routes:
        for x in route:
            if 1 <= int(x) <= fleet.n_points:
                counts[int(x)] += 1
    missing = (np.flatnonzero(counts[1:] == 0) + 1).tolist()
    twice = (np.flatnonzero(counts[1:] > 1) + 1).tolist()
    if missing:
        problems.append(f"points no UAV visits: {missing[:20]}")
    if twice:
        problems.append(f"points visited more than once in the fleet: {twice[:20]}")
    if problems:
        raise InfeasibleRouteError(problems)
    return evaluations


def _trip_durations(fleet: FleetInstance, ev: RouteEvaluation) -> tuple[list[float], list[float]]:
    """Per trip: time away from the base (flight plus task hovers), and the recharge that needs a pad
    (0 for the last trip unless `recharge_after_last_trip`)."""
    hover = fleet.hover_s
    away = [t.flight_s + (0.0 if hover is None else float(hover[t.points].sum())) for t in ev.trips]
    charge = [t.hover_charge_s for t in ev.trips]
    if charge and not fleet.recharge_after_last_trip:
        charge[-1] = 0.0
    return away, charge


def simulate_pads(pads: int, away: list[list[float]], charge: list[list[float]]):
    """The first-come-first-served pad schedule (section 7): UAV u flies away[u][k], lands, waits for
    a pad when charge[u][k] > 0 and every pad is busy, charges, departs on trip k+1. Returns per UAV
    (wait per trip, charge start per trip, pad per trip, finish time)."""
    n = len(away)
    free = [(0.0, p) for p in range(pads)]  # (free from, pad)
    heapq.heapify(free)
    waits = [[0.0] * len(a) for a in away]
    starts = [[math.nan] * len(a) for a in away]
    pad_of: list[list[int | None]] = [[None] * len(a) for a in away]
    finish = [0.0] * n
    events = [(away[u][0], u, 0) for u in range(n) if away[u]]
    heapq.heapify(events)
    while events:
        arrive, u, k = heapq.heappop(events)
        c = charge[u][k]
        leave = arrive
        if c > 0.0:
            free_at, pad = heapq.heappop(free)
            begin = max(arrive, free_at)
            waits[u][k] = begin - arrive
            starts[u][k] = begin
            pad_of[u][k] = pad
            leave = begin + c
            heapq.heappush(free, (leave, pad))
        if k + 1 < len(away[u]):
            heapq.heappush(events, (leave + away[u][k + 1], u, k + 1))
        else:
            finish[u] = leave
    return waits, starts, pad_of, finish


def evaluate_fleet(fleet: FleetInstance, routes) -> FleetEvaluation:
    """Check and cost one route per UAV (in `fleet.uavs` order, global indices); raises
    InfeasibleRouteError listing every broken rule."""
    evaluations = _evaluate_all(fleet, routes)
    durations = [_trip_durations(fleet, ev) for ev in evaluations]
    away = [d[0] for d in durations]
    charge = [d[1] for d in durations]
    waits, starts, pad_of, finish = simulate_pads(fleet.pads, away, charge)
    timeline: list[PadUse] = []
    figures = []
    for u, ev in enumerate(evaluations):
        t = 0.0
        for k in range(len(away[u])):
            timeline.append(PadUse(u, "flight", k, t, t + away[u][k]))
            t += away[u][k]
            if charge[u][k] > 0.0:
                if waits[u][k] > 0.0:
                    timeline.append(PadUse(u, "wait", k, t, starts[u][k]))
                timeline.append(
                    PadUse(u, "charge", k, starts[u][k], starts[u][k] + charge[u][k], pad_of[u][k])
                )
                t = starts[u][k] + charge[u][k]
        figures.append(UavFigures(u, fleet.uavs[u].id, ev, tuple(waits[u]), tuple(starts[u]), finish[u]))
    problems = schedule_problems(fleet.pads, timeline)
    if problems:
        raise InfeasibleRouteError(problems)
    timeline.sort(key=lambda e: (e.start_s, e.uav, e.trip))
    return FleetEvaluation(
        uavs=tuple(figures),
        timeline=tuple(timeline),
        makespan_s=max(finish) if finish else 0.0,
        total_time_s=float(sum(finish)),
        flight_time_s=float(sum(ev.flight_time_s for ev in evaluations)),
        objective=fleet.objective,
    )


def schedule_problems(pads: int, timeline) -> list[str]:
    """The pad rules of section 7 on a timeline: at most `pads` UAVs charging at any instant, a pad
    charges one UAV at a time, no UAV waits while a pad is free, arrivals are served in order."""
    problems = []
    charges = [e for e in timeline if e.kind == "charge"]
    points = sorted(
        [(e.start_s, 1) for e in charges] + [(e.end_s - TIME_TOL_S, -1) for e in charges],
        key=lambda p: (p[0], p[1]),
    )
    busy = 0
    for when, step in points:
        busy += step
        if busy > pads:
            problems.append(f"{busy} UAVs charge at once at t = {when:.3f} s with {pads} pads")
            break
    for pad in {e.pad for e in charges}:
        on = sorted((e for e in charges if e.pad == pad), key=lambda e: e.start_s)
        for a, b in zip(on, on[1:]):
            if b.start_s < a.end_s - TIME_TOL_S:
                problems.append(f"pad {pad} charges uavs {a.uav} and {b.uav} at once")
    for w in (e for e in timeline if e.kind == "wait"):
        # during a wait every pad must be busy: at its start, pads charges must cover the instant
        covering = sum(
            1 for e in charges if e.start_s <= w.start_s + TIME_TOL_S and e.end_s > w.start_s + TIME_TOL_S
        )
        if covering < pads:
            problems.append(f"uav {w.uav} waits at t = {w.start_s:.3f} s while a pad is free")
    arrivals = {}
    for e in timeline:
        if e.kind == "flight":
            arrivals[(e.uav, e.trip)] = e.end_s
    landed = [e for e in charges if (e.uav, e.trip) in arrivals]
    if len(landed) < len(charges):
        problems.append("a charge without the flight that lands before it")
    served = sorted(landed, key=lambda e: (arrivals[(e.uav, e.trip)], e.uav))
    for a, b in zip(served, served[1:]):
        if b.start_s < a.start_s - TIME_TOL_S:
            problems.append(
                f"uav {b.uav} (trip {b.trip}) charges before uav {a.uav} (trip {a.trip}), which landed first"
            )
    return problems
