"""The energy and mission-time model of one UAV and its charger (PROBLEM.md sections 2-4).

The one home of the rules that turn distances into energy and time: flight energy
P(V) d / V, the harvest on a trip's final leg, the hover time to full after a trip, and
the mission time (flight plus every counted hover: the last trip's recharge is free
unless `recharge_after_last_trip`). The evaluator, trip ordering, our local search,
decoding and the torch mirror (`model_export/env.py`, held equal by
tests/test_energy.py) all ask it; a change of the battery model is an edit here.

Works on floats and on numpy arrays alike; `*_scalar` variants are the same formulas
in plain Python for the local search's inner loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from service.core.charging import ChargerParams
from service.core.uav import UavParams


@dataclass(frozen=True)
class EnergyModel:
    """Energy and time figures of the UAV `uav` recharged by `charger`."""

    uav: UavParams
    charger: ChargerParams
    recharge_after_last_trip: bool = False

    # scalars read once from `uav` (every method below is on a hot path somewhere)
    speed_mps: float = field(init=False)
    flight_power_w: float = field(init=False)
    hover_power_w: float = field(init=False)
    battery_j: float = field(init=False)
    joules_per_m: float = field(init=False)

    def __post_init__(self) -> None:
        values = {
            "speed_mps": self.uav.speed_mps,
            "flight_power_w": self.uav.flight_power_w,
            "hover_power_w": self.uav.hover_power_w,
            "battery_j": self.uav.battery_j,
        }
        values["joules_per_m"] = values["flight_power_w"] / values["speed_mps"]
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def hover_charge_rate_w(self) -> float:
        """Battery input while hovering over the charger (raises ParameterError if it cannot charge)."""
        return self.charger.hover_charge_rate_w(self.hover_power_w)

    @property
    def max_trip_distance_m(self) -> float:
        return self.uav.max_trip_distance_m

    def trip_range_m(self, soc: float = 1.0) -> float:
        """The longest trip (flight plus task hovers as distance) departing with `soc`: (soc - soc_min) E_full / (P(V)/V)."""
        return (soc - self.uav.soc_min) * self.battery_j / self.joules_per_m

    def task_hover_j(self, hover_s):
        """Energy of hovering `hover_s` seconds at a task point, P(0) hover_s (no harvest)."""
        return self.hover_power_w * np.asarray(hover_s, dtype=np.float64)

    def hover_equivalent_m(self, hover_s):
        """The flight distance that costs as much energy as hovering `hover_s` at a task point."""
        return self.task_hover_j(hover_s) / self.joules_per_m

    def flight_energy_j(self, distance_m):
        """Energy flown over `distance_m` at the cruise speed."""
        return self.joules_per_m * np.asarray(distance_m, dtype=np.float64)

    def flight_time_s(self, distance_m):
        return np.asarray(distance_m, dtype=np.float64) / self.speed_mps

    def approach_harvest_j(self, final_leg_m):
        """E_fly: energy harvested on a final leg of this horizontal length (vectorised)."""
        return self.charger.approach_harvest_j(final_leg_m, self.speed_mps, self.flight_power_w)

    def landing_harvest_j(self, energy_no_harvest_j, final_leg_m):
        """The harvest credited on a trip's final leg into this charger: E_fly, capped at a full
        battery (min(E_fly, E_full - E_no_harvest)); vectorised."""
        return np.minimum(
            self.approach_harvest_j(final_leg_m),
            self.battery_j - np.asarray(energy_no_harvest_j, dtype=np.float64),
        )

    def recharge_s(self, spent_j, harvested_j):
        """Hover time to full after spending `spent_j` and harvesting `harvested_j` on the way in."""
        missing_j = np.maximum(0.0, np.asarray(spent_j, dtype=np.float64) - harvested_j)
        return np.minimum(missing_j, self.battery_j) / self.hover_charge_rate_w

    def trip_recharge_s(self, trip_distance_m, final_leg_m):
        """Hover time to full after a trip of the given length and final leg (vectorised)."""
        return self.recharge_s(self.flight_energy_j(trip_distance_m), self.approach_harvest_j(final_leg_m))

    def recharge_s_scalar(self, trip_distance_m: float, harvested_j: float, rate_w: float) -> float:
        """`recharge_s` for one trip in plain floats; `rate_w` is `hover_charge_rate_w`, read once."""
        missing_j = self.joules_per_m * trip_distance_m - harvested_j
        return min(missing_j, self.battery_j) / rate_w if missing_j > 0.0 else 0.0

    def counted_recharge_s(self, recharge_s):
        """The recharge that counts in the mission time of trips flown in this order (trips on the
        last axis): every trip's but the last one's, unless `recharge_after_last_trip`."""
        recharge = np.asarray(recharge_s, dtype=np.float64)
        return recharge.sum(axis=-1) if self.recharge_after_last_trip else recharge[..., :-1].sum(axis=-1)

    def best_order_counted_recharge_s(self, recharge_s):
        """The counted recharge when the trip with the longest recharge is flown last (the best
        order, `service.core.trips.order_trips`); trips on the last axis, zeros for no trip."""
        recharge = np.asarray(recharge_s, dtype=np.float64)
        total = recharge.sum(axis=-1)
        return total if self.recharge_after_last_trip else total - recharge.max(axis=-1, initial=0.0)

    def best_order_counted_recharge_s_scalar(self, recharge_s: list[float]) -> float:
        """`best_order_counted_recharge_s` of one list of trips' recharge times, in plain floats."""
        total = sum(recharge_s)
        return total if self.recharge_after_last_trip or not recharge_s else total - max(recharge_s)

    def mission_time_s(self, distance_m, counted_recharge_s, task_hover_s=0.0):
        """Flight time over the total distance, the task hovers and the counted recharge."""
        return self.flight_time_s(distance_m) + task_hover_s + counted_recharge_s
