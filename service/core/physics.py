"""Rotary-wing flight power (PROBLEM.md section 2, paper eq. 1-5, Zeng et al.)."""

from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY_MPS2 = 9.8


class ParameterError(ValueError):
    """A physical parameter is out of its valid range; `field` names it."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def require_finite_positive(field: str, value: float, allow_zero: bool = False) -> None:
    if not math.isfinite(value):
        raise ParameterError(field, f"must be a finite number, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(field, f"must be {bound}, got {value!r}")


@dataclass(frozen=True)
class RotorParams:
    """Airframe and rotor parameters of paper table 1 (defaults)."""

    mass_kg: float = 1.0
    air_density: float = 1.225
    rotor_radius_m: float = 0.25
    rotor_solidity: float = 0.0998
    profile_drag_coef: float = 0.012
    blade_angular_velocity: float = 400.0
    induced_power_factor: float = 0.05
    fuselage_flat_plate_m2: float = 0.0079

    def __post_init__(self) -> None:
        for name in (
            "mass_kg",
            "air_density",
            "rotor_radius_m",
            "rotor_solidity",
            "blade_angular_velocity",
        ):
            require_finite_positive(f"uav.{name}", getattr(self, name))
        for name in ("profile_drag_coef", "induced_power_factor", "fuselage_flat_plate_m2"):
            require_finite_positive(f"uav.{name}", getattr(self, name), allow_zero=True)

    @property
    def disc_area_m2(self) -> float:
        return math.pi * self.rotor_radius_m**2

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY_MPS2

    @property
    def blade_profile_power_w(self) -> float:
        """P0 = delta/8 rho s A Omega^3 R^3."""
        return (
            self.profile_drag_coef
            / 8.0
            * self.air_density
            * self.rotor_solidity
            * self.disc_area_m2
            * self.blade_angular_velocity**3
            * self.rotor_radius_m**3
        )

    @property
    def induced_power_w(self) -> float:
        """Pi = (1 + k) W^1.5 / sqrt(2 rho A)."""
        return (
            (1.0 + self.induced_power_factor)
            * self.weight_n**1.5
            / math.sqrt(2.0 * self.air_density * self.disc_area_m2)
        )

    @property
    def induced_velocity_mps(self) -> float:
        """v0 = sqrt(W / (2 rho A)), the mean rotor induced velocity in hover."""
        return math.sqrt(self.weight_n / (2.0 * self.air_density * self.disc_area_m2))

    @property
    def tip_speed_mps(self) -> float:
        return self.blade_angular_velocity * self.rotor_radius_m

    @property
    def fuselage_drag_ratio(self) -> float:
        """d0 = S_FP / (s A)."""
        return self.fuselage_flat_plate_m2 / (self.rotor_solidity * self.disc_area_m2)

    def power_w(self, speed_mps: float) -> float:
        """Propulsion power P(V) in watts at constant horizontal speed V."""
        v = float(speed_mps)
        p0 = self.blade_profile_power_w
        pi = self.induced_power_w
        v0 = self.induced_velocity_mps
        blade = p0 * (1.0 + 3.0 * v**2 / self.tip_speed_mps**2)
        induced = pi * math.sqrt(math.sqrt(1.0 + v**4 / (4.0 * v0**4)) - v**2 / (2.0 * v0**2))
        parasite = (
            0.5 * self.fuselage_drag_ratio * self.air_density * self.rotor_solidity * self.disc_area_m2 * v**3
        )
        return blade + induced + parasite
