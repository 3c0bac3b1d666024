"""What one encoder/decoder pass routes: G problems padded to a common node count.

A whole instance is one problem (G = 1). Above the trained size an instance is split
into angular sectors around the base (`RoutingBatch.sectors`) that are decoded together:
every sector is padded to the largest sector's size with dummy nodes placed at the base,
which start out visited, so no rollout can ever choose them (the encoder still sees them;
equal-count sectors keep that to at most one dummy per sector).

Masks and costs work in base-centred metres (`coords_m`; task hovers as distance,
`hover_m`); only the encoder's input is normalised, by `service.core.features.normalise_coords`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from service.core.features import normalise_coords, symmetric_transforms
from service.core.instance import Instance
from service.core.state import home_cost, reach


@dataclass(frozen=True, eq=False)
class RoutingBatch:
    instance: Instance
    coords_m: np.ndarray  # (G, N+1, 2) base-centred metres; dummy nodes at the base
    scale_m: np.ndarray  # (G,) the scale s of each problem's policy frame
    padding: np.ndarray  # (G, N+1) True for dummy nodes
    node_index: np.ndarray  # (G, N+1) the instance index of each local node (0 for base and dummies)

    @classmethod
    def whole(cls, instance: Instance) -> RoutingBatch:
        coords = (instance.coords_m - instance.coords_m[0])[None]
        _, scale = normalise_coords(coords)
        nodes = instance.n_points + 1
        return cls(
            instance=instance,
            coords_m=coords,
            scale_m=np.atleast_1d(scale).astype(np.float64),
            padding=np.zeros((1, nodes), dtype=bool),
            node_index=np.arange(nodes, dtype=np.int64)[None],
        )

    @classmethod
    def sectors(
        cls, instance: Instance, max_points: int = 150, range_norm_max: float | None = None
    ) -> RoutingBatch:
        """Equal-count angular sectors of at most `max_points` points, cut at the widest angular gap.

        With `range_norm_max`, a sector whose R/s would exceed it (all its points close to the
        base) is scaled as if its farthest point were at R / range_norm_max.
        """
        n = instance.n_points
        groups = max(1, math.ceil(n / max_points))
        shifted = instance.coords_m - instance.coords_m[0]
        angle = np.arctan2(shifted[1:, 1], shifted[1:, 0])
        order = np.argsort(angle, kind="stable")
        if n > 1:
            gaps = np.diff(np.r_[angle[order], angle[order[0]] + 2 * np.pi])
            order = np.roll(order, -(int(np.argmax(gaps)) + 1))
        members = np.array_split(order + 1, groups)
        nodes = max(len(m) for m in members) + 1
        node_index = np.zeros((groups, nodes), dtype=np.int64)
        padding = np.zeros((groups, nodes), dtype=bool)
        for g, m in enumerate(members):
            node_index[g, 1 : len(m) + 1] = m
            padding[g, len(m) + 1 :] = True
        coords = shifted[node_index]  # dummies map to index 0: the base
        _, scale = normalise_coords(coords)
        if range_norm_max is not None:
            scale = np.maximum(scale, instance.max_trip_distance_m / range_norm_max)
        return cls(instance, coords, np.asarray(scale, dtype=np.float64), padding, node_index)

    @cached_property
    def distance_m(self) -> np.ndarray:
        """(G, N+1, N+1) distances; [g, i, j] computed as DecodingState.distances_from_current does
        (the same subtractions and hypot, on contiguous coordinate columns)."""
        x, y = (np.ascontiguousarray(self.coords_m[:, :, k]) for k in (0, 1))
        return np.hypot(x[:, None, :] - x[:, :, None], y[:, None, :] - y[:, :, None])

    @cached_property
    def reach_m(self) -> np.ndarray:
        """(G, N+1, N+1): [g, i, j] = d(i, j) + hover_m[j] + d(j, 0), what a move from i to j
        commits (`service.core.state.reach`, the same additions as a step's), computed once."""
        distance = self.distance_m
        return reach(distance, home_cost(distance[:, 0, :], self.hover_m)[:, None, :])

    @cached_property
    def hover_m(self) -> np.ndarray | None:
        """(G, N+1) each local node's task hover as distance (`Instance.hover_m`), 0 for the base
        and the dummy nodes; None when the instance has no hover times."""
        if self.instance.hover_s is None:
            return None
        hover = self.instance.hover_m[self.node_index]  # dummies map to index 0: the base, 0
        hover[:, 0] = 0.0
        return hover

    @property
    def groups(self) -> int:
        return self.coords_m.shape[0]

    @property
    def n_nodes(self) -> int:
        """N + 1: local nodes per problem, base and dummies included."""
        return self.coords_m.shape[1]

    @property
    def max_trip_m(self) -> float:
        return self.instance.max_trip_distance_m

    @property
    def range_norm(self) -> np.ndarray:
        return self.max_trip_m / self.scale_m

    def policy_coords(self, transforms: int = 1) -> np.ndarray:
        """(G * T, N+1, 2) float32 encoder input, row g * T + t: problem g under symmetry t."""
        frame = self.coords_m / self.scale_m[:, None, None]
        if transforms == 1:
            return frame.astype(np.float32)
        return np.concatenate([symmetric_transforms(c, transforms) for c in frame]).astype(np.float32)
