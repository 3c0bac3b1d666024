"""Fleet planning over several charging sites (PROBLEM.md section 8).

1. Trips per site: each point goes to its nearest site from which some UAV that can reach that site
   serves it in a round trip; the points of each site are planned as round trips from that site by
   the single-UAV planner path (`fleet_trips.plan_trips` on the site's own fleet: the site as the
   base, its charger, the UAVs that reach it), within a share of the budget.
2. Each UAV's trips are flown grouped by site (its first site's trips first, then the nearest
   site's next...), the longest recharge of the last group last; a small dynamic programme over the
   sites chooses, for every trip of that sequence, its direction, the site it departs from and the
   site it lands at (any site: a trip ends where the next one starts when that is cheaper), and the
   ferries (point-free trips, hop by hop) where the UAV must move without points. The pads of every
   site are then simulated first come, first served (`service.core.fleet.simulate_pads`).
3. Starts: longest-processing-time list scheduling (with and without the cost of moving between
   sites), round-robin, and, when the base serves every point, section 7's plan of the base alone
   (its trips and schedule without its search, a share of the budget); then the iterated local
   search of `fleet_search` (move, swap, split trips, move points, fly from a start) on this cost,
   from the best start and from the base-alone plan, half the time left each, plus a move that forces a trip of the critical UAV to land at another site (the
   programme lands each trip where its own UAV is quickest, but pad waits may favour another).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet, simulate_pads, site_node
from service.core.instance import FEASIBILITY_RTOL
from service.core.trips import route_to_trips
from service.planning.fleet_schedule import State, Timings
from service.planning.fleet_search import LocalSearch
from service.planning.fleet_trips import plan_trips, type_key
from service.planning.options import PlanOptions
from service.planning.planner import Planner
from service.timing import Budget

START = -1
TRIP_SHARE = 0.6  # of the budget for planning the trips of every site; the rest schedules, searches
BASE_SHARE = 0.4  # of the budget for the base-alone plan (section 7's planner and search), a start
SEARCH_RESERVE_S = 0.003  # kept after the search for building the routes and their final check
UNBOUNDED_SEARCH_S = 10.0


def canon(trip: tuple[int, ...]) -> tuple[int, ...]:
    """A trip's key whichever way it is flown."""
    return min(trip, trip[::-1])


def point_sites(fleet: FleetInstance) -> np.ndarray:
    """(n+1,) each point's site: the nearest site from which some UAV that reaches it can serve the
    point in a round trip (entry 0, the base, is 0)."""
    servable = fleet.site_reach().any(axis=0)  # (n+1, n_sites)
    d = np.where(servable, fleet.site_distance_m(), np.inf)
    home = np.argmin(d, axis=1)
    home[0] = 0
    return home


def site_fleet(fleet: FleetInstance, k: int, points) -> tuple[FleetInstance, list[int]]:
    """Site k's own fleet (section 7) over `points`: the site as its base with the site's charger and
    pads, the UAVs that reach it (without starts). Returns it and the UAVs' indices in `fleet`."""
    pts = np.asarray(points, dtype=np.int64)
    who = [u for u in range(fleet.n_uavs) if fleet.reachable_sites(u)[k]]
    hover = None if fleet.hover_s is None else np.r_[0.0, fleet.hover_s[pts]]
    sub = FleetInstance(
        coords_m=np.vstack([fleet.site_xy_m[k][None, :], fleet.coords_m[pts]]),
        uavs=tuple(FleetUav(fleet.uavs[u].id, fleet.uavs[u].uav) for u in who),
        charger=fleet.site_charger(k),
        pads=fleet.site_pads[k],
        hover_s=hover if hover is not None and hover.any() else None,
        recharge_after_last_trip=fleet.recharge_after_last_trip,
        objective=fleet.objective,
    )
    return sub, who


def plan_site_trips(
    fleet: FleetInstance, planner: Planner, options: PlanOptions, budget: Budget
) -> list[tuple[int, ...]]:
    """Round trips (global point indices) from every point's site, covering every point once."""
    home = point_sites(fleet)
    groups = [(k, np.flatnonzero(home[1:] == k) + 1) for k in range(fleet.n_sites)]
    groups = [(k, pts) for k, pts in groups if len(pts)]
    trips: list[tuple[int, ...]] = []
    total = fleet.n_points
    for g, (k, pts) in enumerate(groups):
        share = len(pts) / max(1, total)
        total -= len(pts)
        sub_budget = budget.split(min(1.0, max(share, 1e-3))) if g + 1 < len(groups) else budget
        sub, _ = site_fleet(fleet, k, pts)
        for trip in plan_trips(sub, planner, options, sub_budget):
            trips.append(tuple(int(pts[p - 1]) for p in trip))
    return trips


