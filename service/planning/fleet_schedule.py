"""Fleet trip scheduling (PROBLEM.md section 7): trips on UAVs, the pads simulated, costed.

`Timings` caches per UAV and trip whether it can fly it, the time away and the recharge after it;
`State` is an assignment of trips to UAVs; `Scheduler` costs a state (each UAV flies its
longest-recharge trip last, that recharge is free; the pads first come, first served by
`service.core.fleet.simulate_pads`), builds its routes and the two starts: longest-processing-time
list scheduling and round-robin. `dealt_routes` is the naive baseline's routes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from service.core.fleet import FleetInstance, simulate_pads
from service.core.instance import FEASIBILITY_RTOL
from service.core.start import START_NODE


class Timings:
    """Per UAV and trip: can it fly the trip, time away, recharge after it (plain floats, cached)."""

    def __init__(self, fleet: FleetInstance):
        self.fleet = fleet
        self.xy = fleet.coords_m
        self.energies = [fleet.energy(i) for i in range(fleet.n_uavs)]
        self.rates = [e.hover_charge_rate_w for e in self.energies]
        self.hover_s = fleet.hover_s
        self.cache: dict[tuple, tuple[bool, float, float]] = {}

    def path_m(self, origin, trip) -> tuple[float, float]:
        pts = np.vstack([origin[None, :], self.xy[list(trip)], self.xy[:1]])
        legs = np.hypot(*(pts[1:] - pts[:-1]).T)
        return float(legs.sum()), float(legs[-1])

    def orient(self, trip: list[int]) -> list[int]:
        """The direction with the longer final leg (more in-flight harvest, section 4)."""
        d = np.hypot(*(self.xy[[trip[0], trip[-1]]] - self.xy[0]).T)
        return list(trip) if d[1] >= d[0] else list(reversed(trip))

    def get(self, u: int, trip: tuple[int, ...], from_start: bool = False) -> tuple[bool, float, float]:
        key = (u, trip, from_start)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        energy = self.energies[u]
        start = self.fleet.uavs[u].start
        origin = start.position_m if from_start else self.xy[0]
        soc = start.soc if from_start else 1.0
        dist, final = self.path_m(origin, trip)
        hover = 0.0 if self.hover_s is None or not trip else float(self.hover_s[list(trip)].sum())
        hover_m = float(energy.hover_equivalent_m(hover))
        ok = dist + hover_m <= energy.trip_range_m(soc) * (1.0 + FEASIBILITY_RTOL)
        spent = energy.joules_per_m * (dist + hover_m)
        harvest = float(energy.approach_harvest_j(np.array([final]))[0])
        missing = min(energy.battery_j, max(0.0, energy.battery_j * (1.0 - soc) + spent - harvest))
        value = (ok, dist / energy.speed_mps + hover, missing / self.rates[u])
        self.cache[key] = value
        return value


@dataclass
class State:
    trips: list[tuple[int, ...]]  # every trip (oriented), by id
    assign: list[list[int]]  # per UAV: trip ids flown from the base (ordered when costed)
    first: list[int | None]  # per UAV with a start: the trip id flown from the start (None: home)
    land: dict[tuple[int, ...], int] = field(default_factory=dict)  # several sites: forced landings

    def copy(self) -> State:
        return State(list(self.trips), [list(a) for a in self.assign], list(self.first), dict(self.land))


class Scheduler:
    def __init__(self, fleet: FleetInstance):
        self.fleet = fleet
        self.t = Timings(fleet)
        self.has_start = [u.start is not None for u in fleet.uavs]
        self.committed = [fleet.committed(u) for u in range(fleet.n_uavs)]  # each first trip's head
        self.task_hover_s = 0.0 if fleet.hover_s is None else float(fleet.hover_s.sum())
        self.evaluations = 0

    def can(self, u: int, trip, from_start=False) -> bool:
        return self.t.get(u, trip, from_start)[0]

    def sequence(self, s: State, u: int) -> tuple[list[tuple[int, ...]], list[float], list[float]]:
        """UAV u's trips in flight order (longest recharge last), time away and counted recharge."""
        base = [s.trips[k] for k in s.assign[u]]
        timed = [(self.t.get(u, trip), trip) for trip in base]
        timed.sort(key=lambda x: x[0][2])
        seq, away, charge = [], [], []
        if self.has_start[u]:
            trip = s.trips[s.first[u]] if s.first[u] is not None else ()
            _, a, c = self.t.get(u, trip, True)
            seq.append(trip)
            away.append(a)
            charge.append(c)
        for (_, a, c), trip in timed:
            seq.append(trip)
            away.append(a)
            charge.append(c)
        if charge and not self.fleet.recharge_after_last_trip:
            charge[-1] = 0.0
        return seq, away, charge

    def cost(self, s: State) -> tuple[tuple[float, float], list[float]]:
        self.evaluations += 1
        away, charge, flight = [], [], 0.0
        for u in range(self.fleet.n_uavs):
            _, a, c = self.sequence(s, u)
            away.append(a)
            charge.append(c)
            flight += sum(a)
        _, _, _, finish = simulate_pads(self.fleet.pads, away, charge)
        makespan = max(finish) if finish else 0.0
        if self.fleet.objective == "total_time":
            return (sum(finish), makespan), finish
        return (makespan, flight - self.task_hover_s), finish

    def key(self, s: State) -> tuple[float, ...]:
        """What the search minimises: the objective, with the makespan's ties also broken by how
        many UAVs finish at the makespan (so that a plateau of several critical UAVs is left one
        UAV at a time), then the flight time."""
        cost, finish = self.cost(s)
        if self.fleet.objective == "total_time":
            return cost
        critical = sum(1 for f in finish if f >= cost[0] * (1.0 - 1e-9))
        return (cost[0], float(critical), cost[1])

    def routes(self, s: State) -> list[list[int]]:
        out = []
        for u in range(self.fleet.n_uavs):
            seq, _, _ = self.sequence(s, u)
            route = [START_NODE] if self.has_start[u] else [0]
            for k, trip in enumerate(seq):
                route.extend(trip)
                if trip or (k == 0 and self.has_start[u]):
                    route.append(0)
            out.append(route)
        return out

    # ---------------------------------------------------------------------------- starts

    def pinned(self, trips: list[tuple[int, ...]]) -> State:
        """A state of `trips` (none assigned) with each committed UAV's first trip its committed points
        alone (section 6: flown from its start, first)."""
        n_uavs = self.fleet.n_uavs
        state = State(list(trips), [[] for _ in range(n_uavs)], [None] * n_uavs)
        for u, head in enumerate(self.committed):
            if head:
                state.trips.append(head)
                state.first[u] = len(state.trips) - 1
        return state

    def lpt(self, trips: list[tuple[int, ...]]) -> State:
        n_uavs = self.fleet.n_uavs
        state = self.pinned(trips)
        load = [
            sum(self.t.get(u, self.committed[u], True)[1:]) if self.has_start[u] else 0.0
            for u in range(n_uavs)
        ]
        ref = [
            min((self.t.get(u, t)[1] + self.t.get(u, t)[2]) for u in range(n_uavs) if self.can(u, t))
            for t in trips
        ]
        for k in sorted(range(len(trips)), key=lambda k: -ref[k]):
            trip = trips[k]
            best = min(
                (u for u in range(n_uavs) if self.can(u, trip)),
                key=lambda u: (load[u] + sum(self.t.get(u, trip)[1:]), u),
            )
            state.assign[best].append(k)
            load[best] += sum(self.t.get(best, trip)[1:])
        return state

    def round_robin(self, trips: list[tuple[int, ...]]) -> State:
        n_uavs = self.fleet.n_uavs
        state = self.pinned(trips)
        u = 0
        for k, trip in enumerate(trips):
            for step in range(n_uavs):
                v = (u + step) % n_uavs
                if self.can(v, trip):
                    state.assign[v].append(k)
                    u = v + 1
                    break
        return state


def better(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """a < b lexicographically, each element with a relative slack of 1e-9 (summation order)."""
    for x, y in zip(a, b):
        eps = 1e-9 * max(1.0, abs(y))
        if x < y - eps:
            return True
        if x > y + eps:
            return False
    return False


def dealt_routes(scheduler: Scheduler, trips) -> list[list[int]]:
    state = scheduler.round_robin(list(trips))
    routes = []
    for u in range(scheduler.fleet.n_uavs):
        route = [START_NODE, *scheduler.committed[u], 0] if scheduler.has_start[u] else [0]
        for k in state.assign[u]:
            route.extend(state.trips[k])
            route.append(0)
        routes.append(route)
    return routes
