"""Trips (lists of task points between returns to base) and their mission-time order.

Hover time after a trip depends only on its length and its final leg, and only the
last trip's recharge is free (unless `recharge_after_last_trip`). So the best order
flies every trip in the direction with the longer final leg (more in-flight harvest)
and flies last the trip whose recharge would take longest.
"""

from __future__ import annotations

import numpy as np

from service.core.instance import Instance


def route_to_trips(route) -> list[list[int]]:
    trips: list[list[int]] = [[]]
    for node in list(route)[1:]:
        if node == 0:
            trips.append([])
        else:
            trips[-1].append(int(node))
    return [t for t in trips if t]


def trips_to_route(trips) -> list[int]:
    route = [0]
    for trip in trips:
        if len(trip):
            route.extend(int(p) for p in trip)
            route.append(0)
    return route


def trip_distances_m(instance: Instance, trips) -> np.ndarray:
    xy = instance.coords_m
    out = np.empty(len(trips))
    for k, trip in enumerate(trips):
        path = np.concatenate([[0], np.asarray(trip, dtype=np.int64), [0]])
        pts = xy[path]
        out[k] = np.hypot(*(pts[1:] - pts[:-1]).T).sum()
    return out


def order_trips(instance: Instance, trips) -> list[list[int]]:
    """Direction and order of trips that minimise mission time (PROBLEM.md section 4)."""
    trips = [list(t) for t in trips if len(t)]
    if not trips:
        return []
    d0 = instance.depot_distance_m
    dist_m = trip_distances_m(instance, trips)
    last_fwd = np.array([d0[t[-1]] for t in trips])
    last_rev = np.array([d0[t[0]] for t in trips])
    hover_fwd = instance.energy.trip_recharge_s(dist_m, last_fwd)
    hover_rev = instance.energy.trip_recharge_s(dist_m, last_rev)
    oriented = [t[::-1] if hr < hf else t for t, hf, hr in zip(trips, hover_fwd, hover_rev)]
    hover = np.minimum(hover_fwd, hover_rev)
    if instance.recharge_after_last_trip:
        return oriented
    last = int(np.argmax(hover))
    return oriented[:last] + oriented[last + 1 :] + [oriented[last]]


def ordered_route(instance: Instance, route) -> list[int]:
    return trips_to_route(order_trips(instance, route_to_trips(route)))


def trips_mission_time_s(instance: Instance, trips) -> float:
    """Mission time of trips flown in the given order and direction."""
    if not trips:
        return 0.0
    d0 = instance.depot_distance_m
    dist_m = trip_distances_m(instance, trips)
    energy = instance.energy
    recharge_s = energy.trip_recharge_s(dist_m, np.array([d0[t[-1]] for t in trips]))
    return float(energy.mission_time_s(dist_m.sum(), energy.counted_recharge_s(recharge_s)))
