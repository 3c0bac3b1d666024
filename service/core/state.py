"""Step-by-step decoding state and feasibility mask of the paper's decoder (batched numpy).

A node i > 0 may be chosen when it is unvisited and the UAV can reach it and still
fly back: d(current, i) + d(i, 0) <= remaining range. The base may be chosen when the
UAV is not already there. Once every point is visited the only move is the base,
and a finished rollout stays there. Works in any consistent length unit (metres or
the policy's normalised frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

# Tighter than the evaluator's 1e-9 so that decoded routes always pass it.
MASK_RTOL = 1e-10


@dataclass(frozen=True)
class DecodingState:
    coords: np.ndarray  # (B, N+1, 2) or (1, N+1, 2) shared by all rows; node 0 is the base
    depot_distance: np.ndarray  # (B, N+1) or (1, N+1)
    max_trip: np.ndarray  # (B,)
    current: np.ndarray  # (B,) int64
    remaining: np.ndarray  # (B,) range left on the current trip
    visited: np.ndarray  # (B, N+1) bool; column 0 stays False
    n_visited: np.ndarray  # (B,) int64
    length: np.ndarray  # (B,) total distance flown so far
    # optional precomputed distances of G problems (the decoder's hot path): `distance[g, i, j]`
    # equals what distances_from_current computes; `coords` is then (G, N+1, 2), `group` (B,)
    # gives each row's problem and `depot_distance` is (1, N+1) or (B, N+1)
    distance: np.ndarray | None = field(default=None, repr=False)
    group: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def initial(cls, coords: np.ndarray, max_trip, batch_size: int | None = None) -> DecodingState:
        """Everyone at the base with a full range; 2-D `coords` is shared by `batch_size` rows."""
        coords = np.asarray(coords, dtype=np.float64)
        if coords.ndim == 2:
            coords = coords[None]
        batch = batch_size if batch_size is not None else coords.shape[0]
        nodes = coords.shape[1]
        depot_distance = np.hypot(*np.moveaxis(coords - coords[:, :1, :], -1, 0))
        max_trip = np.broadcast_to(np.asarray(max_trip, dtype=np.float64), (batch,)).copy()
        return cls(
            coords=coords,
            depot_distance=depot_distance,
            max_trip=max_trip,
            current=np.zeros(batch, dtype=np.int64),
            remaining=max_trip.copy(),
            visited=np.zeros((batch, nodes), dtype=bool),
            n_visited=np.zeros(batch, dtype=np.int64),
            length=np.zeros(batch),
        )

    @property
    def batch_size(self) -> int:
        return len(self.current)

    @property
    def n_points(self) -> int:
        return self.coords.shape[1] - 1

    @property
    def all_visited(self) -> np.ndarray:
        return self.n_visited >= self.n_points

    @property
    def finished(self) -> np.ndarray:
        return self.all_visited & (self.current == 0)

    def distances_from_current(self) -> np.ndarray:
        """(B, N+1): distance from each row's current node to every node."""
        if self.distance is not None:
            if self.distance.shape[0] == 1:
                return self.distance[0, self.current]
            return self.distance[self.group, self.current]
        rows = np.arange(self.batch_size) if self.coords.shape[0] > 1 else 0
        here = self.coords[rows, self.current]
        return np.hypot(*np.moveaxis(self.coords - here[:, None, :], -1, 0))

    def mask(self) -> np.ndarray:
        """(B, N+1) bool: True where the node may be chosen next."""
        reach = self.distances_from_current() + self.depot_distance
        slack = self.max_trip * MASK_RTOL
        feasible = (~self.visited) & (reach <= (self.remaining + slack)[:, None])
        feasible = np.broadcast_to(feasible, self.visited.shape).copy()
        feasible[:, 0] = self.current != 0
        feasible[self.finished, 0] = True
        return feasible

    def update(self, selected) -> DecodingState:
        """State after moving every rollout to its selected node."""
        selected = np.asarray(selected, dtype=np.int64)
        rows = np.arange(self.batch_size)
        if self.distance is None:
            step = self.distances_from_current()[rows, selected]
        elif self.distance.shape[0] == 1:
            step = self.distance[0, self.current, selected]
        else:
            step = self.distance[self.group, self.current, selected]
        at_base = selected == 0
        visited = self.visited.copy()
        newly = (~at_base) & (~visited[rows, selected])
        visited[rows[~at_base], selected[~at_base]] = True
        remaining = np.where(at_base, self.max_trip, self.remaining - step)
        return replace(
            self,
            current=selected,
            remaining=remaining,
            visited=visited,
            n_visited=self.n_visited + newly,
            length=self.length + step,
        )

    def take(self, index) -> DecodingState:
        """Rows of the batch, e.g. the parents of the surviving beams."""
        index = np.asarray(index, dtype=np.int64)
        coords_per_row = self.group is None and self.coords.shape[0] > 1
        return replace(
            self,
            coords=self.coords[index] if coords_per_row else self.coords,
            depot_distance=self.depot_distance[index]
            if self.depot_distance.shape[0] > 1
            else self.depot_distance,
            max_trip=self.max_trip[index],
            current=self.current[index],
            remaining=self.remaining[index],
            visited=self.visited[index],
            n_visited=self.n_visited[index],
            length=self.length[index],
            group=None if self.group is None else self.group[index],
        )


def routes_from_steps(steps: np.ndarray) -> list[list[int]]:
    """Routes from a (B, T) array of selected nodes, cut where each rollout finished."""
    routes = []
    for row in np.asarray(steps):
        route = [0]
        for node in row.tolist():
            route.append(node)
            if node == 0 and route[-2] == 0:
                route.pop()
                break
        while len(route) > 1 and route[-1] == 0 and route[-2] == 0:
            route.pop()
        routes.append(route)
    return routes
