"""Seeded benchmark instances: point layouts, base placements, map scale and charger presets.

Every instance lives in a square map of side `SIDE_M` (7 km). With the default UAV the
safe trip range is R = 20.19 km, so the normalised range R/s (s = the farthest point
from the base) is about 4.4 with the base at the centre and 2.0-2.4 with it at a corner:
good routes fly about 2 trips at n = 20 and 5-6 at n = 200 (3 when clustered), and at
the corner the farthest points only just fit in a round trip (2 x 9.9 km <= R). The
paper does not give its map size; R/s is what decides the routing problem
(PROBLEM.md section 5), so its mission times compare with ours only through gaps.

Sets (the layouts and placements the policy is trained on, model_export/data.py):

- `uniform-centre`, `uniform-corner`, `uniform-inside`: uniform points, the base at the
  centre, at a random corner, or uniform inside the square;
- `clustered`: 2-7 Gaussian clusters (centres uniform in the middle 80 %, spread 2-12 %
  of the side, clipped to the square), the base at the centre;
- `clustered-corner`: clustered points drawn the same way (its own seeds), the base at a
  random corner (R/s about 2.0-2.4: the short-trip regime; not a training layout).

Presets: `paper` (the default charger: the battery is full on arrival, hover time ~0)
and `limited` (battery charge power capped at 87.6 W = 2C: every trip's recharge counts).
The same seed gives the same points under both presets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.charging import ChargerParams
from service.core.features import normalised_trip_range
from service.core.instance import Instance

SIDE_M = 7000.0
BASE_SEED = 20261213
SETS = ("uniform-centre", "uniform-corner", "uniform-inside", "clustered", "clustered-corner")
PRESETS = {
    "paper": ChargerParams(),
    "limited": ChargerParams(max_charge_power_w=87.6),
}


@dataclass(frozen=True)
class BenchInstance:
    """One seeded instance of a set, size and preset; `ordinal` is its place in the
    (preset, size) cell when the sets take turns (index 0 of every set first)."""

    set_name: str
    n: int
    index: int
    preset: str
    instance: Instance
    ordinal: int = 0

    @property
    def key(self) -> str:
        return f"{self.preset}/{self.set_name}/n{self.n}/{self.index}"

    @property
    def range_norm(self) -> float:
        return normalised_trip_range(self.instance)


def points_and_base(
    set_name: str, n: int, index: int, side_m: float = SIDE_M
) -> tuple[np.ndarray, np.ndarray]:
    """The base (2,) and points (n, 2) in metres of instance `index` of a set; seeded by (set, n, index)."""
    if set_name not in SETS:
        raise ValueError(f"unknown instance set {set_name!r}; choose from {', '.join(SETS)}")
    rng = np.random.default_rng([BASE_SEED, SETS.index(set_name), n, index])
    layout, _, placement = set_name.partition("-")
    if layout == "uniform":
        points = rng.uniform(0.0, 1.0, (n, 2))
    else:
        n_clusters = int(rng.integers(2, 8))
        centres = rng.uniform(0.1, 0.9, (n_clusters, 2))
        spread = rng.uniform(0.02, 0.12)
        points = np.clip(centres[rng.integers(0, n_clusters, n)] + rng.normal(0.0, spread, (n, 2)), 0.0, 1.0)
        placement = placement or "centre"
    if placement == "centre":
        base = np.array([0.5, 0.5])
    elif placement == "corner":
        base = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])[rng.integers(0, 4)]
    else:
        base = rng.uniform(0.0, 1.0, 2)
    return base * side_m, points * side_m


def make_instance(
    set_name: str,
    n: int,
    index: int,
    preset: str = "paper",
    side_m: float = SIDE_M,
    ordinal: int | None = None,
) -> BenchInstance:
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose from {', '.join(PRESETS)}")
    base, points = points_and_base(set_name, n, index, side_m)
    instance = Instance.build(base, points, charger=PRESETS[preset], max_points=max(1000, n))
    return BenchInstance(set_name, n, index, preset, instance, index if ordinal is None else ordinal)


def instance_grid(sizes, sets, presets, count_for_size, side_m: float = SIDE_M) -> list[BenchInstance]:
    """Every (preset, size, set, index) instance; `count_for_size(n)` instances per cell."""
    return [
        make_instance(set_name, n, index, preset, side_m, ordinal=index * len(sets) + position)
        for preset in presets
        for n in sizes
        for position, set_name in enumerate(sets)
        for index in range(count_for_size(n))
    ]


def route_request_body(instance: Instance, budget_ms: float, decoding: str = "auto") -> dict:
    """The POST /route JSON body of an instance (x/y metres, its charger's cap, one budget)."""
    coords = instance.coords_m.tolist()
    return {
        "base": {"x": coords[0][0], "y": coords[0][1]},
        "points": [{"x": x, "y": y} for x, y in coords[1:]],
        "charger": {"max_charge_power_w": instance.charger.max_charge_power_w},
        "latency_budget_ms": budget_ms,
        "decoding": decoding,
    }
