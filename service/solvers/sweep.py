"""The sweep construction: petal trips in angular order around the base.

Task points are taken in order of their angle around the base, starting after the widest
angular gap between consecutive points. Each point goes where it lengthens the open trip least
(cheapest insertion among that trip's legs) when the trip then keeps its range (flight plus
task hovers as distance, `Instance.max_trip_distance_m`); otherwise the open trip is closed and
the point opens the next one. With the base far from most points relative to the range (the
short-trip regime: R/s near 2, a few points per trip past a long commute), trips then sit side
by side as petals, which our refinement improves further than it does Clarke-Wright's merges;
with the base among the points it does not (`sweep_pays`).

`classical_start` is the one place that picks the classical start for an instance.
"""

from __future__ import annotations

import math

import numpy as np

from service.core.features import normalised_trip_range
from service.core.instance import Instance
from service.solvers.clarke_wright import clarke_wright_trips

SWEEP_MAX_RANGE_NORM = 3.0  # R/s at most this: the short-trip regime
SWEEP_MIN_POINTS = 700  # at n = 500 and 100 ms Clarke-Wright's start refined better (rule 27)
SWEEP_MAX_BUDGET_MS = 300.0  # time left to plan; 300 ms judged by rule 28c (0.983), longer not yet

SWEEP = "sweep"
CLARKE_WRIGHT = "clarke-wright"
START_LABELS = {SWEEP: "the sweep's start", CLARKE_WRIGHT: "Clarke-Wright's start"}  # for reasons


def sweep_pays(instance: Instance) -> bool:
    """True when the sweep is the better classical start for `instance` (benchmarks/results/
    large_short/rule_session27.md): short trips, many points, no start state."""
    return (
        instance.start is None
        and instance.n_points >= SWEEP_MIN_POINTS
        and normalised_trip_range(instance) <= SWEEP_MAX_RANGE_NORM
    )


def classical_start(instance: Instance, available_ms: float) -> tuple[str, list[list[int]]]:
    """The classical start for `instance` with `available_ms` left to plan, (its name, its
    trips): the sweep where it pays and the budget is short (benchmarks/results/large_short/
    rule_session27c.md, rule_session28c.md), else Clarke-Wright."""
    if available_ms <= SWEEP_MAX_BUDGET_MS and sweep_pays(instance):
        return SWEEP, sweep_trips(instance)
    return CLARKE_WRIGHT, clarke_wright_trips(instance)


def sweep_trips(instance: Instance) -> list[list[int]]:
    """Trips (lists of task-point indices 1..n) from one angular sweep around the base."""
    xy = instance.coords_m
    n = instance.n_points
    limit_m = instance.max_trip_distance_m
    hover_m = instance.hover_m
    depot_m = instance.depot_distance_m
    rel = xy[1:] - xy[0]
    angle = np.arctan2(rel[:, 1], rel[:, 0])
    order = np.argsort(angle, kind="stable")
    ordered = angle[order]
    gaps = np.diff(np.r_[ordered, ordered[0] + 2.0 * math.pi])
    order = np.roll(order, -((int(np.argmax(gaps)) + 1) % n)) + 1

    x_m, y_m = xy[:, 0], xy[:, 1]
    trips: list[list[int]] = []
    trip: list[int] = []  # the open trip
    length_m = 0.0
    for p in order.tolist():
        if trip:
            path = np.array([0, *trip, 0])
            ax, ay = x_m[path[:-1]], y_m[path[:-1]]
            bx, by = x_m[path[1:]], y_m[path[1:]]
            px, py = x_m[p], y_m[p]
            added = np.hypot(ax - px, ay - py) + np.hypot(bx - px, by - py) - np.hypot(ax - bx, ay - by)
            leg = int(np.argmin(added))
            if length_m + added[leg] + hover_m[p] <= limit_m:
                trip.insert(leg, p)
                length_m += float(added[leg]) + float(hover_m[p])
                continue
            trips.append(trip)
        trip = [p]
        length_m = 2.0 * float(depot_m[p]) + float(hover_m[p])
    trips.append(trip)
    return trips
