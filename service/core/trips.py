"""Trips (lists of task points between returns to base) and their mission-time order.

Hover time after a trip depends only on its energy (flight plus task hovers) and its
final leg, and only the last trip's recharge is free (unless `recharge_after_last_trip`).
So the best order flies every trip in the direction with the longer final leg (more
in-flight harvest) and flies last the trip whose recharge would take longest.

With a start state (PROBLEM.md section 6) `trips[0]` is the first trip, flown from the
start (committed points first; it may be empty: straight home). It keeps its place and
direction; the other trips are ordered as above.
"""

from __future__ import annotations

import numpy as np

from service.core.instance import Instance
from service.core.start import START_NODE


def route_to_trips(route) -> list[list[int]]:
    """The trips of a route; a route from the start (-1) keeps its first trip, even empty."""
    nodes = list(route)
    from_start = bool(nodes) and nodes[0] == START_NODE
    trips: list[list[int]] = [[]]
    for node in nodes[1:]:
        if node == 0:
            trips.append([])
        else:
            trips[-1].append(int(node))
    if from_start:
        return [trips[0]] + [t for t in trips[1:] if t]
    return [t for t in trips if t]


def trips_to_route(trips, from_start: bool = False) -> list[int]:
    """The route flying `trips` in order; `from_start`: from the start (-1), trips[0] first."""
    if from_start:
        first, rest = (list(trips[0]), trips[1:]) if len(trips) else ([], [])
        route = [START_NODE, *(int(p) for p in first), 0]
    else:
        rest = trips
        route = [0]
    for trip in rest:
        if len(trip):
            route.extend(int(p) for p in trip)
            route.append(0)
    return route


def instance_route(instance: Instance, trips) -> list[int]:
    """`trips_to_route` for this instance (from its start when it has one)."""
    return trips_to_route(trips, instance.start is not None)


def _path_m(instance: Instance, trip, origin_xy) -> float:
    pts = np.vstack(
        [origin_xy[None, :], instance.coords_m[np.asarray(trip, dtype=np.int64)], instance.coords_m[:1]]
    )
    return float(np.hypot(*(pts[1:] - pts[:-1]).T).sum())


def trip_distances_m(instance: Instance, trips) -> np.ndarray:
    """Flight distance of each trip (the first one from the start, when the instance has one)."""
    base = instance.coords_m[0]
    first = instance.start_position_m
    return np.array(
        [_path_m(instance, trip, first if k == 0 else base) for k, trip in enumerate(trips)], dtype=np.float64
    )


def trip_hover_m(instance: Instance, trips) -> np.ndarray:
    """Each trip's task hover energy as flight distance."""
    hover = instance.hover_m
    return np.array([float(hover[np.asarray(t, dtype=np.int64)].sum()) for t in trips], dtype=np.float64)


def _departure_deficit_j(instance: Instance, n_trips: int) -> np.ndarray:
    """Energy missing from a full battery at each trip's departure (the start's, for the first)."""
    deficit = np.zeros(n_trips)
    if instance.start is not None and n_trips:
        deficit[0] = (1.0 - instance.start.soc) * instance.battery_j
    return deficit


def order_trips(instance: Instance, trips) -> list[list[int]]:
    """Direction and order of trips that minimise mission time (PROBLEM.md section 4)."""
    if instance.start is not None:
        first = list(trips[0]) if len(trips) else []
        rest = order_trips_from_base(instance, trips[1:])
        return [first, *rest]
    return order_trips_from_base(instance, trips)


def order_trips_from_base(instance: Instance, trips) -> list[list[int]]:
    """`order_trips` for trips that all start at the base."""
    trips = [list(t) for t in trips if len(t)]
    if not trips:
        return []
    d0 = instance.depot_distance_m
    energy_m = trip_distances_m_from_base(instance, trips) + trip_hover_m(instance, trips)
    last_fwd = np.array([d0[t[-1]] for t in trips])
    last_rev = np.array([d0[t[0]] for t in trips])
    hover_fwd = instance.energy.trip_recharge_s(energy_m, last_fwd)
    hover_rev = instance.energy.trip_recharge_s(energy_m, last_rev)
    oriented = [t[::-1] if hr < hf else t for t, hf, hr in zip(trips, hover_fwd, hover_rev)]
    hover = np.minimum(hover_fwd, hover_rev)
    if instance.recharge_after_last_trip:
        return oriented
    last = int(np.argmax(hover))
    return oriented[:last] + oriented[last + 1 :] + [oriented[last]]


def trip_distances_m_from_base(instance: Instance, trips) -> np.ndarray:
    base = instance.coords_m[0]
    return np.array([_path_m(instance, trip, base) for trip in trips], dtype=np.float64)


def ordered_route(instance: Instance, route) -> list[int]:
    return instance_route(instance, order_trips(instance, route_to_trips(route)))


def trips_mission_time_s(instance: Instance, trips) -> float:
    """Mission time of trips flown in the given order and direction (task hovers included)."""
    if not len(trips):
        return 0.0
    d0 = instance.depot_distance_m
    energy = instance.energy
    dist_m = trip_distances_m(instance, trips)
    spent_j = energy.flight_energy_j(dist_m + trip_hover_m(instance, trips))
    spent_j = spent_j + _departure_deficit_j(instance, len(trips))
    final_m = np.array([d0[t[-1]] if len(t) else _start_home_m(instance, k) for k, t in enumerate(trips)])
    recharge_s = energy.recharge_s(spent_j, energy.approach_harvest_j(final_m))
    counted = energy.counted_recharge_s(recharge_s)
    return float(energy.mission_time_s(dist_m.sum(), counted, instance.task_hover_time_s))


def _start_home_m(instance: Instance, k: int) -> float:
    """The final leg of an empty trip: only the first trip from a start may be empty (straight home)."""
    return float(instance.start_distance_m[0]) if k == 0 and instance.start is not None else 0.0
