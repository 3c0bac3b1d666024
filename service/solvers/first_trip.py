"""Planning from a start state (PROBLEM.md section 6) with any solver that plans from the base.

The UAV flies its committed points first, then the rest of its first trip from there with
the charge it has left, home, and every later trip from the base with a full battery. So:

1. `base_problem`: the points not committed, as an instance at the base with a full
   battery (hover times kept), which any solver routes (Clarke-Wright, the policy, PyVRP);
2. `attach_first_trip`: the first trip is the committed points followed by the best of
   "straight home", any one of those trips flown from where the committed points end
   (either way round), then more points inserted into it where that shortens the mission;
3. the trips left stay base trips (refine them as a base problem: `split_first_trip`).

The result is trips in the start convention of `service.core.trips` (trips[0] is the first
trip, possibly only the committed points or empty).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.core.instance import FEASIBILITY_RTOL, Instance


@dataclass(frozen=True)
class BaseProblem:
    """The instance of the free points at the base, and the original index of each of its nodes."""

    instance: Instance
    original: np.ndarray  # (m+1,) original node index of each local node (0: the base)

    def to_original(self, trips) -> list[list[int]]:
        return [[int(self.original[p]) for p in trip] for trip in trips]

    def to_local(self, trips) -> list[list[int]]:
        local = {int(o): i for i, o in enumerate(self.original)}
        return [[local[int(p)] for p in trip] for trip in trips]


def free_points(instance: Instance) -> list[int]:
    committed = set(instance.start.committed) if instance.start is not None else set()
    return [p for p in range(1, instance.n_points + 1) if p not in committed]


def base_problem(instance: Instance, points: list[int] | None = None) -> BaseProblem | None:
    """The given (default: uncommitted) points at the base with a full battery; None when none."""
    points = free_points(instance) if points is None else list(points)
    if not points:
        return None
    hover = None if instance.hover_s is None else instance.hover_s[points]
    sub = Instance(
        coords_m=instance.coords_m[[0, *points]],
        uav=instance.uav,
        charger=instance.charger,
        recharge_after_last_trip=instance.recharge_after_last_trip,
        hover_s=None if hover is None else np.concatenate([[0.0], hover]),
    )
    return BaseProblem(sub, np.array([0, *points], dtype=np.int64))


class _FirstTrip:
    """The first trip's geometry: where it continues from after the committed points, and the range left."""

    def __init__(self, instance: Instance):
        start = instance.start
        self.instance = instance
        self.committed = list(start.committed)
        self.xy = instance.coords_m
        origin = instance.coords_m[self.committed[-1]] if self.committed else start.position_m
        self.origin_xy = origin
        self.range_m = instance.first_trip_range_m * (1.0 + FEASIBILITY_RTOL) - instance.committed_path_m
        self.hover_m = instance.hover_m

    def dist(self, a, b) -> float:
        """Distance between two positions given as node indices (None: the origin)."""
        pa = self.origin_xy if a is None else self.xy[a]
        pb = self.origin_xy if b is None else self.xy[b]
        return float(math.hypot(pa[0] - pb[0], pa[1] - pb[1]))

    def length_m(self, tail: list[int]) -> float:
        """Range the tail (points after the committed ones) uses from the origin home, hovers included."""
        path = [None, *tail, 0]
        legs = sum(self.dist(a, b) for a, b in zip(path[:-1], path[1:]))
        return legs + float(sum(self.hover_m[p] for p in tail))

    def fits(self, tail: list[int]) -> bool:
        return self.length_m(tail) <= self.range_m


def _trip_m(instance: Instance, trip: list[int]) -> float:
    path = [0, *trip, 0]
    xy = instance.coords_m[path]
    return float(np.hypot(*(xy[1:] - xy[:-1]).T).sum()) + float(instance.hover_m[trip].sum())


