"""The independent fleet evaluator (PROBLEM.md sections 7, 8).

At one charging site each UAV's route is checked and costed by the single-UAV evaluator on a
per-UAV `Instance` (the base and that UAV's points). With several sites (section 8) each trip is
recomputed from its departure site (or start) to its landing site with the landing site's charger
(`EnergyModel` of that site: flight energy, harvest on the final leg, recharge). Then the pad
schedule is simulated per site (`fleet_pads.simulate_pads`) and checked
(`fleet_pads.schedule_problems`). It reports waits, finish times, the makespan and the total.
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
from service.core.fleet_instance import FleetInstance, node_site, site_node
from service.core.fleet_pads import PadUse, schedule_problems, simulate_pads
from service.core.instance import FEASIBILITY_RTOL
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
    trip_sites: tuple[tuple[int, int], ...] = ()  # per trip: (departure site or -1 the start, landing site)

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
    committed = list(fleet.committed(i))
    if committed and r[1 : 1 + len(committed)] != committed:
        raise InfeasibleRouteError(
            [f"uavs[{i}]: the route must fly its committed points {committed[:20]} first"]
        )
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


def _is_site(fleet: FleetInstance, x: int) -> bool:
    return x == 0 or (x <= -2 and node_site(x) < fleet.n_sites)


def _split_site_route(fleet: FleetInstance, i: int, r: list[int]) -> list[tuple[int, list[int], int]]:
    """UAV i's route over several sites as trips (departure node: a site index or -1, points,
    landing site); raises InfeasibleRouteError for a malformed route (section 8)."""
    first = START_NODE if fleet.uavs[i].start is not None else 0
    name = f"uavs[{i}] ({fleet.uavs[i].id})"
    if not r or r[0] != first:
        raise InfeasibleRouteError([f"{name}: the route must start at {first}"])
    if r == [0]:
        return []
    trips, origin, points = [], r[0], []
    for x in r[1:]:
        if _is_site(fleet, x):
            if not points and origin != START_NODE and node_site(origin) == node_site(x):
                raise InfeasibleRouteError([f"{name}: site {x} twice in a row (an empty trip)"])
            trips.append((origin, points, node_site(x)))
            origin, points = x, []
        elif 1 <= x <= fleet.n_points:
            points.append(x)
        else:
            raise InfeasibleRouteError([f"{name}: index {x} is neither a site nor a task point"])
    if points or not trips:
        raise InfeasibleRouteError([f"{name}: the route must end at a charging site"])
    visited = [p for _, pts, _ in trips for p in pts]
    if len(set(visited)) != len(visited):
        raise InfeasibleRouteError([f"{name}: points visited twice"])
    return trips


def _evaluate_uav_sites(fleet: FleetInstance, i: int, route) -> tuple[RouteEvaluation, list[tuple[int, int]]]:
    """UAV i's route over several sites (section 8), trip by trip: the flight energy, task hovers and
    safety rule of sections 4 and 6, the harvest on the final leg and the recharge at the landing
    site with that site's charger. Returns the evaluation and each trip's (departure, landing) sites."""
    r = [int(x) for x in route]
    trips = _split_site_route(fleet, i, r)
    start = fleet.uavs[i].start
    energy = fleet.energy(i)
    e_full = energy.battery_j
    site_xy = fleet.site_xy_m
    hover_m = fleet.hover_m(i)
    leg_rows: list[tuple] = []
    figures, recharges, problems, sites = [], [], [], []
    for k, (origin, points, land) in enumerate(trips):
        at_start = origin == START_NODE
        origin_xy = start.position_m if at_start else site_xy[node_site(origin)]
        xy = np.vstack([origin_xy[None, :], fleet.coords_m[points].reshape(-1, 2), site_xy[land][None, :]])
        leg_m = np.hypot(*(xy[1:] - xy[:-1]).T)
        hover_at = np.r_[hover_m[points], 0.0]
        soc = start.soc if at_start else 1.0
        limit_m = energy.trip_range_m(soc) if at_start else energy.max_trip_distance_m
        need_m = float(leg_m.sum() + hover_at.sum())
        if need_m > limit_m * (1.0 + FEASIBILITY_RTOL):
            problems.append(
                f"uavs[{i}] ({fleet.uavs[i].id}): trip {k} is {need_m:.3f} m with its task hovers, longer "
                f"than the safe range {limit_m:.3f} m"
            )
            continue
        spent_j = energy.flight_energy_j(leg_m) + energy.flight_energy_j(hover_at)
        depart_j = soc * e_full - (np.cumsum(spent_j) - spent_j)
        no_harvest_j = depart_j - energy.flight_energy_j(leg_m)
        landing = fleet.energy(i, land)  # the landing site's charger
        gain = float(landing.landing_harvest_j(no_harvest_j[-1], leg_m[-1]))
        arrive_j = no_harvest_j.copy()
        arrive_j[-1] += gain
        recharge = float(landing.recharge_s(e_full - arrive_j[-1], 0.0))
        nodes = [origin, *points, site_node(land)]
        for a in range(len(leg_m)):
            leg_rows.append(
                (
                    nodes[a],
                    nodes[a + 1],
                    float(leg_m[a]),
                    float(energy.flight_time_s(leg_m[a])),
                    float(depart_j[a] / e_full),
                    float(arrive_j[a] / e_full),
                    gain if a == len(leg_m) - 1 else 0.0,
                )
            )
        distance = float(leg_m.sum())
        figures.append(
            TripFigures(
                list(points),
                distance,
                float(energy.flight_time_s(distance)),
                float(arrive_j[-1] / e_full),
                recharge,
            )
        )
        recharges.append(recharge)
        sites.append((START_NODE if at_start else node_site(origin), land))
    if problems:
        raise InfeasibleRouteError(problems)
    cols = list(zip(*leg_rows)) if leg_rows else [()] * 7
    legs = LegFigures(
        np.array(cols[0], dtype=np.int64),
        np.array(cols[1], dtype=np.int64),
        *(np.array(c, dtype=np.float64) for c in cols[2:]),
    )
    distance_m = float(sum(t.distance_m for t in figures))
    counted = float(energy.counted_recharge_s(np.array(recharges))) if recharges else 0.0
    visited = [p for t in figures for p in t.points]
    task_hover = 0.0 if fleet.hover_s is None or not visited else float(fleet.hover_s[visited].sum())
    evaluation = RouteEvaluation(
        r,
        legs,
        figures,
        distance_m,
        float(energy.flight_time_s(distance_m)),
        counted,
        recharges[-1] if recharges else 0.0,
        task_hover,
    )
    return evaluation, sites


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
            if fleet.sites:
                evaluations.append(_evaluate_uav_sites(fleet, i, route))
            else:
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
    """Check and cost one route per UAV (in `fleet.uavs` order, global indices; with several sites,
    site k >= 1 is index -(k+1)); raises InfeasibleRouteError listing every broken rule."""
    evaluated = _evaluate_all(fleet, routes)
    if fleet.sites:
        evaluations = [ev for ev, _ in evaluated]
        trip_sites = [tuple(s) for _, s in evaluated]
        pads = fleet.site_pads
    else:
        evaluations = evaluated
        trip_sites = [
            tuple(
                (START_NODE if k == 0 and fleet.uavs[u].start is not None else 0, 0)
                for k in range(len(ev.trips))
            )
            for u, ev in enumerate(evaluations)
        ]
        pads = fleet.pads
    durations = [_trip_durations(fleet, ev) for ev in evaluations]
    away = [d[0] for d in durations]
    charge = [d[1] for d in durations]
    landing = [[land for _, land in sites] for sites in trip_sites]
    waits, starts, pad_of, finish = simulate_pads(pads, away, charge, landing if fleet.sites else None)
    timeline: list[PadUse] = []
    figures = []
    for u, ev in enumerate(evaluations):
        t = 0.0
        for k in range(len(away[u])):
            site = landing[u][k]
            timeline.append(PadUse(u, "flight", k, t, t + away[u][k], site=site))
            t += away[u][k]
            if charge[u][k] > 0.0:
                if waits[u][k] > 0.0:
                    timeline.append(PadUse(u, "wait", k, t, starts[u][k], site=site))
                timeline.append(
                    PadUse(u, "charge", k, starts[u][k], starts[u][k] + charge[u][k], pad_of[u][k], site)
                )
                t = starts[u][k] + charge[u][k]
        figures.append(
            UavFigures(
                u, fleet.uavs[u].id, ev, tuple(waits[u]), tuple(starts[u]), finish[u], tuple(trip_sites[u])
            )
        )
    problems = schedule_problems(pads, timeline)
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
