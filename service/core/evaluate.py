"""The route evaluator: strict feasibility and every reported figure (PROBLEM.md sections 4, 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.instance import FEASIBILITY_RTOL, Instance
from service.core.start import START_NODE


class InfeasibleRouteError(ValueError):
    """A route breaks a rule of PROBLEM.md section 4; `problems` lists every break found."""

    def __init__(self, problems: list[str]):
        super().__init__("; ".join(problems))
        self.problems = problems


@dataclass(frozen=True)
class LegFigures:
    """Per-leg arrays, all of length len(route) - 1."""

    from_node: np.ndarray
    to_node: np.ndarray
    distance_m: np.ndarray
    flight_s: np.ndarray
    soc_depart: np.ndarray
    soc_arrive: np.ndarray
    harvested_j: np.ndarray


@dataclass(frozen=True)
class TripFigures:
    points: list[int]
    distance_m: float
    flight_s: float
    soc_at_return: float
    hover_charge_s: float


@dataclass(frozen=True)
class RouteEvaluation:
    route: list[int]
    legs: LegFigures
    trips: list[TripFigures]
    distance_m: float
    flight_time_s: float
    hover_charge_time_s: float
    final_recharge_s: float
    task_hover_time_s: float = 0.0

    @property
    def mission_time_s(self) -> float:
        return self.flight_time_s + self.task_hover_time_s + self.hover_charge_time_s


def route_problems(instance: Instance, route) -> list[str]:
    """Every rule the route breaks (empty when feasible)."""
    r = np.asarray(route)
    n = instance.n_points
    first = START_NODE if instance.start is not None else 0
    where = (
        "start at the UAV's start (index -1) and end at the base station (index 0)"
        if instance.start is not None
        else "start and end at the base station (index 0)"
    )
    if r.ndim != 1 or len(r) < 3:
        return [f"a route must start at {first}, visit at least one point and end at 0"]
    if not np.issubdtype(r.dtype, np.integer):
        return ["route indices must be integers"]
    problems = []
    if r[0] != first or r[-1] != 0:
        problems.append(f"the route must {where}")
    body = r[1:]
    out_of_range = body[(body < 0) | (body > n)]
    if len(out_of_range):
        return problems + [f"indices out of range 0..{n}: {sorted(set(out_of_range.tolist()))[:20]}"]
    if np.any((body[1:] == 0) & (body[:-1] == 0)) or (first == 0 and body[0] == 0):
        problems.append("two 0s in a row (an empty trip)")
    counts = np.bincount(body, minlength=n + 1)[1:]
    missing = np.flatnonzero(counts == 0) + 1
    repeated = np.flatnonzero(counts > 1) + 1
    if len(missing):
        problems.append(f"points never visited: {missing.tolist()[:20]}")
    if len(repeated):
        problems.append(f"points visited more than once: {repeated.tolist()[:20]}")
    committed = list(instance.start.committed) if instance.start is not None else []
    if committed and body[: len(committed)].tolist() != committed:
        problems.append(f"the route must fly the committed points {committed[:20]} first, in order")
    if problems:
        return problems
    legs = _legs(instance, r)
    for k in np.flatnonzero(legs.trip_energy_m > legs.trip_range_m * (1.0 + FEASIBILITY_RTOL)):
        hovers = " with its task hovers" if instance.hover_s is not None else ""
        problems.append(
            f"trip {int(k)} is {legs.trip_energy_m[k]:.3f} m{hovers}, longer than the safe range "
            f"{legs.trip_range_m[k]:.3f} m"
        )
    return problems


@dataclass(frozen=True)
class _Legs:
    """A route's legs and trips: lengths, the trip of each leg, the energy-equivalent trip lengths."""

    leg_m: np.ndarray
    hover_m_at_arrival: np.ndarray  # the task hover at each leg's arrival node, as distance
    trip_of_leg: np.ndarray
    trip_m: np.ndarray
    trip_energy_m: np.ndarray  # flight plus task hovers as distance
    trip_range_m: np.ndarray  # R, or the start's first-trip range for trip 0


