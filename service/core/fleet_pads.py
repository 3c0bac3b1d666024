"""The charging pads at the base (PROBLEM.md section 7): the schedule and its checks.

`simulate_pads` is the first-come-first-served pad schedule, event by event (by arrival time at
the base, ties by the UAV's place in the list; a UAV that finds every pad busy waits landed,
spending no energy). `schedule_problems` checks a timeline of `PadUse`: never more UAVs charging
than pads at any instant, nobody waiting while a pad is free, nobody served before an earlier
arrival.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

TIME_TOL_S = 1e-6  # slack of the schedule checks (sums of floats in another order)


@dataclass(frozen=True)
class PadUse:
    """One stretch of a UAV's day: `kind` is "flight" (a trip, task hovers included), "wait" (landed,
    every pad busy) or "charge" (hovering over pad `pad`)."""

    uav: int
    kind: str
    trip: int
    start_s: float
    end_s: float
    pad: int | None = None


def simulate_pads(pads: int, away: list[list[float]], charge: list[list[float]]):
    """The first-come-first-served pad schedule (section 7): UAV u flies away[u][k], lands, waits for
    a pad when charge[u][k] > 0 and every pad is busy, charges, departs on trip k+1. Returns per UAV
    (wait per trip, charge start per trip, pad per trip, finish time)."""
    n = len(away)
    free = [(0.0, p) for p in range(pads)]  # (free from, pad)
    heapq.heapify(free)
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


def schedule_problems(pads: int, timeline) -> list[str]:
    """The pad rules of section 7 on a timeline: at most `pads` UAVs charging at any instant, a pad
    charges one UAV at a time, no UAV waits while a pad is free, arrivals are served in order."""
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
