"""The route evaluator: strict feasibility and every reported figure (PROBLEM.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.instance import FEASIBILITY_RTOL, Instance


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

    @property
    def mission_time_s(self) -> float:
        return self.flight_time_s + self.hover_charge_time_s


def route_problems(instance: Instance, route) -> list[str]:
    """Every rule the route breaks (empty when feasible)."""
    r = np.asarray(route)
    n = instance.n_points
    if r.ndim != 1 or len(r) < 3:
        return ["a route must start at 0, visit at least one point and end at 0"]
    if not np.issubdtype(r.dtype, np.integer):
        return ["route indices must be integers"]
    problems = []
    if r[0] != 0 or r[-1] != 0:
        problems.append("the route must start and end at the base station (index 0)")
    out_of_range = r[(r < 0) | (r > n)]
    if len(out_of_range):
        return problems + [f"indices out of range 0..{n}: {sorted(set(out_of_range.tolist()))[:20]}"]
    if np.any((r[1:] == 0) & (r[:-1] == 0)):
        problems.append("two 0s in a row (an empty trip)")
    counts = np.bincount(r, minlength=n + 1)[1:]
    missing = np.flatnonzero(counts == 0) + 1
    repeated = np.flatnonzero(counts > 1) + 1
    if len(missing):
        problems.append(f"points never visited: {missing.tolist()[:20]}")
    if len(repeated):
        problems.append(f"points visited more than once: {repeated.tolist()[:20]}")
    if problems:
        return problems
    distance_m, _ = _trip_distances(instance, r)
    limit = instance.max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
    for k in np.flatnonzero(distance_m > limit):
        problems.append(
            f"trip {int(k)} is {distance_m[k]:.3f} m, longer than the safe range "
            f"{instance.max_trip_distance_m:.3f} m"
        )
    return problems


def _leg_distances(instance: Instance, r: np.ndarray) -> np.ndarray:
    xy = instance.coords_m[r]
    return np.hypot(*(xy[1:] - xy[:-1]).T)


def _trip_distances(instance: Instance, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-trip distance and the trip number of every leg."""
    leg_m = _leg_distances(instance, r)
    trip_of_leg = np.cumsum(r[:-1] == 0) - 1
    return np.bincount(trip_of_leg, weights=leg_m), trip_of_leg


def evaluate_route(instance: Instance, route) -> RouteEvaluation:
    """Cost and per-leg/per-trip figures; raises InfeasibleRouteError for a broken route."""
    problems = route_problems(instance, route)
    if problems:
        raise InfeasibleRouteError(problems)
    r = np.asarray(route, dtype=np.int64)
    leg_m = _leg_distances(instance, r)
    trip_of_leg = np.cumsum(r[:-1] == 0) - 1
    n_trips = int(trip_of_leg[-1]) + 1
    trip_m = np.bincount(trip_of_leg, weights=leg_m, minlength=n_trips)

    energy = instance.energy
    e_full = energy.battery_j
    used_after_j = energy.flight_energy_j(_cumsum_within_groups(leg_m, trip_of_leg))
    used_before_j = used_after_j - energy.flight_energy_j(leg_m)
    energy_depart_j = e_full - used_before_j
    energy_no_harvest_j = e_full - used_after_j

    is_final = r[1:] == 0
    harvested_j = np.zeros_like(leg_m)
    gain = np.minimum(energy.approach_harvest_j(leg_m[is_final]), e_full - energy_no_harvest_j[is_final])
    harvested_j[is_final] = gain
    energy_arrive_j = energy_no_harvest_j + harvested_j

    arrive_at_base_j = energy_arrive_j[is_final]
    hover_s = energy.recharge_s(e_full - arrive_at_base_j, 0.0)
    legs = LegFigures(
        from_node=r[:-1].copy(),
        to_node=r[1:].copy(),
        distance_m=leg_m,
        flight_s=energy.flight_time_s(leg_m),
        soc_depart=energy_depart_j / e_full,
        soc_arrive=energy_arrive_j / e_full,
        harvested_j=harvested_j,
    )
    zeros = np.flatnonzero(r == 0)
    trips = [
        TripFigures(
            points=r[zeros[k] + 1 : zeros[k + 1]].tolist(),
            distance_m=float(trip_m[k]),
            flight_s=float(energy.flight_time_s(trip_m[k])),
            soc_at_return=float(arrive_at_base_j[k] / e_full),
            hover_charge_s=float(hover_s[k]),
        )
        for k in range(n_trips)
    ]
    final_recharge_s = float(hover_s[-1])
    counted_hover_s = float(energy.counted_recharge_s(hover_s))
    distance_m = float(leg_m.sum())
    return RouteEvaluation(
        route=r.tolist(),
        legs=legs,
        trips=trips,
        distance_m=distance_m,
        flight_time_s=float(energy.flight_time_s(distance_m)),
        hover_charge_time_s=counted_hover_s,
        final_recharge_s=final_recharge_s,
    )


def _cumsum_within_groups(values: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Running sum that restarts at every new (contiguous, sorted) group id."""
    total = np.cumsum(values)
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    offset = np.r_[0.0, total][starts]
    return total - np.repeat(offset, np.diff(np.r_[starts, len(values)]))


def mission_time_s(instance: Instance, route) -> float:
    return evaluate_route(instance, route).mission_time_s
