"""The decoding contract: what every strategy takes and returns.

A strategy's `decode(context, deadline)` gets a `DecodeContext` (the policy, the problem
batch and the encoder outputs, computed once per number of symmetric transforms) and an
absolute `time.perf_counter()` deadline, and returns a checked `Decoded` route or raises
`DecodingError` (the caller falls back).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from service.core.evaluate import route_problems
from service.core.instance import Instance
from service.core.trips import trips_to_route
from service.inference.onnx_policy import EncoderCache, OnnxPolicy
from service.inference.problems import RoutingBatch
from service.inference.scoring import best_order_mission_time_s

__all__ = ["NO_DEADLINE", "DecodeContext", "Decoded", "DecodingError", "DecodingStrategy"]

NO_DEADLINE = float("inf")


class DecodingError(RuntimeError):
    """The policy could not produce a feasible route (the caller falls back)."""


@dataclass
class DecodeContext:
    """The policy and the problem batch; encoder outputs are computed once and kept."""

    policy: OnnxPolicy
    batch: RoutingBatch
    _caches: dict[int, EncoderCache] = field(default_factory=dict)

    def cache(self, transforms: int = 1) -> EncoderCache:
        """Encoder context for rows g * T + t (problem g under symmetry t)."""
        if transforms not in self._caches:
            coords = self.batch.policy_coords(transforms)
            range_norm = np.repeat(self.batch.range_norm, transforms)
            if transforms > 1 and 1 in self._caches:
                groups = self.batch.groups
                keep = np.arange(groups * transforms).reshape(groups, transforms)[:, 1:].ravel()
                rest = self.policy.encode(coords[keep], range_norm[keep])
                position = np.r_[np.arange(groups) * transforms, keep]
                merged = EncoderCache.concat([self._caches[1], rest])
                self._caches[transforms] = merged.take(np.argsort(position))
            else:
                self._caches[transforms] = self.policy.encode(coords, range_norm)
        return self._caches[transforms]


@dataclass(frozen=True)
class Decoded:
    """The best route a strategy found: trips in instance indices, in decoding order."""

    trips: list[list[int]]
    strategy: str
    width: int
    rollouts: int  # complete rollouts scored
    truncated: bool  # the deadline cut the search short
    mission_time_s: float  # after ordering the trips

    @classmethod
    def build(
        cls,
        instance: Instance,
        trips,
        strategy: str,
        width: int,
        rollouts: int,
        truncated: bool,
        mission_time_s: float | None = None,
    ):
        trips = [list(map(int, t)) for t in trips if len(t)]
        route = trips_to_route(trips)
        problems = route_problems(instance, route)
        if problems:
            raise DecodingError(f"{strategy} decoded an infeasible route: {'; '.join(problems)}")
        if mission_time_s is None:
            mission_time_s = best_order_mission_time_s(instance, route)
        return cls(trips, strategy, width, rollouts, truncated, mission_time_s)


class DecodingStrategy(Protocol):
    name: str

    def decode(self, context: DecodeContext, deadline: float = NO_DEADLINE) -> Decoded: ...
