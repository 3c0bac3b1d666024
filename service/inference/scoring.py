"""How decoded rollouts are scored and read back: mission time after the best trip order.

`row_mission_times` is the closed form of `service.core.trips.order_trips` over a batch of
rollouts; `Best` keeps the best complete rollout per problem; `steps_to_trips` turns one
rollout's local node choices into trips in instance indices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from service.core.instance import Instance
from service.inference.problems import RoutingBatch

__all__ = ["Best", "best_order_mission_time_s", "row_mission_times", "steps_to_trips"]


def row_mission_times(batch: RoutingBatch, group_of_row: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Mission time (s) of every rollout after the best trip order and directions, (B,).

    The same closed form as `order_trips`: each trip flown in the direction with the lower
    hover time, and the trip with the largest hover flown last (its recharge is free). With
    task hovers a trip's energy is its flight plus its points' hovers as distance (the harvest
    still that of its real final leg), and the instance's task hover time is added.
    """
    instance = batch.instance
    rows, length = steps.shape
    path = np.concatenate([np.zeros((rows, 1), dtype=np.int64), steps], axis=1)
    coords = batch.coords_m[0][path] if batch.groups == 1 else batch.coords_m[group_of_row[:, None], path]
    leg = np.hypot(*np.moveaxis(coords[:, 1:] - coords[:, :-1], -1, 0))
    frm, to = path[:, :-1], path[:, 1:]
    trip_id = np.cumsum(frm == 0, axis=1) - 1
    flat = (np.arange(rows)[:, None] * length + trip_id).ravel()
    cells = rows * length

    def per_trip(values):
        return np.bincount(flat, weights=values.ravel(), minlength=cells).reshape(rows, length)

    final = (to == 0) & (frm != 0)
    first = (frm == 0) & (to != 0)
    energy_m = per_trip(leg)  # each trip's energy as distance: its flight ...
    if batch.hover_m is not None:  # ... plus the task hovers of its points
        hover = batch.hover_m[0][to] if batch.groups == 1 else batch.hover_m[group_of_row[:, None], to]
        energy_m = energy_m + per_trip(hover)
    final_m = per_trip(np.where(final, leg, 0.0))
    first_m = per_trip(np.where(first, leg, 0.0))
    real = per_trip(final.astype(np.float64)) > 0
    energy = instance.energy
    recharge = np.minimum(
        energy.trip_recharge_s(energy_m, final_m), energy.trip_recharge_s(energy_m, first_m)
    )
    recharge = np.where(real, recharge, 0.0)
    counted = energy.best_order_counted_recharge_s(recharge)
    if instance.hover_s is None:
        return energy.mission_time_s(leg.sum(axis=1), counted)
    return energy.mission_time_s(leg.sum(axis=1), counted, instance.task_hover_time_s)


def best_order_mission_time_s(instance: Instance, route) -> float:
    """Mission time of a route after the best trip order and directions (vectorised)."""
    batch = RoutingBatch.whole(instance)
    steps = np.asarray(route, dtype=np.int64)[None, 1:]
    return float(row_mission_times(batch, np.zeros(1, dtype=np.int64), steps)[0])


def steps_to_trips(steps_row: np.ndarray, node_index: np.ndarray) -> list[list[int]]:
    """One rollout's chosen local nodes -> trips in instance indices."""
    path = np.concatenate([[0], np.asarray(steps_row, dtype=np.int64)])
    pieces = np.split(path, np.flatnonzero(path == 0))
    return [node_index[p[1:]].tolist() for p in pieces if len(p) > 1]


@dataclass
class Best:
    """The best complete rollout per problem so far."""

    groups: int
    cost: np.ndarray = field(init=False)
    steps: list = field(init=False)
    rollouts: int = 0

    def __post_init__(self):
        self.cost = np.full(self.groups, np.inf)
        self.steps = [None] * self.groups

    def offer(self, batch: RoutingBatch, group_of_row: np.ndarray, steps: np.ndarray) -> None:
        cost = row_mission_times(batch, group_of_row, steps)
        self.rollouts += len(cost)
        for g in range(self.groups):
            rows = np.flatnonzero(group_of_row == g)
            if not len(rows):
                continue
            row = rows[int(np.argmin(cost[rows]))]
            if cost[row] < self.cost[g]:
                self.cost[g] = cost[row]
                self.steps[g] = steps[row]

    @property
    def complete(self) -> bool:
        return all(s is not None for s in self.steps)

    def trips(self, batch: RoutingBatch) -> list[list[int]]:
        out: list[list[int]] = []
        for g, steps in enumerate(self.steps):
            out += steps_to_trips(steps, batch.node_index[g])
        return out
