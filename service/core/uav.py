"""The UAV: speed, battery and its flight/hover power (PROBLEM.md section 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from service.core.physics import ParameterError, RotorParams, require_finite_positive

JOULES_PER_WH = 3600.0


@dataclass(frozen=True)
class UavParams:
    """Flight speed, battery, and either rotor parameters or explicit powers."""

    speed_mps: float = 10.0
    battery_wh: float = 43.8
    soc_min: float = 0.2
    rotor: RotorParams = field(default_factory=RotorParams)
    flight_power_override_w: float | None = None
    hover_power_override_w: float | None = None

    def __post_init__(self) -> None:
        require_finite_positive("uav.speed_mps", self.speed_mps)
        require_finite_positive("uav.battery_wh", self.battery_wh)
        if not (math.isfinite(self.soc_min) and 0.0 <= self.soc_min < 1.0):
            raise ParameterError("uav.soc_min", f"must be in [0, 1), got {self.soc_min!r}")
        if (self.flight_power_override_w is None) != (self.hover_power_override_w is None):
            raise ParameterError(
                "uav.flight_power_w" if self.flight_power_override_w is None else "uav.hover_power_w",
                "flight_power_w and hover_power_w must be given together",
            )
        if self.flight_power_override_w is not None:
            require_finite_positive("uav.flight_power_w", self.flight_power_override_w)
            require_finite_positive("uav.hover_power_w", self.hover_power_override_w)  # type: ignore[arg-type]

    @property
    def flight_power_w(self) -> float:
        if self.flight_power_override_w is not None:
            return self.flight_power_override_w
        return self.rotor.power_w(self.speed_mps)

    @property
    def hover_power_w(self) -> float:
        if self.hover_power_override_w is not None:
            return self.hover_power_override_w
        return self.rotor.power_w(0.0)

    @property
    def battery_j(self) -> float:
        return self.battery_wh * JOULES_PER_WH

    @property
    def usable_energy_j(self) -> float:
        """Energy one trip may spend: (1 - soc_min) E_full."""
        return (1.0 - self.soc_min) * self.battery_j

    @property
    def max_trip_distance_m(self) -> float:
        """R = (1 - soc_min) E_full V / P(V): the longest trip the safety rule allows."""
        return self.usable_energy_j * self.speed_mps / self.flight_power_w
