"""DAgger labels: the teacher (PyVRP) relabels the states the policy itself reaches.

For each instance the policy flies its greedy route; a decision step t is drawn uniformly
from 1 to the route's last decision, and the route's first t decisions are the prefix: the
trips it completed and the points of the trip it is in. What is left is a request with a
start state (PROBLEM.md section 6): the points not yet visited, the UAV at the base fully
charged and committed to the current trip's points so far. PyVRP from that start state
(`service.solvers.pyvrp_start`) answers it: how to go on from the prefix (the rest of the
current trip) and the trips after it.

`TripTeacher` then forces the prefix without loss (the policy's own states) and scores
every decision after it against the teacher's continuation, with the set target at the
base as for the other teachers (model_export/imitation.py). The PyVRP calls run in worker
processes, one batch ahead of the optimiser step (`DaggerLabeller`), so a step trains on
states its policy one step earlier reached.
"""

from __future__ import annotations

import multiprocessing
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from model_export.data import InstanceBatch, service_instances


@dataclass(frozen=True)
class DaggerLabel:
    """One relabelled state: the policy's first decisions (node indices, base 0), the rest of
    the trip the prefix ends in (empty when it ends at the base) and the teacher's other trips."""

    prefix: list[int]
    continuation: list[int]
    trips: list[list[int]]


def split_route(actions: list[int], t: int) -> tuple[list[list[int]], list[int]]:
    """The trips the first t decisions complete and the points of the trip they end in."""
    done, current = [], []
    for node in actions[:t]:
        if node == 0:
            if current:
                done.append(current)
            current = []
        else:
            current.append(node)
    return done, current


def decisions_of(actions: np.ndarray) -> int:
    """How many decisions a greedy route (node per step, trailing zeros after the end) takes:
    up to and including its final return to the base."""
    nonzero = np.flatnonzero(actions)
    return int(nonzero[-1]) + 2 if len(nonzero) else 0


def relabel(coords: np.ndarray, range_norm: float, actions: list[int], t: int, limit_ms: float, seed: int):
    """The `DaggerLabel` of one instance (normalised coords, base first) whose greedy route is
    `actions`, split after t decisions; None when the teacher found nothing feasible."""
    from service.core.instance import Instance
    from service.core.start import StartState
    from service.solvers.pyvrp_start import pyvrp_trips_from_start

    done, current = split_route(actions, t)
    visited = {p for trip in done for p in trip}
    free = [p for p in range(1, len(coords)) if p not in visited]  # original indices
    if not free:
        return None
    ((instance, _),) = service_instances(
        InstanceBatch(coords=coords[None], range_norm=np.array([range_norm]))
    )
    local = {p: i for i, p in enumerate(free, start=1)}  # original point -> residual point
    base = instance.coords_m[0]
    residual = Instance.build(
        base,
        instance.coords_m[free],
        uav=instance.uav,
        charger=instance.charger,
        start=StartState.at(float(base[0]), float(base[1]), 1.0, tuple(local[p] for p in current)),
    )
    trips = pyvrp_trips_from_start(residual, time.perf_counter() + limit_ms / 1000.0, seed=seed)
    if trips is None:
        return None
    original = [[free[i - 1] for i in trip] for trip in trips]  # residual point i: free[i - 1]
    continuation, rest = original[0][len(current) :], [trip for trip in original[1:] if trip]
    return DaggerLabel(prefix=[int(a) for a in actions[:t]], continuation=continuation, trips=rest)


def _relabel_task(task):
    return relabel(*task)


def residual_limit_ms(free_points: int, per_point_ms: float, floor_ms: float) -> float:
    """PyVRP's time for a residual problem of `free_points` points."""
    return max(floor_ms, per_point_ms * free_points)


class DaggerLabeller:
    """Relabels batches in `workers` processes: `submit` hands over a batch, `take` waits for
    the oldest one submitted; `in_flight` holds those not taken yet."""

    def __init__(self, workers: int = 1, per_point_ms: float = 3.0, floor_ms: float = 20.0, seed: int = 0):
        self.pool = multiprocessing.get_context("spawn").Pool(workers)
        self.per_point_ms = per_point_ms
        self.floor_ms = floor_ms
        self.seed = seed
        self.submitted = 0
        self.in_flight: deque = deque()

    def tasks(self, batch: InstanceBatch, actions: np.ndarray, rng: np.random.Generator) -> list[tuple]:
        """One `relabel` call per instance, its split drawn uniformly from 1 to the route's last
        decision."""
        out = []
        for b in range(len(batch.range_norm)):
            length = decisions_of(actions[b])
            t = int(rng.integers(1, max(2, length)))
            route = [int(a) for a in actions[b, :length]]
            free = len(batch.coords[b]) - 1 - sum(1 for a in route[:t] if a)
            limit = residual_limit_ms(free, self.per_point_ms, self.floor_ms)
            out.append(
                (batch.coords[b], float(batch.range_norm[b]), route, t, limit, self.seed + self.submitted + b)
            )
        return out

    def submit(self, batch: InstanceBatch, actions: np.ndarray, rng: np.random.Generator, note=None) -> None:
        """Queue a batch and its greedy routes (B, steps); `note` comes back with it."""
        tasks = self.tasks(batch, actions, rng)
        self.submitted += len(tasks)
        self.in_flight.append((batch, self.pool.map_async(_relabel_task, tasks), note))

    def take(self) -> tuple[InstanceBatch, list[DaggerLabel | None], object]:
        """The oldest batch submitted, its labels and its note."""
        batch, result, note = self.in_flight.popleft()
        return batch, result.get(), note

    def close(self) -> None:
        self.pool.terminate()
