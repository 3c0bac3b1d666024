"""The charging pads (PROBLEM.md sections 7, 8): the schedule and its checks, per charging site.

`simulate_pads` is the first-come-first-served pad schedule, event by event (by arrival time at
the landing site, ties by the UAV's place in the list; a UAV that finds every pad of its site busy
waits landed, spending no energy). `schedule_problems` checks a timeline of `PadUse`, site by
site: never more UAVs charging than pads at any instant, nobody waiting while a pad is free,
nobody served before an earlier arrival. With one site (an int `pads`) it is exactly section 7.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

TIME_TOL_S = 1e-6  # slack of the schedule checks (sums of floats in another order)


@dataclass(frozen=True)
class PadUse:
    """One stretch of a UAV's day: `kind` is "flight" (a trip, task hovers included), "wait" (landed,
    every pad busy) or "charge" (hovering over pad `pad`); `site` is the charging site the flight
    lands at, the wait and the charge happen at (0: the base)."""

    uav: int
    kind: str
    trip: int
    start_s: float
    end_s: float
    pad: int | None = None
    site: int = 0


def simulate_pads(pads, away: list[list[float]], charge: list[list[float]], sites=None):
    """The first-come-first-served pad schedule (sections 7, 8): UAV u flies away[u][k], lands at
    site sites[u][k] (None: every trip at the base), waits for a pad of that site when
    charge[u][k] > 0 and every pad there is busy, charges, departs on trip k+1. `pads`: the base's
    pads, or the pads per site. Returns per UAV (wait per trip, charge start per trip, pad per trip
    (numbered within its site), finish time)."""
    n = len(away)
    per_site = [pads] if isinstance(pads, (int, np.integer)) else list(pads)
    frees = []
    for count in per_site:
        free = [(0.0, p) for p in range(count)]  # (free from, pad)
        heapq.heapify(free)
        frees.append(free)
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
            free = frees[0 if sites is None else sites[u][k]]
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


def schedule_problems(pads, timeline) -> list[str]:
    """The pad rules of section 7 on a timeline: at most `pads` UAVs charging at any instant, a pad
    charges one UAV at a time, no UAV waits while a pad is free, arrivals are served in order.
    With the pads per site (a sequence, section 8) the rules hold at every site separately."""
    if isinstance(pads, (int, np.integer)):
        return _site_problems(int(pads), timeline)
    problems = []
    for k, count in enumerate(pads):
        here = [e for e in timeline if e.site == k]
        problems.extend(f"site {k}: {p}" for p in _site_problems(int(count), here))
    return problems


def _site_problems(pads: int, timeline) -> list[str]:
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