def _legs(instance: Instance, r: np.ndarray) -> _Legs:
    n = instance.n_points
    positions = np.vstack([instance.coords_m, instance.start_position_m[None, :]])
    nodes = np.where(r == START_NODE, n + 1, r)
    xy = positions[nodes]
    leg_m = np.hypot(*(xy[1:] - xy[:-1]).T)
    hover_m = np.append(instance.hover_m, 0.0)[nodes[1:]]
    trip_of_leg = np.cumsum(r[:-1] == 0) - (1 if r[0] == 0 else 0)
    n_trips = int(trip_of_leg[-1]) + 1
    trip_m = np.bincount(trip_of_leg, weights=leg_m, minlength=n_trips)
    trip_energy_m = trip_m + np.bincount(trip_of_leg, weights=hover_m, minlength=n_trips)
    trip_range_m = np.full(n_trips, instance.max_trip_distance_m)
    trip_range_m[0] = instance.first_trip_range_m
    return _Legs(leg_m, hover_m, trip_of_leg, trip_m, trip_energy_m, trip_range_m)


def evaluate_route(instance: Instance, route) -> RouteEvaluation:
    """Cost and per-leg/per-trip figures; raises InfeasibleRouteError for a broken route."""
    problems = route_problems(instance, route)
    if problems:
        raise InfeasibleRouteError(problems)
    r = np.asarray(route, dtype=np.int64)
    legs = _legs(instance, r)
    leg_m, trip_of_leg, trip_m = legs.leg_m, legs.trip_of_leg, legs.trip_m
    n_trips = len(trip_m)

    energy = instance.energy
    e_full = energy.battery_j
    depart_trip_j = np.full(n_trips, e_full)
    if instance.start is not None:
        depart_trip_j[0] = instance.start.soc * e_full
    # each leg spends its flight, then the task hover at its arrival point
    spent_j = energy.flight_energy_j(leg_m) + energy.flight_energy_j(legs.hover_m_at_arrival)
    used_through_j = _cumsum_within_groups(spent_j, trip_of_leg)
    energy_depart_j = depart_trip_j[trip_of_leg] - (used_through_j - spent_j)
    energy_no_harvest_j = energy_depart_j - energy.flight_energy_j(leg_m)

    is_final = r[1:] == 0
    harvested_j = np.zeros_like(leg_m)
    gain = np.minimum(energy.approach_harvest_j(leg_m[is_final]), e_full - energy_no_harvest_j[is_final])
    harvested_j[is_final] = gain
    energy_arrive_j = energy_no_harvest_j + harvested_j

    arrive_at_base_j = energy_arrive_j[is_final]
    hover_s = energy.recharge_s(e_full - arrive_at_base_j, 0.0)
    leg_figures = LegFigures(
        from_node=r[:-1].copy(),
        to_node=r[1:].copy(),
        distance_m=leg_m,
        flight_s=energy.flight_time_s(leg_m),
        soc_depart=energy_depart_j / e_full,
        soc_arrive=energy_arrive_j / e_full,
        harvested_j=harvested_j,
    )
    trips = _trip_figures(instance, r, trip_m, arrive_at_base_j, hover_s)
    final_recharge_s = float(hover_s[-1])
    counted_hover_s = float(energy.counted_recharge_s(hover_s))
    distance_m = float(leg_m.sum())
    return RouteEvaluation(
        route=r.tolist(),
        legs=leg_figures,
        trips=trips,
        distance_m=distance_m,
        flight_time_s=float(energy.flight_time_s(distance_m)),
        hover_charge_time_s=counted_hover_s,
        final_recharge_s=final_recharge_s,
        task_hover_time_s=instance.task_hover_time_s,
    )


def _trip_figures(instance: Instance, r: np.ndarray, trip_m, arrive_at_base_j, hover_s) -> list[TripFigures]:
    """Per-trip figures: the points between returns to base (the first trip's after the start)."""
    energy, e_full = instance.energy, instance.energy.battery_j
    ends = np.flatnonzero(r == 0)
    starts = np.r_[0, ends[:-1]] if r[0] != 0 else ends[:-1]
    stops = ends if r[0] != 0 else ends[1:]
    return [
        TripFigures(
            points=r[starts[k] + 1 : stops[k]].tolist(),
            distance_m=float(trip_m[k]),
            flight_s=float(energy.flight_time_s(trip_m[k])),
            soc_at_return=float(arrive_at_base_j[k] / e_full),
            hover_charge_s=float(hover_s[k]),
        )
        for k in range(len(trip_m))
    ]


def _cumsum_within_groups(values: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Running sum that restarts at every new (contiguous, sorted) group id."""
    total = np.cumsum(values)
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    offset = np.r_[0.0, total][starts]
    return total - np.repeat(offset, np.diff(np.r_[starts, len(values)]))


def mission_time_s(instance: Instance, route) -> float:
    return evaluate_route(instance, route).mission_time_s