def attach_first_trip(instance: Instance, base_trips: list[list[int]]) -> list[list[int]]:
    """Trips in the start convention: the committed points plus the best tail, then the base trips
    left (in original indices; `base_trips` are trips of free points in original indices)."""
    first = _FirstTrip(instance)
    trips = [list(t) for t in base_trips if len(t)]
    # the cost of the first trip's tail is its length minus what its points' base trip would cost
    best_tail: list[int] = []
    best_gain = 0.0  # over "straight home": flying a base trip from here saves its base legs
    home_m = first.length_m([])
    best_index = None
    for k, trip in enumerate(trips):
        for tail in (trip, trip[::-1]):
            if not first.fits(tail):
                continue
            gain = home_m + _trip_m(instance, trip) - first.length_m(tail)
            if gain > best_gain + 1e-9:
                best_gain, best_tail, best_index = gain, list(tail), k
    if best_index is not None:
        trips.pop(best_index)
    tail, trips = _insert_points(instance, first, best_tail, trips)
    return [first.committed + tail, *trips]


INSERTION_CANDIDATES = 40  # points nearest the first trip's origin considered for insertion
MAX_INSERTIONS = 32


def _insert_points(instance: Instance, first: _FirstTrip, tail: list[int], trips: list[list[int]]):
    """Move single points from base trips into the first trip's tail while that shortens the total
    (cheapest insertion against the saving of leaving its trip), among the points nearest the
    first trip's origin. Each round scores every (candidate, position) pair at once from the
    insertion's added length; ties go to the earlier candidate, then the earlier position."""
    where = {p: k for k, trip in enumerate(trips) for p in trip}
    if not where:
        return tail, trips
    xy, hover_m = instance.coords_m, instance.hover_m
    points = np.fromiter(where, dtype=np.int64)
    near = points[np.argsort(np.hypot(*(xy[points] - first.origin_xy).T), kind="stable")]
    candidates = near[:INSERTION_CANDIDATES]
    saved = {}  # candidate -> what leaving its base trip saves (until that trip changes)

    def saving(p: int) -> float:
        if p not in saved:
            trip = trips[where[p]]
            rest = [q for q in trip if q != p]
            saved[p] = _trip_m(instance, trip) - (_trip_m(instance, rest) if rest else 0.0)
        return saved[p]

    for _ in range(MAX_INSERTIONS):
        live = np.array([p for p in candidates.tolist() if p in where], dtype=np.int64)
        if not len(live):
            break
        path_xy = np.vstack([first.origin_xy, xy[tail].reshape(-1, 2), xy[0]])
        legs = np.hypot(*(path_xy[1:] - path_xy[:-1]).T)
        to_path = np.hypot(*(xy[live][:, None, :] - path_xy[None, :, :]).transpose(2, 0, 1))
        added = to_path[:, :-1] + to_path[:, 1:] - legs[None, :] + hover_m[live][:, None]
        gain = np.array([saving(int(p)) for p in live])[:, None] - added
        tail_m = first.length_m(tail)
        gain[(gain <= 1e-6) | (tail_m + added > first.range_m)] = -np.inf
        while True:
            flat = int(np.argmax(gain))
            c, pos = divmod(flat, gain.shape[1])
            if not np.isfinite(gain[c, pos]):
                return tail, [t for t in trips if t]
            candidate = tail[:pos] + [int(live[c])] + tail[pos:]
            if first.fits(candidate):  # the exact length decides at the range's edge
                break
            gain[c, pos] = -np.inf
        p = int(live[c])
        tail = candidate
        k = where.pop(p)
        trips[k] = [q for q in trips[k] if q != p]
        for q in trips[k]:
            saved.pop(q, None)
    return tail, [t for t in trips if t]


def split_first_trip(instance: Instance, trips: list[list[int]]) -> tuple[list[int], list[list[int]]]:
    """(first trip, the base trips) of trips in the start convention."""
    return list(trips[0]) if len(trips) else [], [list(t) for t in trips[1:] if len(t)]
