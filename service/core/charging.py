"""Wireless power transfer at the base station (PROBLEM.md section 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.core.physics import ParameterError, require_finite_positive


@dataclass(frozen=True)
class ChargerParams:
    """RF charger at the base station; defaults as PROBLEM.md fixes them."""

    tx_power_dbw: float = 58.0
    tx_gain_dbi: float = 58.0
    rx_gain_dbi: float = 0.0
    frequency_hz: float = 915e6
    rf_dc_efficiency: float = 0.6
    activation_power_dbw: float = 17.0
    hover_height_m: float = 10.0
    max_charge_power_w: float | None = None

    def __post_init__(self) -> None:
        for name in ("tx_power_dbw", "tx_gain_dbi", "rx_gain_dbi", "activation_power_dbw"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ParameterError(f"charger.{name}", f"must be a finite number, got {value!r}")
        require_finite_positive("charger.frequency_hz", self.frequency_hz)
        require_finite_positive("charger.hover_height_m", self.hover_height_m)
        require_finite_positive("charger.rf_dc_efficiency", self.rf_dc_efficiency)
        if self.rf_dc_efficiency > 1.0:
            raise ParameterError("charger.rf_dc_efficiency", f"must be <= 1, got {self.rf_dc_efficiency!r}")
        if self.max_charge_power_w is not None:
            require_finite_positive("charger.max_charge_power_w", self.max_charge_power_w)

    @property
    def link_budget_db(self) -> float:
        """Omega_c = Pt + Gt + Guav - 20 lg f + 147.55, so Prx(d) = Omega_c - 20 lg d."""
        return (
            self.tx_power_dbw
            + self.tx_gain_dbi
            + self.rx_gain_dbi
            - 20.0 * math.log10(self.frequency_hz)
            + 147.55
        )

    @property
    def harvest_constant_w_m2(self) -> float:
        """Kc such that the DC harvest at slant distance d is Kc / d^2 watts."""
        return self.rf_dc_efficiency * 10.0 ** (self.link_budget_db / 10.0)

    @property
    def activation_distance_m(self) -> float:
        """Largest slant distance d_act at which Prx(d) >= P_eps."""
        return 10.0 ** ((self.link_budget_db - self.activation_power_dbw) / 20.0)

    @property
    def activation_radius_m(self) -> float:
        """Horizontal radius x_act of the charging zone at the hover height."""
        d_act = self.activation_distance_m
        if d_act <= self.hover_height_m:
            return 0.0
        return math.sqrt(d_act**2 - self.hover_height_m**2)

    def harvest_w(self, slant_distance_m: float) -> float:
        """DC harvest power h(d) in watts (0 outside the activation distance)."""
        if slant_distance_m > self.activation_distance_m:
            return 0.0
        return self.harvest_constant_w_m2 / slant_distance_m**2

    def hover_charge_rate_w(self, hover_power_w: float) -> float:
        """Battery input while hovering over the charger: min(h(dH) - P(0), C).

        Raises ParameterError when this charger cannot recharge the UAV.
        """
        if self.activation_distance_m < self.hover_height_m:
            raise ParameterError(
                "charger",
                f"the charger cannot recharge the UAV: its activation distance "
                f"{self.activation_distance_m:.4g} m is below the hover height {self.hover_height_m:g} m",
            )
        rate_w = self.harvest_constant_w_m2 / self.hover_height_m**2 - hover_power_w
        if self.max_charge_power_w is not None:
            rate_w = min(rate_w, self.max_charge_power_w)
        if not rate_w > 0.0:
            raise ParameterError(
                "charger",
                f"the charger cannot recharge the UAV: hover harvest "
                f"{self.harvest_constant_w_m2 / self.hover_height_m**2:.4g} W does not exceed "
                f"the hover power {hover_power_w:.4g} W",
            )
        return rate_w

    def approach_harvest_j(self, final_leg_m, speed_mps: float, flight_power_w: float):
        """E_fly: energy harvested on a final leg of horizontal length L (vectorised).

        E_fly = (1/V) int_0^x0 min(Kc / (x^2 + dH^2), P(V) + C) dx,  x0 = min(L, x_act).
        """
        leg_m = np.asarray(final_leg_m, dtype=np.float64)
        kc = self.harvest_constant_w_m2
        dh = self.hover_height_m
        x0 = np.minimum(leg_m, self.activation_radius_m)
        if self.max_charge_power_w is None:
            return kc / (speed_mps * dh) * np.arctan(x0 / dh)
        cap_w = flight_power_w + self.max_charge_power_w
        x_cap = math.sqrt(max(0.0, kc / cap_w - dh**2))
        x_capped = np.minimum(x0, x_cap)
        capped_j = cap_w * x_capped
        tail_j = kc / dh * (np.arctan(x0 / dh) - np.arctan(x_capped / dh))
        return (capped_j + tail_j) / speed_mps
