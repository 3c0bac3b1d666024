"""The fleet instance (PROBLEM.md sections 7, 8): shared points, the UAVs and the charging sites.

`FleetInstance` holds the shared points, the UAVs (each with an id, its own `UavParams` and an
optional start), the number of pads at the base (site 0) and the further charging sites
(`ChargingSite`, sites 1..K, route index -(k+1)); `FleetInstance.build` validates a request and
raises `FleetError` naming the field, the UAV indices and the point indices. Without further
sites everything is exactly section 7.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from service.core.charging import ChargerParams
from service.core.energy import EnergyModel
from service.core.instance import DEFAULT_MAX_POINTS, FEASIBILITY_RTOL, Instance, InstanceError
from service.core.physics import ParameterError
from service.core.start import StartState
from service.core.uav import UavParams

OBJECTIVES: tuple[str, ...] = ("makespan", "total_time")
BASE_SITE_ID = "base"  # the base's id among the charging sites (section 8)


def site_node(k: int) -> int:
    """The route index of charging site k: 0 for the base, -(k+1) for site k >= 1 (section 8)."""
    return 0 if k == 0 else -(k + 1)


def node_site(node: int) -> int:
    """The charging site of a route index that is a site (0 or <= -2); see `site_node`."""
    return 0 if node == 0 else -node - 1


class FleetError(InstanceError):
    """A fleet request that cannot be planned; names the field, the UAV indices (0-based, in
    `uavs`), the point indices (1-based route indices) and the site indices (0-based, in
    `chargers`)."""

    def __init__(self, field: str, message: str, point_indices=None, uav_indices=None, site_indices=None):
        super().__init__(field, message, point_indices)
        self.uav_indices = list(uav_indices or [])
        self.site_indices = list(site_indices or [])


@dataclass(frozen=True, eq=False)
class FleetUav:
    """One UAV of the fleet: its id, parameters and where it is now (None: at the base, full)."""

    id: str
    uav: UavParams = field(default_factory=UavParams)
    start: StartState | None = None


@dataclass(frozen=True, eq=False)
class ChargingSite:
    """A charging site beyond the base (section 8): its id, position (local metres), pads, charger."""

    id: str
    position_m: np.ndarray
    pads: int = 1
    charger: ChargerParams = field(default_factory=ChargerParams)


@dataclass(frozen=True, eq=False)
class FleetInstance:
    """The base (row 0), the task points (rows 1..n), the UAVs and the pads at the base."""

    coords_m: np.ndarray
    uavs: tuple[FleetUav, ...]
    charger: ChargerParams = field(default_factory=ChargerParams)
    pads: int = 1
    hover_s: np.ndarray | None = None  # (n+1,), 0 at the base; None: no task hovers
    recharge_after_last_trip: bool = False
    objective: str = "makespan"
    sites: tuple[ChargingSite, ...] = ()  # charging sites 1..K (site 0 is the base); () section 7

    @classmethod
    def build(
        cls,
        base_xy_m,
        points_xy_m,
        uavs,
        charger: ChargerParams | None = None,
        pads: int = 1,
        hover_s=None,
        recharge_after_last_trip: bool = False,
        objective: str = "makespan",
        max_points: int = DEFAULT_MAX_POINTS,
        sites=(),
    ) -> FleetInstance:
        """Validate and build; raises FleetError (an InstanceError) naming the field and indices."""
        uavs = tuple(uavs)
        # the points, hovers and base by the single-UAV rules, with a UAV of unlimited range (each
        # UAV's range and charging are checked below)
        unlimited = UavParams(battery_wh=1e30, flight_power_override_w=1e-9, hover_power_override_w=1e-9)
        probe = Instance.build(
            base_xy_m, points_xy_m, charger=charger, max_points=max_points, hover_s=hover_s, uav=unlimited
        )
        fleet = cls(
            coords_m=probe.coords_m,
            uavs=uavs,
            charger=charger or ChargerParams(),
            pads=pads,
            hover_s=probe.hover_s,
            recharge_after_last_trip=recharge_after_last_trip,
            objective=objective,
            sites=tuple(
                ChargingSite(c.id, np.asarray(c.position_m, dtype=np.float64).reshape(2), c.pads, c.charger)
                for c in sites
            ),
        )
        fleet.validate()
        return fleet

    def validate(self) -> None:
        if not self.uavs:
            raise FleetError("uavs", "at least one UAV is required")
        if isinstance(self.pads, bool) or not isinstance(self.pads, (int, np.integer)) or self.pads < 1:
            raise FleetError("pads", f"must be an integer >= 1, got {self.pads!r}")
        if self.objective not in OBJECTIVES:
            raise FleetError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        seen: dict[str, int] = {}
        for i, u in enumerate(self.uavs):
            if u.id in seen:
                j = seen[u.id]
                raise FleetError(
                    f"uavs[{i}].id", f"uavs[{j}] and uavs[{i}] share the id {u.id!r}", uav_indices=[j, i]
                )
            seen[u.id] = i
        self._validate_sites()
        for i in range(len(self.uavs)):
            for k in range(self.n_sites):
                try:
                    self.energy(i, k).hover_charge_rate_w  # noqa: B018 - raises when the charger cannot recharge it
                except ParameterError as err:
                    where = err.field if k == 0 else f"chargers[{k - 1}]"
                    site = "" if k == 0 else f"site {self.site_id(k)!r}: "
                    raise FleetError(
                        where,
                        f"{site}uavs[{i}] ({self.uavs[i].id!r}): {err.message}",
                        uav_indices=[i],
                        site_indices=[k - 1] if k else None,
                    ) from None
            self._validate_start(i)
        self._validate_committed_once()
        none = np.flatnonzero(~self.reach().any(axis=0)[1:]) + 1
        if len(none):
            idx = none.tolist()
            where = "the base" if not self.sites else "any charging site the UAV can reach"
            raise FleetError(
                "points",
                f"no UAV can serve task points {idx[:20]}{' and more' if len(idx) > 20 else ''}: "
                f"a round trip from {where} (with its hover) is beyond every UAV's safe range",
                idx,
            )

    def _validate_sites(self) -> None:
        seen: dict[str, int] = {}
        for k, site in enumerate(self.sites):
            where = f"chargers[{k}]"
            if site.id == BASE_SITE_ID:
                raise FleetError(
                    f"{where}.id",
                    f"{BASE_SITE_ID!r} is the base's id; give the site another",
                    site_indices=[k],
                )
            if site.id in seen:
                j = seen[site.id]
                raise FleetError(
                    f"{where}.id",
                    f"chargers[{j}] and chargers[{k}] share the id {site.id!r}",
                    site_indices=[j, k],
                )
            seen[site.id] = k
            pads = site.pads
            if isinstance(pads, bool) or not isinstance(pads, (int, np.integer)) or pads < 1:
                raise FleetError(f"{where}.pads", f"must be an integer >= 1, got {pads!r}", site_indices=[k])
            if not np.all(np.isfinite(site.position_m)):
                raise FleetError(where, "the position must be finite numbers", site_indices=[k])

    def _validate_committed_once(self) -> None:
        """No task point committed by two UAVs."""
        owner: dict[int, int] = {}
        for i, u in enumerate(self.uavs):
            for p in u.start.committed if u.start is not None else ():
                if p in owner:
                    j = owner[p]
                    raise FleetError(
                        f"uavs[{i}].committed",
                        f"task point {p} is committed by uavs[{j}] and uavs[{i}]: one UAV flies it",
                        [p],
                        uav_indices=[j, i],
                    )
                owner[p] = i

    def committed(self, i: int) -> tuple[int, ...]:
        """The task points UAV i is committed to fly next from its start (section 6), in order."""
        start = self.uavs[i].start
        return tuple(start.committed) if start is not None else ()

    def _validate_start(self, i: int) -> None:
        start = self.uavs[i].start
        if start is None:
            return
        where = f"uavs[{i}].start"
        if not start.finite:
            raise FleetError(where, "the position and soc must be finite numbers", uav_indices=[i])
        if not 0.0 < start.soc <= 1.0:
            raise FleetError(f"{where}.soc", f"must be in (0, 1], got {start.soc!r}", uav_indices=[i])
        if start.committed:
            if self.sites:
                raise FleetError(
                    f"uavs[{i}].committed",
                    "committed points with several charging sites (`chargers`) are not supported yet",
                    uav_indices=[i],
                )
            try:  # section 6's rules on the UAV's own instance: indices, once each, reachable
                self.uav_instance(i, range(1, self.n_points + 1))._validate_start()
            except InstanceError as err:
                field = "committed" if err.field == "committed" else err.field
                raise FleetError(
                    f"uavs[{i}].{field}", err.message, err.point_indices, uav_indices=[i]
                ) from None
        home_m = float(np.hypot(*(start.position_m - self.coords_m[0])))
        range_m = self.energy(i).trip_range_m(start.soc)
        if self.sites:
            home_m = float(np.hypot(*(self.site_xy_m - start.position_m).T).min())
        if home_m > range_m * (1.0 + FEASIBILITY_RTOL) + 1e-9:
            what = "the base" if not self.sites else "any charging site"
            raise FleetError(
                where,
                f"UAV {self.uavs[i].id!r} cannot reach {what}: {home_m:.1f} m away with energy for "
                f"{max(0.0, range_m):.1f} m above soc_min (soc {start.soc:g})",
                uav_indices=[i],
            )

    @property
    def n_points(self) -> int:
        return len(self.coords_m) - 1

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    @property
    def n_sites(self) -> int:
        """Charging sites, the base (site 0) included."""
        return 1 + len(self.sites)

    @cached_property
    def site_xy_m(self) -> np.ndarray:
        """(n_sites, 2) the sites' positions, the base first."""
        return np.vstack([self.coords_m[:1], *(s.position_m[None, :] for s in self.sites)])

    @property
    def site_pads(self) -> list[int]:
        return [self.pads, *(int(s.pads) for s in self.sites)]

    def site_id(self, k: int) -> str:
        return BASE_SITE_ID if k == 0 else self.sites[k - 1].id

    def site_charger(self, k: int) -> ChargerParams:
        return self.charger if k == 0 else self.sites[k - 1].charger

    def energy(self, i: int, site: int = 0) -> EnergyModel:
        """UAV i's energy model recharged by site `site`'s charger (the base's by default)."""
        if not self.sites:
            return EnergyModel(self.uavs[i].uav, self.charger, self.recharge_after_last_trip)
        cache = self.__dict__.setdefault("_energy_models", {})  # several sites: asked often
        model = cache.get((i, site))
        if model is None:
            model = EnergyModel(self.uavs[i].uav, self.site_charger(site), self.recharge_after_last_trip)
            cache[(i, site)] = model
        return model

    def reachable_sites(self, i: int) -> np.ndarray:
        """(n_sites,) bool: the sites UAV i can get to, from the base (or from its start: the nearest
        site it reaches), hop by hop by feasible ferries (section 8)."""
        return self._reachable[i]

    @cached_property
    def _reachable(self) -> np.ndarray:
        xy = self.site_xy_m
        d = xy[:, None, :] - xy[None, :, :]
        apart = np.hypot(d[..., 0], d[..., 1])
        closures: dict[float, np.ndarray] = {}
        out = np.zeros((self.n_uavs, self.n_sites), dtype=bool)
        for i in range(self.n_uavs):
            limit = self.energy(i).max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
            closure = closures.get(limit)
            if closure is None:  # the sites linked by ferries, hop by hop (transitive closure)
                closure = apart <= limit
                for via in range(self.n_sites):
                    closure = closure | (closure[:, via, None] & closure[None, via, :])
                closures[limit] = closure
            first = 0
            start = self.uavs[i].start
            if start is not None:
                first = int(np.argmin(np.hypot(*(xy - start.position_m).T)))
            out[i] = closure[first]
        return out

    def hover_m(self, i: int) -> np.ndarray:
        """(n+1,) each node's task hover energy as UAV i's flight distance."""
        if self.hover_s is None:
            return np.zeros(self.n_points + 1)
        return self.energy(i).hover_equivalent_m(self.hover_s)

    def reach(self) -> np.ndarray:
        """(n_uavs, n+1) bool: UAV i can serve node j in a round trip from the base (section 4), or
        with several sites from a site it can reach (section 8)."""
        if self.sites:
            return self.site_reach().any(axis=2)
        depot = np.hypot(*(self.coords_m - self.coords_m[0]).T)
        rows = []
        for i in range(self.n_uavs):
            limit = self.energy(i).max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
            rows.append(2.0 * depot + self.hover_m(i) <= limit)
        return np.array(rows, dtype=bool).reshape(self.n_uavs, self.n_points + 1)

    def site_distance_m(self) -> np.ndarray:
        """(n+1, n_sites) the distance of every node (base, points) to every site."""
        d = self.coords_m[:, None, :] - self.site_xy_m[None, :, :]
        return np.hypot(d[..., 0], d[..., 1])

    def site_reach(self) -> np.ndarray:
        """(n_uavs, n+1, n_sites) bool: UAV i can serve node j in a round trip from site k, a site
        it can reach (section 8)."""
        depot = self.site_distance_m()
        out = np.zeros((self.n_uavs, self.n_points + 1, self.n_sites), dtype=bool)
        for i in range(self.n_uavs):
            limit = self.energy(i).max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
            out[i] = (2.0 * depot + self.hover_m(i)[:, None] <= limit) & self.reachable_sites(i)[None, :]
        return out

    def uav_instance(self, i: int, points, with_start: bool = True) -> Instance:
        """UAV i's single-UAV instance over `points` (global 1-based indices, local order = given):
        with its start and committed points (in local indices), or at the base (`with_start` False)."""
        pts = np.asarray(list(points), dtype=np.int64)
        hover = None if self.hover_s is None else self.hover_s[pts]
        start = self.uavs[i].start if with_start else None
        if start is not None and start.committed:
            local = {int(p): k + 1 for k, p in enumerate(pts)}
            # a committed point not among `points` keeps its index (the validation names it)
            start = replace(start, committed=tuple(local.get(p, p) for p in start.committed))
        return Instance(
            coords_m=self.coords_m[np.r_[0, pts]],
            uav=self.uavs[i].uav,
            charger=self.charger,
            recharge_after_last_trip=self.recharge_after_last_trip,
            hover_s=None if hover is None or not hover.any() else np.r_[0.0, hover],
            start=start,
        )

    def single(self) -> Instance:
        """The fleet of one as the single-UAV instance (validated)."""
        if self.n_uavs != 1:
            raise ValueError("single() needs a fleet of one")
        instance = self.uav_instance(0, range(1, self.n_points + 1))
        instance.validate()
        return instance
