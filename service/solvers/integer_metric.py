"""Integer distances for solvers that need them (PyVRP, OR-Tools), rounded the safe way.

Leg lengths are rounded up and the range down, so any trip an integer solver accepts
is within the range in real metres.

Task hovers (PROBLEM.md section 6) are in the legs: leg i-j is d'(i, j) = d(i, j) +
(hover_m[i] + hover_m[j]) / 2 (`Instance.hover_m`, 0 at the base), so a trip's length is
its flight plus its task hovers as distance, the quantity the range R bounds, and a
solver's distance objective is the total distance plus a constant. Symmetric, like d.
"""

from __future__ import annotations

import math

import numpy as np

from service.core.instance import Instance, pairwise_distance_m

UNIT_M = 1e-3  # one millimetre


def leg_matrix(instance: Instance, unit_m: float = UNIT_M) -> np.ndarray:
    """(n+1, n+1) int64 leg lengths d' in `unit_m` (task hovers included), each rounded up;
    0 on the diagonal. From the instance's metre matrix (`Instance.distance_matrix_m`, built
    once and kept: our search and the evaluator use it too); the same values as `leg_matrix_of`
    its coordinates."""
    hover_m = instance.hover_m if instance.hover_s is not None else None
    return legs_of_distances(instance.distance_matrix_m, hover_m, unit_m)


def leg_matrix_of(
    coords_m: np.ndarray, hover_m: np.ndarray | None = None, unit_m: float = UNIT_M
) -> np.ndarray:
    """`leg_matrix` of arbitrary nodes `coords_m` (m, 2) with their hovers as distance (None: none)."""
    return legs_of_distances(pairwise_distance_m(coords_m), hover_m, unit_m, scratch=True)


def legs_of_distances(
    distance_m: np.ndarray, hover_m: np.ndarray | None = None, unit_m: float = UNIT_M, scratch: bool = False
) -> np.ndarray:
    """(m, m) int64 legs in `unit_m`, rounded up, of a metre matrix and the nodes' hovers as
    distance (None: none); `scratch`: `distance_m` may be overwritten."""
    d = distance_m if scratch else None
    if hover_m is not None:
        half = 0.5 * np.asarray(hover_m, dtype=np.float64)
        d = np.add(distance_m, np.add.outer(half, half), out=d)
        np.fill_diagonal(d, 0.0)
        np.divide(d, unit_m, out=d)
    else:
        d = np.divide(distance_m, unit_m, out=d)
    np.ceil(d, out=d)
    return d.astype(np.int64)


def range_units(instance: Instance, unit_m: float = UNIT_M) -> int:
    """The safe trip range R in `unit_m`, rounded down."""
    return distance_units(instance.max_trip_distance_m, unit_m)


def distance_units(distance_m: float, unit_m: float = UNIT_M) -> int:
    """A range in `unit_m`, rounded down (0 at least)."""
    return max(0, math.floor(distance_m / unit_m))
