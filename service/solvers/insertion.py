"""Cheapest feasible insertion: complete partial trips with the points they miss.

Used to repair a plan the UAV already flies (an incumbent) when the request adds points: each
missing point goes where it lengthens the trips least while every trip keeps its range rule
(flight plus task hovers as distance; a start's first trip from the start with its own range,
its committed points first), or into a trip of its own.
"""

from __future__ import annotations

import math

from service.core.instance import FEASIBILITY_RTOL, Instance


class _Trips:
    """Trips with their lengths (flight plus task hovers as distance) and ranges."""

    def __init__(self, instance: Instance, trips: list[list[int]]):
        self.instance = instance
        self.xy = instance.coords_m
        self.hover_m = instance.hover_m
        self.from_start = instance.start is not None
        self.trips = [list(t) for t in trips]
        self.fixed = len(instance.start.committed) if self.from_start else 0

    def origin(self, k: int):
        return self.instance.start_position_m if self.from_start and k == 0 else self.xy[0]

    def range_m(self, k: int) -> float:
        first = self.from_start and k == 0
        limit = self.instance.first_trip_range_m if first else self.instance.max_trip_distance_m
        return limit * (1.0 + FEASIBILITY_RTOL)

    def length_m(self, k: int, trip: list[int]) -> float:
        path = [self.origin(k), *(self.xy[p] for p in trip), self.xy[0]]
        legs = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(path[:-1], path[1:]))
        return legs + float(sum(self.hover_m[p] for p in trip))

    def best_insertion(self, point: int):
        """(added length, trip, position) of the cheapest feasible place for `point`, or None."""
        best = None
        for k, trip in enumerate(self.trips):
            base_m = self.length_m(k, trip)
            first_free = self.fixed if (self.from_start and k == 0) else 0
            for pos in range(first_free, len(trip) + 1):
                candidate = trip[:pos] + [point] + trip[pos:]
                length = self.length_m(k, candidate)
                if length <= self.range_m(k) and (best is None or length - base_m < best[0]):
                    best = (length - base_m, k, pos)
        return best


def insert_missing(instance: Instance, trips: list[list[int]], missing) -> list[list[int]]:
    """`trips` (the start convention when the instance has a start) with every point of `missing`
    inserted at its cheapest feasible place, farthest from the base first; a point that fits
    nowhere gets a trip of its own (always feasible: `Instance.validate`)."""
    state = _Trips(instance, trips)
    if state.from_start and not state.trips:
        state.trips = [list(instance.start.committed)]
    d0 = instance.depot_distance_m
    for point in sorted(missing, key=lambda p: -d0[p]):
        place = state.best_insertion(int(point))
        if place is None:
            state.trips.append([int(point)])
            continue
        _, k, pos = place
        state.trips[k].insert(pos, int(point))
    return state.trips
