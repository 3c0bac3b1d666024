"""Fleet trips (PROBLEM.md section 7): the points planned as one UAV would, in range tiers.

Any `Planner` plans the points as one UAV would (within a share of the budget). With UAVs of
different ranges the points are planned in tiers: the shortest-range UAV type plans every point it
can serve, the next type the points only it (or longer-range types) can serve... so every trip
fits at least one UAV. `capped_fleet` cuts every UAV's trip range for the shorter trip sets.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from service.core.fleet import FleetInstance, FleetUav
from service.core.instance import Instance
from service.core.trips import route_to_trips
from service.planning.options import PlanOptions
from service.planning.planner import Planner
from service.timing import Budget


def type_key(uav) -> tuple:
    return (uav.speed_mps, uav.battery_wh, uav.soc_min, uav.flight_power_w, uav.hover_power_w)


def plan_trips(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget
) -> list[list[int]]:
    """Trips (global point indices, each flown in the listed direction) covering every point once,
    but the UAVs' committed points (flown first from their starts)."""
    tiers = _tiers(fleet)
    trips: list[list[int]] = []
    total = sum(len(points) for _, points in tiers)
    for k, (i, points) in enumerate(tiers):
        share = len(points) / max(1, total)
        total -= len(points)
        sub = budget.split(min(1.0, max(share, 1e-3))) if k + 1 < len(tiers) else budget
        instance = _tier_instance(fleet, i, points)
        result = planner.plan(instance, options, sub)
        for trip in route_to_trips(result.route):
            trips.append([int(points[p - 1]) for p in trip])
    return trips


def sweep_trips(fleet: FleetInstance, sectors: int, offset_rad: float) -> list[list[int]]:
    """Trips from an angular sweep around the base: the points the shortest-range UAV type serves
    split into `sectors` sectors of equal point counts (the first starting at `offset_rad`), each
    planned by Clarke-Wright and our local search as one UAV of that type would; the points only
    longer-range types serve planned in their tiers as `plan_trips` does, by Clarke-Wright. The
    trips (global point indices) cover every point but the committed ones once."""
    from service.solvers.clarke_wright import clarke_wright_trips
    from service.solvers.local_search import local_search

    tiers = _tiers(fleet)
    trips: list[list[int]] = []
    for k, (i, points) in enumerate(tiers):
        groups = [points]
        if k == 0:
            rel = fleet.coords_m[points] - fleet.coords_m[0]
            angle = (np.arctan2(rel[:, 1], rel[:, 0]) - offset_rad) % (2.0 * np.pi)
            groups = [points[g] for g in np.array_split(np.argsort(angle, kind="stable"), sectors) if len(g)]
        for group in groups:
            instance = _tier_instance(fleet, i, group)
            found = clarke_wright_trips(instance)
            if k == 0:
                found = local_search(instance, found)
            trips += [[int(group[p - 1]) for p in trip] for trip in found]
    return trips


def _tiers(fleet: FleetInstance) -> list[tuple[int, np.ndarray]]:
    """(UAV index of a type, its points): the shortest-range type every point it can serve, the next
    type the points only it (or longer-range types) can serve...; committed points left out."""
    reach = fleet.reach()
    types: dict[tuple, int] = {}
    for i, u in enumerate(fleet.uavs):
        types.setdefault(type_key(u.uav), i)
    order = sorted(types.values(), key=lambda i: fleet.energy(i).max_trip_distance_m)
    left = np.ones(fleet.n_points + 1, dtype=bool)
    left[0] = False
    left[[p for u in range(fleet.n_uavs) for p in fleet.committed(u)]] = False  # flown first from starts
    tiers = []
    for i in order:
        mine = np.flatnonzero(left & reach[i])
        if len(mine):
            tiers.append((i, mine))
            left[mine] = False
    return tiers


def _tier_instance(fleet: FleetInstance, i: int, points) -> Instance:
    instance = fleet.uav_instance(i, points, with_start=False)
    instance.validate()
    return instance


def capped_fleet(fleet: FleetInstance, factor: float) -> FleetInstance:
    """The fleet with every UAV's trip range cut to `factor` of its own (soc_min raised), never below
    what its farthest servable point needs: shorter trips, more of them, to balance many UAVs."""
    reach = fleet.reach()
    depot = np.hypot(*(fleet.coords_m - fleet.coords_m[0]).T)
    uavs = []
    for i, u in enumerate(fleet.uavs):
        need = 2.0 * depot + fleet.hover_m(i)
        served = reach[i].copy()
        served[0] = False
        range_m = fleet.energy(i).max_trip_distance_m
        floor = float(need[served].max()) / range_m if served.any() else 0.0
        f = min(1.0, max(factor, floor * (1.0 + 1e-6)))
        soc_min = 1.0 - f * (1.0 - u.uav.soc_min)
        uavs.append(FleetUav(u.id, dataclasses.replace(u.uav, soc_min=soc_min), u.start))
    return dataclasses.replace(fleet, uavs=tuple(uavs))
