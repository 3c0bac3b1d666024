"""A validated routing instance in the local metric frame (PROBLEM.md sections 1, 4)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from service.core.charging import ChargerParams
from service.core.energy import EnergyModel
from service.core.physics import ParameterError
from service.core.uav import UavParams

FEASIBILITY_RTOL = 1e-9
DEFAULT_MAX_POINTS = 1000


class InstanceError(ValueError):
    """The request cannot be routed; names the field and the point indices (1-based route indices)."""

    def __init__(self, field: str, message: str, point_indices: list[int] | None = None):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
        self.point_indices = list(point_indices or [])


def _describe_points(indices: list[int], limit: int = 20) -> str:
    shown = ", ".join(f"{i} (points[{i - 1}])" for i in indices[:limit])
    more = f" and {len(indices) - limit} more" if len(indices) > limit else ""
    return shown + more


@dataclass(frozen=True, eq=False)
class Instance:
    """Base station (row 0) and task points (rows 1..n) in metres, plus UAV and charger."""

    coords_m: np.ndarray
    uav: UavParams = field(default_factory=UavParams)
    charger: ChargerParams = field(default_factory=ChargerParams)
    recharge_after_last_trip: bool = False

    @classmethod
    def build(
        cls,
        base_xy_m,
        points_xy_m,
        uav: UavParams | None = None,
        charger: ChargerParams | None = None,
        recharge_after_last_trip: bool = False,
        max_points: int = DEFAULT_MAX_POINTS,
    ) -> Instance:
        """Validate and build; raises InstanceError naming the field and points."""
        points = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
        base = np.asarray(base_xy_m, dtype=np.float64).reshape(2)
        if len(points) == 0:
            raise InstanceError("points", "at least one task point is required")
        if len(points) > max_points:
            raise InstanceError(
                "points", f"{len(points)} task points exceed the limit of {max_points} per request"
            )
        if not np.all(np.isfinite(base)):
            raise InstanceError("base", "coordinates must be finite numbers")
        bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1)) + 1
        if len(bad):
            raise InstanceError(
                "points", f"non-finite coordinates at {_describe_points(bad.tolist())}", bad.tolist()
            )
        instance = cls(
            coords_m=np.vstack([base[None, :], points]),
            uav=uav or UavParams(),
            charger=charger or ChargerParams(),
            recharge_after_last_trip=recharge_after_last_trip,
        )
        instance.validate()
        return instance

    def validate(self) -> None:
        try:
            self.hover_charge_rate_w  # noqa: B018 - raises when the charger cannot recharge
        except ParameterError as err:
            raise InstanceError(err.field, err.message) from None
        limit = self.max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
        unreachable = np.flatnonzero(2.0 * self.depot_distance_m > limit)
        if len(unreachable):
            idx = unreachable.tolist()
            worst = float(self.depot_distance_m[unreachable].max())
            raise InstanceError(
                "points",
                f"task points {_describe_points(idx)} are out of range: a round trip from the base "
                f"must be at most {self.max_trip_distance_m:.1f} m (farthest is {2 * worst:.1f} m)",
                idx,
            )

    @property
    def n_points(self) -> int:
        return len(self.coords_m) - 1

    @cached_property
    def depot_distance_m(self) -> np.ndarray:
        """Distance from the base to every node (0 for the base itself), shape (n+1,)."""
        return np.hypot(*(self.coords_m - self.coords_m[0]).T)

    @cached_property
    def distance_matrix_m(self) -> np.ndarray:
        """Full (n+1, n+1) Euclidean distance matrix; O(n^2) memory, built on first use."""
        diff = self.coords_m[:, None, :] - self.coords_m[None, :, :]
        return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))

    @cached_property
    def energy(self) -> EnergyModel:
        """The energy and mission-time model of this instance's UAV and charger."""
        return EnergyModel(self.uav, self.charger, self.recharge_after_last_trip)

    @property
    def flight_power_w(self) -> float:
        return self.energy.flight_power_w

    @property
    def hover_power_w(self) -> float:
        return self.energy.hover_power_w

    @cached_property
    def max_trip_distance_m(self) -> float:
        return self.energy.max_trip_distance_m

    @cached_property
    def hover_charge_rate_w(self) -> float:
        return self.energy.hover_charge_rate_w

    @property
    def battery_j(self) -> float:
        return self.energy.battery_j

    @property
    def speed_mps(self) -> float:
        return self.energy.speed_mps
