"""The fleet instance (PROBLEM.md section 7): shared points, the UAVs and the pads at the base.

`FleetInstance` holds the shared points, the UAVs (each with an id, its own `UavParams` and an
optional start) and the number of pads at the base; `FleetInstance.build` validates a request and
raises `FleetError` naming the field, the UAV indices and the point indices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from service.core.charging import ChargerParams
from service.core.energy import EnergyModel
from service.core.instance import DEFAULT_MAX_POINTS, FEASIBILITY_RTOL, Instance, InstanceError
from service.core.physics import ParameterError
from service.core.start import StartState
from service.core.uav import UavParams

OBJECTIVES: tuple[str, ...] = ("makespan", "total_time")


class FleetError(InstanceError):
    """A fleet request that cannot be planned; names the field, the UAV indices (0-based, in
    `uavs`) and the point indices (1-based route indices)."""

    def __init__(self, field: str, message: str, point_indices=None, uav_indices=None):
        super().__init__(field, message, point_indices)
        self.uav_indices = list(uav_indices or [])


@dataclass(frozen=True, eq=False)
class FleetUav:
    """One UAV of the fleet: its id, parameters and where it is now (None: at the base, full)."""

    id: str
    uav: UavParams = field(default_factory=UavParams)
    start: StartState | None = None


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
        for i in range(len(self.uavs)):
            try:
                self.energy(i).hover_charge_rate_w  # noqa: B018 - raises when the charger cannot recharge it
            except ParameterError as err:
                raise FleetError(
                    err.field, f"uavs[{i}] ({self.uavs[i].id!r}): {err.message}", uav_indices=[i]
                ) from None
            self._validate_start(i)
        none = np.flatnonzero(~self.reach().any(axis=0)[1:]) + 1
        if len(none):
            idx = none.tolist()
            raise FleetError(
                "points",
                f"no UAV can serve task points {idx[:20]}{' and more' if len(idx) > 20 else ''}: "
                "a round trip from the base (with its hover) is beyond every UAV's safe range",
                idx,
            )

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
            raise FleetError(f"{where}", "committed points are not supported in a fleet", uav_indices=[i])
        home_m = float(np.hypot(*(start.position_m - self.coords_m[0])))
        range_m = self.energy(i).trip_range_m(start.soc)
        if home_m > range_m * (1.0 + FEASIBILITY_RTOL) + 1e-9:
            raise FleetError(
                where,
                f"UAV {self.uavs[i].id!r} cannot reach the base: {home_m:.1f} m away with energy for "
                f"{max(0.0, range_m):.1f} m above soc_min (soc {start.soc:g})",
                uav_indices=[i],
            )

    @property
    def n_points(self) -> int:
        return len(self.coords_m) - 1

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    def energy(self, i: int) -> EnergyModel:
        return EnergyModel(self.uavs[i].uav, self.charger, self.recharge_after_last_trip)

    def hover_m(self, i: int) -> np.ndarray:
        """(n+1,) each node's task hover energy as UAV i's flight distance."""
        if self.hover_s is None:
            return np.zeros(self.n_points + 1)
        return self.energy(i).hover_equivalent_m(self.hover_s)

    def reach(self) -> np.ndarray:
        """(n_uavs, n+1) bool: UAV i can serve node j in a round trip from the base (section 4)."""
        depot = np.hypot(*(self.coords_m - self.coords_m[0]).T)
        rows = []
        for i in range(self.n_uavs):
            limit = self.energy(i).max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
            rows.append(2.0 * depot + self.hover_m(i) <= limit)
        return np.array(rows, dtype=bool).reshape(self.n_uavs, self.n_points + 1)

    def uav_instance(self, i: int, points) -> Instance:
        """UAV i's single-UAV instance over `points` (global 1-based indices, local order = given)."""
        pts = np.asarray(list(points), dtype=np.int64)
        hover = None if self.hover_s is None else self.hover_s[pts]
        return Instance(
            coords_m=self.coords_m[np.r_[0, pts]],
            uav=self.uavs[i].uav,
            charger=self.charger,
            recharge_after_last_trip=self.recharge_after_last_trip,
            hover_s=None if hover is None or not hover.any() else np.r_[0.0, hover],
            start=self.uavs[i].start,
        )

    def single(self) -> Instance:
        """The fleet of one as the single-UAV instance (validated)."""
        if self.n_uavs != 1:
            raise ValueError("single() needs a fleet of one")
        instance = self.uav_instance(0, range(1, self.n_points + 1))
        instance.validate()
        return instance
