"""Batched torch routing environment: the torch mirror of service/core's mask and energy model.

State is (B instances, R rollouts each). The mask rule mirrors
service/core/state.py exactly; tests/test_torch_env.py checks both on seeded
instances, and the mission-time cost below against service/core/evaluate.py.
"""

from __future__ import annotations

import math

import torch

from service.core.state import MASK_RTOL


class RoutingEnv:
    def __init__(self, coords: torch.Tensor, range_norm: torch.Tensor, rollouts: int):
        self.coords = coords  # (B, N+1, 2)
        self.range_norm = range_norm  # (B,)
        batch, nodes, _ = coords.shape
        self.batch, self.rollouts, self.nodes = batch, rollouts, nodes
        self.depot_distance = coords.norm(dim=-1)  # (B, N+1)
        self.current = torch.zeros(batch, rollouts, dtype=torch.long, device=coords.device)
        self.remaining = range_norm[:, None].expand(batch, rollouts).clone()
        self.visited = torch.zeros(batch, rollouts, nodes, dtype=torch.bool, device=coords.device)
        self.n_visited = torch.zeros(batch, rollouts, dtype=torch.long, device=coords.device)
        self.length = torch.zeros(batch, rollouts, dtype=coords.dtype, device=coords.device)
        self._distances: torch.Tensor | None = None

    @property
    def finished(self) -> torch.Tensor:
        return (self.n_visited >= self.nodes - 1) & (self.current == 0)

    def all_finished(self) -> bool:
        return bool(self.finished.all())

    def distances_from_current(self) -> torch.Tensor:
        if self._distances is None:
            here = self.coords.gather(1, self.current.unsqueeze(-1).expand(-1, -1, 2))  # (B, R, 2)
            self._distances = (self.coords[:, None, :, :] - here[:, :, None, :]).norm(dim=-1)
        return self._distances

    def mask(self) -> torch.Tensor:
        """(B, R, N+1) bool, True where feasible; same rule as DecodingState.mask."""
        reach = self.distances_from_current() + self.depot_distance[:, None, :]
        slack = (self.range_norm * MASK_RTOL)[:, None, None]
        feasible = (~self.visited) & (reach <= self.remaining.unsqueeze(-1) + slack)
        depot_ok = (self.current != 0) | self.finished
        return torch.cat([depot_ok.unsqueeze(-1), feasible[..., 1:]], dim=-1)

    def step(self, selected: torch.Tensor) -> None:
        step_len = self.distances_from_current().gather(2, selected.unsqueeze(-1)).squeeze(-1)
        at_base = selected == 0
        newly = (~at_base) & ~self.visited.gather(2, selected.unsqueeze(-1)).squeeze(-1)
        self.visited = self.visited.scatter(2, selected.unsqueeze(-1), True)
        self.visited[..., 0] = False
        self.n_visited = self.n_visited + newly.long()
        self.remaining = torch.where(
            at_base, self.range_norm[:, None].expand_as(self.remaining), self.remaining - step_len
        )
        self.length = self.length + step_len
        self.current = selected
        self._distances = None


def approach_harvest_j(final_leg_m: torch.Tensor, phys: dict) -> torch.Tensor:
    """E_fly of PROBLEM.md section 3 in torch (same closed form as ChargerParams)."""
    kc, dh, v = phys["harvest_constant_w_m2"], phys["hover_height_m"], phys["speed_mps"]
    x0 = torch.clamp(final_leg_m, max=phys["activation_radius_m"])
    cap = phys.get("max_charge_power_w")
    if cap is None:
        return kc / (v * dh) * torch.atan(x0 / dh)
    cap_w = phys["flight_power_w"] + cap
    x_cap = math.sqrt(max(0.0, kc / cap_w - dh**2))
    x_capped = torch.clamp(x0, max=x_cap)
    return (cap_w * x_capped + kc / dh * (torch.atan(x0 / dh) - torch.atan(x_capped / dh))) / v


def recharge_s(trip_m: torch.Tensor, final_leg_m: torch.Tensor, phys: dict) -> torch.Tensor:
    """Hover time to full after each trip: EnergyModel.trip_recharge_s in torch."""
    spent = phys["flight_power_w"] * trip_m / phys["speed_mps"]
    missing = torch.clamp(spent - approach_harvest_j(final_leg_m, phys), min=0.0)
    return torch.clamp(missing, max=phys["battery_j"]) / phys["hover_charge_rate_w"]


def physics_constants(instance) -> dict:
    """The scalars the torch cost needs, read off a service.core Instance's energy model."""
    charger, energy = instance.charger, instance.energy
    return {
        "speed_mps": energy.speed_mps,
        "flight_power_w": energy.flight_power_w,
        "battery_j": energy.battery_j,
        "hover_charge_rate_w": energy.hover_charge_rate_w,
        "harvest_constant_w_m2": charger.harvest_constant_w_m2,
        "hover_height_m": charger.hover_height_m,
        "activation_radius_m": charger.activation_radius_m,
        "max_charge_power_w": charger.max_charge_power_w,
        "recharge_after_last_trip": instance.recharge_after_last_trip,
    }


def mission_time_s(coords_m: torch.Tensor, routes: torch.Tensor, phys: dict) -> torch.Tensor:
    """Mission time of routes (B, T) padded with trailing zeros, coords in metres (B, N+1, 2)."""
    pts = coords_m.gather(1, routes.unsqueeze(-1).expand(-1, -1, 2))
    leg = (pts[:, 1:] - pts[:, :-1]).norm(dim=-1)  # (B, T-1)
    frm, to = routes[:, :-1], routes[:, 1:]
    trip_id = torch.cumsum((frm == 0).long(), dim=1) - 1
    n_slots = routes.shape[1]
    trip_m = torch.zeros(routes.shape[0], n_slots, dtype=leg.dtype).scatter_add(1, trip_id, leg)
    final = (to == 0) & (frm != 0)
    final_leg = torch.zeros_like(trip_m).scatter_add(
        1, trip_id, torch.where(final, leg, torch.zeros_like(leg))
    )
    real = torch.zeros_like(trip_m, dtype=torch.bool).scatter(1, trip_id, final)
    hover = torch.where(real, recharge_s(trip_m, final_leg, phys), 0.0)
    if not phys["recharge_after_last_trip"]:
        last = (real.long() * torch.arange(n_slots)).argmax(dim=1, keepdim=True)
        hover = hover.scatter(1, last, 0.0)
    return leg.sum(dim=1) / phys["speed_mps"] + hover.sum(dim=1)
