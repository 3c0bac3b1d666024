"""The independent fleet evaluator (PROBLEM.md section 7).

Each UAV's route is checked and costed by the single-UAV evaluator on a per-UAV `Instance` (the
base and that UAV's points), then the pad schedule is simulated (`fleet_pads.simulate_pads`) and
checked (`fleet_pads.schedule_problems`). It reports waits, finish times, the makespan and the
total.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.evaluate import (
    InfeasibleRouteError,
    LegFigures,
    RouteEvaluation,
    TripFigures,
    evaluate_route,
)
from service.core.fleet_instance import FleetInstance
from service.core.fleet_pads import PadUse, schedule_problems, simulate_pads
from service.core.start import START_NODE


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
