"""Step-by-step decoding state and feasibility mask of the paper's decoder (batched numpy).

A node i > 0 may be chosen when it is unvisited and the UAV can reach it, hover there for
its task and still fly back: d(current, i) + hover_m[i] + d(i, 0) <= remaining range
(`hover_m`: the task hover's energy as flight distance, PROBLEM.md section 6; none: 0).
Moving to i spends d(current, i) + hover_m[i] of the range. The base may be chosen when
the UAV is not already there. Once every point is visited the only move is the base,
and a finished rollout stays there. Works in any consistent length unit (metres or
the policy's normalised frame).

The rules have one home each here, on arrays the caller owns (so the decoder's hot loops
reuse their buffers): `home_cost`, `reach` and `feasible_mask` (the mask), `advance` (a move,
batched) and `advance_one` (the same move on one rollout's Python scalars, the
latency-critical path). Without hovers (`hover_m` None) no hover term is added anywhere, so
those routes are exactly the hover-free rule's.
`DecodingState` is the immutable form the tests and the beam search use; the torch mirror
for training is `model_export/env.py`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

# Tighter than the evaluator's 1e-9 so that decoded routes always pass it.
MASK_RTOL = 1e-10


def home_cost(depot_distance: np.ndarray, hover_m: np.ndarray | None = None) -> np.ndarray:
    """hover_m[i] + d(i, 0): what choosing i commits besides the flight to it (its task hover,
    then the way home); `depot_distance` itself without hovers. Computed once per rollout batch."""
    return depot_distance if hover_m is None else hover_m + depot_distance


def reach(from_current: np.ndarray, home: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """d(current, i) + hover_m[i] + d(i, 0): the range a move to i commits (fly there, hover,
    then home); `home` is `home_cost(depot_distance, hover_m)` (the depot distances without hovers)."""
    return np.add(from_current, home, out=out)


def feasible_mask(
    reach_m: np.ndarray,
    remaining,
    max_trip,
    unvisited: np.ndarray,
    current,
    all_visited,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """True where a node may be chosen next: the module's mask rule.

    Batched: `reach_m` and `unvisited` are (B, N+1), the rest (B,). One rollout: (N+1,) and
    Python scalars. A point needs `unvisited` and `reach_m <= remaining` (+ `MASK_RTOL` of
    `max_trip`); the base needs the UAV away from it or every point visited (a finished
    rollout stays there). Column 0 of `unvisited` is ignored. Written into `out` if given.
    """
    limit = remaining + max_trip * MASK_RTOL
    if reach_m.ndim == 1:
        out = np.less_equal(reach_m, limit, out=out)
        out &= unvisited
        out[0] = current != 0 or all_visited
        return out
    out = np.less_equal(reach_m, limit[:, None], out=out)
    out &= unvisited
    out[:, 0] = (current != 0) | all_visited
    return out


def advance(
    selected: np.ndarray,
    step: np.ndarray,
    max_trip: np.ndarray,
    remaining: np.ndarray,
    unvisited: np.ndarray,
    n_visited: np.ndarray,
    length: np.ndarray,
    hover: np.ndarray | None = None,
    rows: np.ndarray | None = None,
) -> None:
    """Move every rollout to its `selected` node, `step` = d(current, selected) away, in place.

    The base recharges to `max_trip`; a point spends `step` (plus `hover`, the task hover of
    each selected node as distance, when given) of the range and, the first time, counts as
    visited; `length` counts the flight only. Column 0 of `unvisited` is left False after a
    base visit (ignored). `rows` is arange(B), if the caller keeps it.
    """
    rows = np.arange(len(selected)) if rows is None else rows
    at_base = selected == 0
    n_visited += unvisited[rows, selected] & ~at_base
    unvisited[rows, selected] = False
    np.subtract(remaining, step if hover is None else step + hover, out=remaining)
    np.copyto(remaining, max_trip, where=at_base)
    length += step


def advance_one(
    node: int, step: float, remaining: float, max_trip: float, unvisited: np.ndarray, hover: float = 0.0
):
    """`advance` for one rollout on Python scalars (the same arithmetic): the range left after
    the move and whether it visited a new point; marks the point in `unvisited` (N+1,).
    `hover` is the node's task hover as distance (0.0 without hovers: step + 0.0 == step)."""
    if node == 0:
        return max_trip, False
    if unvisited[node]:
        unvisited[node] = False
        return remaining - (step + hover), True
    return remaining - (step + hover), False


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
    # each node's task hover as distance, laid out as `depot_distance` ((1, N+1) or (B, N+1));
    # None: no hovers (the hover-free rule, no extra work)
    hover_m: np.ndarray | None = field(default=None, repr=False)
    # optional with `distance`: reach(distance, home_cost(...)) of the G problems, (G, N+1, N+1);
    # `mask` then gathers rows of it instead of adding them up every step (the same numbers)
    reach_m: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def initial(
        cls, coords: np.ndarray, max_trip, batch_size: int | None = None, hover_m: np.ndarray | None = None
    ) -> DecodingState:
        """Everyone at the base with a full range; 2-D `coords` is shared by `batch_size` rows.

        `hover_m` (N+1,) or like the depot distances: each node's task hover as distance."""
        coords = np.asarray(coords, dtype=np.float64)
        if coords.ndim == 2:
            coords = coords[None]
        batch = batch_size if batch_size is not None else coords.shape[0]
        nodes = coords.shape[1]
        depot_distance = np.hypot(*np.moveaxis(coords - coords[:, :1, :], -1, 0))
        max_trip = np.broadcast_to(np.asarray(max_trip, dtype=np.float64), (batch,)).copy()
        if hover_m is not None:
            hover_m = np.asarray(hover_m, dtype=np.float64).reshape(-1, nodes)
        return cls(
            coords=coords,
            depot_distance=depot_distance,
            max_trip=max_trip,
            current=np.zeros(batch, dtype=np.int64),
            remaining=max_trip.copy(),
            visited=np.zeros((batch, nodes), dtype=bool),
            n_visited=np.zeros(batch, dtype=np.int64),
            length=np.zeros(batch),
            hover_m=hover_m,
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

    def reach_from_current(self) -> np.ndarray:
        """(B, N+1): d(current, i) + hover_m[i] + d(i, 0), what a move to each node commits."""
        if self.reach_m is not None:
            if self.reach_m.shape[0] == 1:
                return self.reach_m[0, self.current]
            return self.reach_m[self.group, self.current]
        return reach(self.distances_from_current(), home_cost(self.depot_distance, self.hover_m))

    def mask(self) -> np.ndarray:
        """(B, N+1) bool: True where the node may be chosen next."""
        reach_m = self.reach_from_current()
        return feasible_mask(
            reach_m, self.remaining, self.max_trip, ~self.visited, self.current, self.all_visited
        )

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
        remaining, n_visited, length = self.remaining.copy(), self.n_visited.copy(), self.length.copy()
        unvisited = ~self.visited
        hover = None
        if self.hover_m is not None:
            hover = self.hover_m[0, selected] if self.hover_m.shape[0] == 1 else self.hover_m[rows, selected]
        advance(selected, step, self.max_trip, remaining, unvisited, n_visited, length, hover)
        visited = ~unvisited
        visited[:, 0] = False
        return replace(
            self, current=selected, remaining=remaining, visited=visited, n_visited=n_visited, length=length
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
            hover_m=self.hover_m[index]
            if self.hover_m is not None and self.hover_m.shape[0] > 1
            else self.hover_m,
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