class SiteTimings(Timings):
    """Per UAV and trip, from every departure site (or the start, -1) to every landing site: can it
    fly it, the time away (flight and task hovers) and the recharge at the landing site, as (sites,
    sites) arrays per UAV type (cached; a type is what sets the energy figures)."""

    def __init__(self, fleet: FleetInstance):
        super().__init__(fleet)
        self.site_xy = fleet.site_xy_m
        self.n_sites = fleet.n_sites
        types: dict[tuple, int] = {}
        self.type_of = [types.setdefault(type_key(u.uav), len(types)) for u in fleet.uavs]
        reps = {ty: u for u, ty in reversed(list(enumerate(self.type_of)))}
        self.reps = [reps[ty] for ty in range(len(types))]
        self.site_energies = [[fleet.energy(u, k) for k in range(self.n_sites)] for u in self.reps]
        self.type_hover_m = [fleet.hover_m(u) for u in self.reps]
        self.reachable = [fleet.reachable_sites(u) for u in range(fleet.n_uavs)]
        groups: dict[object, list[int]] = {}
        for k in range(self.n_sites):
            groups.setdefault(fleet.site_charger(k), []).append(k)
        self.charger_groups = [np.array(g) for g in groups.values()]  # sites sharing one charger
        self.node_site_m = fleet.site_distance_m()  # (n+1, sites)
        d = self.site_xy[:, None, :] - self.site_xy[None, :, :]
        self.site_apart = np.hypot(d[..., 0], d[..., 1])
        self.site_apart_m = self.site_apart.tolist()
        self.mats: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.start_vecs: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.homes: dict[tuple, int] = {}
        self.relocations = [self._relocations(ty) for ty in range(len(self.reps))]

    def _figures(self, ty: int, trip, first_m, final_m, soc: float, limit_m: float):
        """(ok, away, recharge) arrays of trips of the given first-leg-plus-inner and final-leg
        lengths (broadcast; final_m's last axis: the landing sites)."""
        energies = self.site_energies[ty]
        dist = first_m + final_m
        hover_s = 0.0 if self.hover_s is None or not trip else float(self.hover_s[list(trip)].sum())
        hover_m = float(self.type_hover_m[ty][list(trip)].sum()) if trip else 0.0
        ok = dist + hover_m <= limit_m * (1.0 + FEASIBILITY_RTOL)
        spent = energies[0].battery_j * (1.0 - soc) + energies[0].flight_energy_j(dist + hover_m)
        final = np.broadcast_to(final_m, dist.shape)
        charge = np.empty(dist.shape)
        for sites in self.charger_groups:  # each landing site's charger
            energy = energies[int(sites[0])]
            harvest = energy.approach_harvest_j(final[..., sites])
            charge[..., sites] = energy.recharge_s(spent[..., sites], harvest)
        return ok, dist / energies[0].speed_mps + hover_s, charge

    def matrix(self, ty: int, trip: tuple[int, ...]):
        """(ok, away, recharge), each (departure site, landing site), of UAV type `ty` flying `trip`."""
        key = (ty, trip)
        hit = self.mats.get(key)
        if hit is not None:
            return hit
        energy = self.site_energies[ty][0]
        if trip:
            pts = self.xy[list(trip)]
            inner = float(np.hypot(*(pts[1:] - pts[:-1]).T).sum()) if len(trip) > 1 else 0.0
            first = self.node_site_m[trip[0]][:, None] + inner
            final = self.node_site_m[trip[-1]][None, :]
        else:  # a ferry between two sites
            first, final = np.zeros((self.n_sites, 1)), self.site_apart
        value = self._figures(ty, trip, first, final, 1.0, energy.max_trip_distance_m)
        if not trip:
            value[0][np.diag_indices(self.n_sites)] = False  # the same site twice is no trip
        self.mats[key] = value
        return value

    def start_vector(self, u: int, trip: tuple[int, ...]):
        """(ok, away, recharge), each per landing site, of UAV u flying `trip` from its start."""
        key = (u, trip)
        hit = self.start_vecs.get(key)
        if hit is not None:
            return hit
        start = self.fleet.uavs[u].start
        ty = self.type_of[u]
        if trip:
            pts = np.vstack([start.position_m[None, :], self.xy[list(trip)]])
            first = np.array(float(np.hypot(*(pts[1:] - pts[:-1]).T).sum()))
            final = self.node_site_m[trip[-1]]
        else:
            first, final = np.array(0.0), np.hypot(*(self.site_xy - start.position_m).T)
        limit = self.site_energies[ty][0].trip_range_m(start.soc)
        value = self._figures(ty, trip, first, final, start.soc, limit)
        self.start_vecs[key] = value
        return value

    def leg(self, u: int, trip: tuple[int, ...], origin: int, land: int) -> tuple[bool, float, float]:
        if origin == START:
            ok, away, charge = self.start_vector(u, trip)
            return bool(ok[land]), float(away[land]), float(charge[land])
        ok, away, charge = self.matrix(self.type_of[u], trip)
        return bool(ok[origin, land]), float(away[origin, land]), float(charge[origin, land])

    def home(self, u: int, trip: tuple[int, ...]) -> int:
        """The reachable site with the quickest feasible round trip (-1: none)."""
        key = (u, trip)
        hit = self.homes.get(key)
        if hit is not None:
            return hit
        ok, away, charge = self.matrix(self.type_of[u], trip)
        value = np.where(np.diagonal(ok) & self.reachable[u], np.diagonal(away) + np.diagonal(charge), np.inf)
        k = int(np.argmin(value))
        best = k if np.isfinite(value[k]) else -1
        self.homes[key] = best
        return best

    def get(self, u: int, trip: tuple[int, ...], from_start: bool = False) -> tuple[bool, float, float]:
        """As `Timings.get`: a round trip from its home site, or from the start to its best site."""
        trip = tuple(trip)
        if from_start:
            ok, away, charge = self.start_vector(u, trip)
            value = np.where(ok, away + charge, np.inf)
            k = int(np.argmin(value))
            if not np.isfinite(value[k]):
                return (False, math.inf, math.inf)
            return (True, float(away[k]), float(charge[k]))
        k = self.home(u, trip)
        return (False, math.inf, math.inf) if k < 0 else self.leg(u, trip, k, k)

    def orient(self, trip: list[int]) -> list[int]:
        return list(trip)  # the programme chooses each trip's direction

    def relocation_s(self, u: int, p: int, m: int) -> float:
        return float(self.relocations[self.type_of[u]][0][p, m])

    def hops(self, u: int, p: int, m: int) -> list[int]:
        """The sites of the quickest ferries from site p to site m (m last; [] when p == m)."""
        nxt = self.relocations[self.type_of[u]][1]
        out = []
        while p != m:
            p = int(nxt[p, m])
            out.append(p)
        return out

    def _relocations(self, ty: int):
        """(time, next hop), each (from site, to site): the quickest ferries, each hop a feasible
        point-free trip recharged at its landing site (Floyd-Warshall over the sites)."""
        ok, away, charge = self.matrix(ty, ())
        n = self.n_sites
        time_s = np.where(ok, away + charge, np.inf)
        np.fill_diagonal(time_s, 0.0)
        nxt = np.tile(np.arange(n), (n, 1))
        for via in range(n):
            through = time_s[:, via, None] + time_s[None, via, :]
            better = through < time_s
            time_s = np.where(better, through, time_s)
            nxt = np.where(better, nxt[:, via, None], nxt)
        return time_s, nxt


