"""Seeded training/validation instances in the policy's normalised frame.

Points are uniform or clustered in the unit square; the base sits at the centre, a
corner or anywhere inside; the trip range spans "many short trips" (r = 2, the
farthest point needs its own trip) to "nearly one tour" (r about the TSP length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.features import normalise_coords

BASE_PLACEMENTS = ("centre", "corner", "inside")
POINT_LAYOUTS = ("uniform", "clustered")


@dataclass(frozen=True)
class InstanceBatch:
    coords: np.ndarray  # (B, n+1, 2) float64, normalised, base at the origin
    range_norm: np.ndarray  # (B,)


def _points(rng: np.random.Generator, batch: int, n: int, layout: str) -> np.ndarray:
    if layout == "uniform":
        return rng.uniform(0.0, 1.0, (batch, n, 2))
    n_clusters = rng.integers(2, 8, size=batch)
    out = np.empty((batch, n, 2))
    for b in range(batch):
        centres = rng.uniform(0.1, 0.9, (n_clusters[b], 2))
        which = rng.integers(0, n_clusters[b], size=n)
        spread = rng.uniform(0.02, 0.12)
        out[b] = np.clip(centres[which] + rng.normal(0.0, spread, (n, 2)), 0.0, 1.0)
    return out


def _base(rng: np.random.Generator, batch: int, placement: str) -> np.ndarray:
    if placement == "centre":
        return np.full((batch, 2), 0.5)
    if placement == "corner":
        corners = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
        return corners[rng.integers(0, 4, size=batch)]
    return rng.uniform(0.0, 1.0, (batch, 2))


def tour_length_estimate(coords: np.ndarray) -> np.ndarray:
    """Beardwood-Halton-Hammersley estimate 0.7124 sqrt(n A) of the TSP tour in the frame."""
    n = coords.shape[-2]
    span = coords.max(axis=-2) - coords.min(axis=-2)
    area = np.maximum(span[..., 0] * span[..., 1], 1e-3)
    return 0.7124 * np.sqrt(n * area) + 1.0


def sample_instances(
    rng: np.random.Generator,
    batch: int,
    n: int,
    layout: str | None = None,
    placement: str | None = None,
    range_norm: float | None = None,
    range_sides: float | None = None,
) -> InstanceBatch:
    """A batch of one size n; layout/placement/range drawn per batch unless given.

    `range_sides` gives every instance the trip range of a fixed map instead: R over the
    side of the square (2.88 for the default UAV on a 7 km map), so r = range_sides / s
    with s the farthest point from the base in sides, as the service would see it."""
    layout = layout or POINT_LAYOUTS[rng.integers(0, 2)]
    placement = placement or BASE_PLACEMENTS[rng.integers(0, 3)]
    raw = np.concatenate([_base(rng, batch, placement)[:, None, :], _points(rng, batch, n, layout)], axis=1)
    coords, scale_sides = normalise_coords(raw)
    if range_sides is not None:
        r = range_sides / scale_sides
    elif range_norm is None:
        r_max = np.maximum(tour_length_estimate(coords), 3.0)
        r = 2.0 * np.exp(rng.uniform(0.0, 1.0, batch) * np.log(r_max / 2.0))
    else:
        r = np.full(batch, float(range_norm))
    return InstanceBatch(coords=coords, range_norm=r)


def service_instances(batch: InstanceBatch) -> list:
    """Each instance as a service.core Instance (default UAV and charger, its range R) with
    the metres per normalised unit, R / r: how the trainer hands instances to the numpy solvers."""
    from service.core.instance import Instance
    from service.core.uav import UavParams

    reference_range_m = UavParams().max_trip_distance_m
    out = []
    for coords, r in zip(batch.coords, batch.range_norm):
        scale_m = reference_range_m / r
        out.append((Instance.build(coords[0] * scale_m, coords[1:] * scale_m), scale_m))
    return out


def validation_set(
    seed: int = 20261213, per_cell: int = 8, sizes=(20, 50, 100), range_sides: float | None = None
) -> list[InstanceBatch]:
    """Fixed seeded validation batches: every size x layout x base placement (trip ranges
    drawn as in training, or all of one map's, see `sample_instances`)."""
    rng = np.random.default_rng(seed)
    return [
        sample_instances(rng, per_cell, n, layout, placement, range_sides=range_sides)
        for n in sizes
        for layout in POINT_LAYOUTS
        for placement in BASE_PLACEMENTS
    ]
