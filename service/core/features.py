"""The policy's normalised frame (PROBLEM.md section 5): the one place that normalises.

Coordinates are shifted so the base is at the origin and divided by the scale s, the
largest base-to-point distance, so every point lies in the unit disc. The trip range
becomes r = R / s >= 2 (every point is reachable). Routing in this frame is the same
problem as in metres; only the per-trip charging terms are not scale-free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.core.instance import Instance

# The 8 symmetries of the square about the base: (swap x/y, flip x, flip y).
SYMMETRIES = [(swap, fx, fy) for swap in (False, True) for fx in (1.0, -1.0) for fy in (1.0, -1.0)]


@dataclass(frozen=True)
class PolicyFrame:
    coords: np.ndarray  # (n+1, 2), base at the origin, max point norm 1
    range_norm: float  # R / s
    scale_m: float  # s


def frame_scale_m(farthest_m):
    """The scale s: the farthest point's distance from the base, 1 m when every point is at
    the base (so the frame stays finite). Works on arrays (batched) and floats."""
    return np.where(farthest_m > 0.0, farthest_m, 1.0)


def normalise_coords(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched (..., n+1, 2) -> base-centred coords with max point norm 1, and the scale s."""
    shifted = coords - coords[..., :1, :]
    scale = frame_scale_m(np.linalg.norm(shifted, axis=-1).max(axis=-1))
    return shifted / scale[..., None, None], scale


def normalised_trip_range(instance: Instance) -> float:
    """The normalised trip range R/s, with s from `frame_scale_m`."""
    return instance.max_trip_distance_m / float(frame_scale_m(instance.depot_distance_m.max()))


def policy_frame(instance: Instance) -> PolicyFrame:
    coords, scale = normalise_coords(instance.coords_m)
    return PolicyFrame(coords=coords, range_norm=normalised_trip_range(instance), scale_m=float(scale))


def symmetric_transforms(coords: np.ndarray, count: int = 8) -> np.ndarray:
    """The first `count` of the 8 dihedral transforms of base-centred coords, (count, n+1, 2)."""
    out = []
    for swap, fx, fy in SYMMETRIES[:count]:
        xy = coords[:, ::-1] if swap else coords
        out.append(xy * np.array([fx, fy]))
    return np.stack(out)