class SiteSearch(LocalSearch):
    """The fleet scheduler and local search (`fleet_search.LocalSearch`) with the per-UAV costs of
    section 8: each UAV's sequence of trips over the sites by a dynamic programme."""

    def __init__(self, fleet: FleetInstance):
        super().__init__(fleet)
        self.t = SiteTimings(fleet)
        self.plans: dict[tuple, tuple[float, list]] = {}

    def can(self, u: int, trip, from_start=False) -> bool:
        return self.t.get(u, tuple(trip), from_start)[0]

    def trip_instance(self, u: int, trip: tuple[int, ...]):
        """UAV u's single-UAV instance of one trip's points from its home site (the site its quickest
        round trip uses), with that site's charger."""
        k = max(0, self.t.home(u, trip))
        base = self.fleet.uav_instance(u, trip, with_start=False)
        coords = np.vstack([self.t.site_xy[k][None, :], base.coords_m[1:]])
        return dataclasses.replace(base, coords_m=coords, charger=self.fleet.site_charger(k))

    def _insert_at(self, trip: tuple[int, ...], point: int) -> int:
        xy, k = self.t.xy, max(0, self.t.home(0, trip)) if trip else 0
        site = self.t.site_xy[k]
        pts = np.vstack([site[None, :], xy[list(trip)].reshape(-1, 2), site[None, :]])
        a, b = pts[:-1], pts[1:]
        p = xy[point]
        delta = np.hypot(*(a - p).T) + np.hypot(*(b - p).T) - np.hypot(*(a - b).T)
        return int(np.argmin(delta))

    def ordered(self, s: State, u: int) -> list[tuple[int, ...]]:
        """UAV u's trips from sites in flight order: grouped by home site, the group of the site it
        begins at first, then the nearest remaining group's...; within a group the longest recharge
        last."""
        trips = [s.trips[k] for k in s.assign[u]]
        if not trips:
            return []
        t = self.t
        start = self.fleet.uavs[u].start
        if start is None:
            here = 0
        else:
            here = int(np.argmin(np.hypot(*(t.site_xy - start.position_m).T)))
        groups: dict[int, list[tuple[int, ...]]] = {}
        for trip in sorted(trips):
            groups.setdefault(t.home(u, trip), []).append(trip)
        out: list[tuple[int, ...]] = []
        apart = t.site_apart_m
        while groups:
            k = min(groups, key=lambda g: (apart[here][g], g))
            group = groups.pop(k)
            group.sort(key=lambda trip: t.leg(u, trip, k, k)[2])
            out.extend(group)
            here = k
        return out

    def plan_uav(self, s: State, u: int) -> tuple[float, list | None]:
        """UAV u's finish time without pad waits and its flights [(origin, trip, land)] in order
        (origin -1: the start; a trip () between sites: a ferry), by the programme over the sites:
        after each trip, the quickest way to have landed at every site."""
        first = None
        if self.has_start[u]:
            first = s.trips[s.first[u]] if s.first[u] is not None else ()
        mine = sorted(s.trips[k] for k in s.assign[u])
        forced = {canon(trip): s.land[canon(trip)] for trip in mine if canon(trip) in s.land}
        key = (u, first, tuple(mine), tuple(sorted(forced.items())))
        hit = self.plans.get(key)
        if hit is not None:
            return hit
        seq = self.ordered(s, u)
        t, n, ty = self.t, self.t.n_sites, self.t.type_of[u]
        count_last = self.fleet.recharge_after_last_trip
        sites = np.arange(n)
        best = np.full(n, math.inf)  # the quickest time to have landed at each site
        first_options: list[tuple[int, ...]] = []
        first_choice = np.zeros(n, dtype=np.int64)
        if first is None:
            best[0] = 0.0
        else:
            counted = bool(seq) or count_last
            first_options = [first] if not first else [first, first[::-1]]
            values = []
            for trip in first_options:
                ok, away, charge = t.start_vector(u, trip)
                values.append(np.where(ok, away + (charge if counted else 0.0), math.inf))
            stacked = np.vstack(values)
            first_choice = np.argmin(stacked, axis=0)
            best = stacked[first_choice, sites]
        relocate = t.relocations[ty][0]
        layers = []
        for idx, trip in enumerate(seq):
            counted = idx + 1 < len(seq) or count_last
            through = best[:, None] + relocate  # (landed at, ready at)
            ready_from = np.argmin(through, axis=0)
            ready = through[ready_from, sites]
            options = []
            for oriented in (trip, trip[::-1]):
                ok, away, charge = t.matrix(ty, oriented)
                options.append(np.where(ok, ready[:, None] + away + (charge if counted else 0.0), math.inf))
            stacked = np.vstack(options)  # (orientation x departure, landing)
            if canon(trip) in forced:
                stacked[:, sites != forced[canon(trip)]] = math.inf
            choice = np.argmin(stacked, axis=0)
            best = stacked[choice, sites]
            layers.append((ready_from, choice))
        land = int(np.argmin(best))
        value = float(best[land])
        if not math.isfinite(value):
            plan: tuple[float, list | None] = (math.inf, None)
            self.plans[key] = plan
            return plan
        flights: list[tuple[int, tuple[int, ...], int]] = []
        for idx in range(len(seq) - 1, -1, -1):
            ready_from, choice = layers[idx]
            orientation, depart = divmod(int(choice[land]), n)
            trip = seq[idx] if orientation == 0 else seq[idx][::-1]
            flights.append((depart, trip, land))
            landed = int(ready_from[depart])
            stops = [landed, *t.hops(u, landed, depart)]
            for a, b in zip(stops[-2::-1], stops[:0:-1]):
                flights.append((a, (), b))
            land = landed
        if first is not None:
            flights.append((START, first_options[int(first_choice[land])], land))
        flights.reverse()
        plan = (value, flights)
        self.plans[key] = plan
        return plan

    def lpt_sites(self, trips: list[tuple[int, ...]]) -> State:
        """Longest-processing-time list scheduling that counts moving between sites: a trip costs a
        UAV its round trip from its home site, plus the quickest ferry there from the UAV's nearest
        site with trips already (or its first site) when the UAV has no trip at that site yet."""
        n_uavs, t = self.fleet.n_uavs, self.t
        state = State(list(trips), [[] for _ in range(n_uavs)], [None] * n_uavs)
        load = [sum(t.get(u, (), True)[1:]) if self.has_start[u] else 0.0 for u in range(n_uavs)]
        sites: list[set[int]] = []
        for u in range(n_uavs):
            start = self.fleet.uavs[u].start
            here = 0 if start is None else int(np.argmin(np.hypot(*(t.site_xy - start.position_m).T)))
            sites.append({here})

        def extra(u: int, trip) -> float:
            k = t.home(u, trip)
            if k in sites[u]:
                return 0.0
            return min(t.relocation_s(u, p, k) for p in sites[u])

        ref = [min(sum(t.get(u, trip)[1:]) for u in range(n_uavs) if self.can(u, trip)) for trip in trips]
        for k in sorted(range(len(trips)), key=lambda k: -ref[k]):
            trip = trips[k]
            best = min(
                (u for u in range(n_uavs) if self.can(u, trip)),
                key=lambda u: (load[u] + sum(t.get(u, trip)[1:]) + extra(u, trip), u),
            )
            state.assign[best].append(k)
            load[best] += sum(t.get(best, trip)[1:]) + extra(best, trip)
            sites[best].add(t.home(best, trip))
        return state

    def neighbourhoods(self) -> tuple:
        return (*super().neighbourhoods(), self._landings)

    def _landings(self, s, order):
        """Force one trip of the critical UAV to land at another site (or free a forced one): the
        programme lands each trip where its own UAV is quickest, pad waits at that site aside."""
        a = order[0]
        _, flights = self.plan_uav(s, a)
        for _, trip, land in flights or []:
            if not trip:
                continue
            key = canon(trip)
            choices = [None] if key in s.land else []
            choices += [k for k in range(self.t.n_sites) if k != land]
            for k in choices:
                t = s.copy()
                if k is None:
                    del t.land[key]
                else:
                    t.land[key] = k
                yield t

    def flights(self, s: State, u: int):
        """UAV u's flights with their time away, counted recharge and landing site (None: infeasible)."""
        _, flights = self.plan_uav(s, u)
        if flights is None:
            return None
        away, charge, sites = [], [], []
        for origin, trip, land in flights:
            _, a, c = self.t.leg(u, trip, origin, land)
            away.append(a)
            charge.append(c)
            sites.append(land)
        if charge and not self.fleet.recharge_after_last_trip:
            charge[-1] = 0.0
        return flights, away, charge, sites

    def cost(self, s: State) -> tuple[tuple[float, float], list[float]]:
        self.evaluations += 1
        away, charge, sites, flight = [], [], [], 0.0
        for u in range(self.fleet.n_uavs):
            got = self.flights(s, u)
            if got is None:
                inf = [math.inf] * self.fleet.n_uavs
                return (math.inf, math.inf), inf
            _, a, c, k = got
            away.append(a)
            charge.append(c)
            sites.append(k)
            flight += sum(a)
        _, _, _, finish = simulate_pads(self.fleet.site_pads, away, charge, sites)
        makespan = max(finish) if finish else 0.0
        if self.fleet.objective == "total_time":
            return (sum(finish), makespan), finish
        return (makespan, flight - self.task_hover_s), finish

    def routes(self, s: State) -> list[list[int]]:
        out = []
        for u in range(self.fleet.n_uavs):
            got = self.flights(s, u)
            if got is None:
                raise ValueError(f"uav {u}: no feasible sequence of its trips over the sites")
            route = [START if self.has_start[u] else 0]
            for _, trip, land in got[0]:
                route.extend(trip)
                route.append(site_node(land))
            out.append(route)
        return out


