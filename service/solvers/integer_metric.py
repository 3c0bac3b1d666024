"""Integer distances for solvers that need them (PyVRP, OR-Tools), rounded the safe way.

Leg lengths are rounded up and the range down, so any trip an integer solver accepts
is within the range in real metres.
"""

from __future__ import annotations

import math

import numpy as np

from service.core.instance import Instance

UNIT_M = 1e-3  # one millimetre


def leg_matrix(instance: Instance, unit_m: float = UNIT_M) -> np.ndarray:
    """(n+1, n+1) int64 leg lengths in `unit_m`, each rounded up."""
    x, y = instance.coords_m[:, 0], instance.coords_m[:, 1]
    d = np.subtract.outer(x, x)
    d *= d
    dy = np.subtract.outer(y, y)
    dy *= dy
    d += dy
    np.sqrt(d, out=d)
    d /= unit_m
    np.ceil(d, out=d)
    return d.astype(np.int64)


def range_units(instance: Instance, unit_m: float = UNIT_M) -> int:
    """The safe trip range R in `unit_m`, rounded down."""
    return math.floor(instance.max_trip_distance_m / unit_m)