def state_of_routes(fleet: FleetInstance, routes) -> State:
    """The trips and assignment of one-site routes (`[0, ..., 0]`, `[-1, ..., 0]`) as a State."""
    trips: list[tuple[int, ...]] = []
    state = State(trips, [[] for _ in routes], [None] * len(routes))
    for u, route in enumerate(routes):
        for k, trip in enumerate(route_to_trips(route)):
            if k == 0 and route[0] == START:
                if trip:
                    trips.append(tuple(trip))
                    state.first[u] = len(trips) - 1
                continue
            trips.append(tuple(trip))
            state.assign[u].append(len(trips) - 1)
    return state


def plan_fleet_sites(
    fleet: FleetInstance,
    planner: Planner,
    options: PlanOptions,
    budget: Budget,
    search: bool = True,
    base_plan=None,
):
    """Routes for every UAV over several charging sites within `budget` (section 8); every answer
    passes `evaluate_fleet`. `base_plan(fleet, budget)`, when given, plans the base alone (section 7,
    with its search): its schedule is one more start. Returns (routes, cost, strategy, stages: [(name, ms, objective)], the scheduler)."""
    t0 = time.perf_counter()
    base_state = None
    if base_plan is not None and fleet.site_reach()[:, 1:, 0].any(axis=0).all():
        # the base alone (section 7's planner and search) as a start: every point from the base
        routes = base_plan(base_only(fleet), budget.split(BASE_SHARE)).routes
        base_state = state_of_routes(fleet, routes)
    trips = plan_site_trips(fleet, planner, options, budget.split(TRIP_SHARE))
    scheduler = SiteSearch(fleet)
    trips_ms = (time.perf_counter() - t0) * 1000.0
    t0 = time.perf_counter()
    candidates = [
        ("lpt-sites", scheduler.lpt_sites(trips)),
        ("lpt", scheduler.lpt(trips)),
        ("round-robin", scheduler.round_robin(trips)),
    ]
    scored = [(scheduler.cost(s)[0], name, s) for name, s in candidates]
    cost, name, state = min(scored, key=lambda x: x[0])
    starts = [(cost, name, state)]
    if base_state is not None:  # searched too, from its own start (the better of the two is kept)
        starts.append((scheduler.cost(base_state)[0], "base-plan", base_state))
        cost, name, state = min(starts, key=lambda x: x[0])
    stages = [("trips", trips_ms, cost[0]), (name, (time.perf_counter() - t0) * 1000.0, cost[0])]
    strategy = f"sites+trips+{name}"
    if search and not budget.expired():
        t0 = time.perf_counter()
        deadline = budget.deadline if not budget.unbounded else time.perf_counter() + UNBOUNDED_SEARCH_S
        deadline -= SEARCH_RESERVE_S + 0.002 * fleet.n_uavs + 2e-5 * fleet.n_points
        found = []
        for k, (_, start_name, start) in enumerate(starts):
            until = time.perf_counter() + (deadline - time.perf_counter()) / (len(starts) - k)
            searched = scheduler.iterated_search(start, until, np.random.default_rng(options.seed))
            found.append((scheduler.key(searched), start_name, searched))
        _, name, state = min(found, key=lambda x: x[0])
        cost = scheduler.cost(state)[0]
        stages.append(("search", (time.perf_counter() - t0) * 1000.0, cost[0]))
        strategy = f"sites+trips+{name}+search"
    routes = scheduler.routes(state)
    evaluation = evaluate_fleet(fleet, routes)  # raises on any broken rule: never expected
    return routes, evaluation.cost, strategy, stages, scheduler


def base_only(fleet: FleetInstance) -> FleetInstance:
    """The fleet without its further sites (the base alone), for comparisons."""
    return dataclasses.replace(fleet, sites=())
