"""Exact k-nearest neighbours of 2-D points without the dense n x n matrix.

Points are bucketed into a square grid of about k/2 points per cell. Every point
takes the points of its own and the 8 surrounding cells as candidates (one padded
array, one vectorised partition). Where the k-th candidate is not provably closer
than everything outside that 3 x 3 block, the point's row is recomputed against all
points, so the answer is exact. Small or very clustered inputs use the dense matrix.

`point_neighbours` keeps one instance's lists, so that the solvers of one plan
(Clarke-Wright, our local search, PyVRP's granular neighbourhood) compute them once:
at n = 1000 one computation is 10-20 ms on a 2 GHz core, twice that when clustered.
"""

from __future__ import annotations

import math
import threading
import weakref

import numpy as np

DENSE_UP_TO = 300
SHARED_K = 50  # the widest list a solver here asks for (PyVRP's granular neighbourhood)

_shared: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_shared_lock = threading.Lock()


def point_neighbours(instance, k: int) -> np.ndarray:
    """Each task point's k nearest other task points of `instance` (rows and values 0-based
    over the task points, nearest first), as `nearest_neighbours(instance.coords_m[1:], k)`.

    Computed once per instance object, SHARED_K wide (or k, when wider), and sliced; the
    instance is immutable, so the lists stay valid for as long as it lives.
    """
    with _shared_lock:
        near = _shared.get(instance)
    points = instance.coords_m[1:]
    if near is None or (near.shape[1] < k and near.shape[1] < len(points) - 1):
        near = nearest_neighbours(points, max(k, SHARED_K))
        near.flags.writeable = False
        with _shared_lock:
            _shared[instance] = near
    return near[:, :k]


def nearest_neighbours(points_xy: np.ndarray, k: int) -> np.ndarray:
    """Indices (m, min(k, m-1)) of each point's nearest other points, nearest first."""
    pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    m = len(pts)
    k = min(k, m - 1)
    if k <= 0:
        return np.zeros((m, 0), dtype=np.int64)
    if m > DENSE_UP_TO:
        grid = _grid(pts, k)
        if grid is not None:
            return grid
    return _dense_rows(pts, np.arange(m), k)


def _dense_rows(pts: np.ndarray, rows: np.ndarray, k: int) -> np.ndarray:
    """k nearest other points of pts[rows], against all points."""
    x, y = pts[:, 0], pts[:, 1]
    d2 = _sq_dist(x[rows], y[rows], x[None, :], y[None, :])
    d2[np.arange(len(rows)), rows] = np.inf
    return _k_smallest(d2, np.arange(len(pts)), k)[0]


def _sq_dist(qx: np.ndarray, qy: np.ndarray, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
    """Squared distances between queries (q,) and candidates (q or 1, c)."""
    d2 = cx - qx[:, None]
    d2 *= d2
    dy = cy - qy[:, None]
    dy *= dy
    d2 += dy
    return d2


def _k_smallest(d2: np.ndarray, labels: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Labels and values of the k smallest entries of each row of d2, nearest first.

    Rows of up to 2k entries are sorted whole, which is faster there than the partition
    path (a tenth of its time at 20 entries, 0.6 at 100, on a 2 GHz Xeon). For wider rows
    np.partition is several times faster than np.argpartition, so the k-th value is found
    first and the entries up to it are picked with a mask; rows with a tie at the k-th value
    fall back to argpartition (sorting them whole instead costs 5 ms more on a 400- or
    1024-point lattice, where every row ties). Ties are in column order except in that
    fallback.
    """
    q, c = d2.shape
    if c <= 2 * k:
        part = np.argsort(d2, axis=1, kind="stable")[:, :k]
        return _labelled(labels, part), np.take_along_axis(d2, part, axis=1)
    kth = np.partition(d2, k - 1, axis=1)[:, k - 1 : k]
    mask = d2 <= kth
    tied = mask.sum(axis=1) != k
    if tied.any():
        mask[tied] = False
        part = np.empty((q, k), dtype=np.int64)
        part[~tied] = (np.flatnonzero(mask) % c).reshape(-1, k)
        part[tied] = np.argpartition(d2[tied], k - 1, axis=1)[:, :k]
    else:
        part = (np.flatnonzero(mask) % c).reshape(q, k)
    values = np.take_along_axis(d2, part, axis=1)
    order = np.argsort(values, axis=1, kind="stable")
    part = np.take_along_axis(part, order, axis=1)
    return _labelled(labels, part), np.take_along_axis(values, order, axis=1)


def _labelled(labels: np.ndarray, part: np.ndarray) -> np.ndarray:
    """The labels of the chosen columns: one label per column, or one per entry."""
    return labels[part] if labels.ndim == 1 else np.take_along_axis(labels, part, axis=1)


def _grid(pts: np.ndarray, k: int) -> np.ndarray | None:
    m = len(pts)
    lo = pts.min(axis=0)
    span = float((pts.max(axis=0) - lo).max())
    if span <= 0.0:
        return None
    side = max(1, int(math.sqrt(m / max(4.0, 0.5 * k))))
    if side < 3:
        return None
    cell_m = span / side
    cxy = np.minimum(((pts - lo) / cell_m).astype(np.int64), side - 1)
    cell = cxy[:, 1] * side + cxy[:, 0]
    n_cells = side * side
    counts = np.bincount(cell, minlength=n_cells)
    width = int(counts.max())
    if 9 * width > m // 2:
        return None
    # members[c, :counts[c]] = the points of cell c, padded with m (a sentinel row at infinity)
    order = np.argsort(cell, kind="stable")
    start = np.r_[0, np.cumsum(counts)]
    rank = np.arange(m) - start[cell[order]]
    members = np.full((n_cells + 1, width), m, dtype=np.int64)
    members[cell[order], rank] = order
    # the 3 x 3 block of cells around each cell; off-grid neighbours map to the empty row n_cells
    gx, gy = np.meshgrid(np.arange(side), np.arange(side))
    off = np.array([-1, 0, 1])
    nx = gx.ravel()[:, None, None] + off[None, None, :]
    ny = gy.ravel()[:, None, None] + off[None, :, None]
    block = np.where((nx >= 0) & (nx < side) & (ny >= 0) & (ny < side), ny * side + nx, n_cells)
    cand_of_cell = np.sort(members[block.reshape(n_cells, 9)].reshape(n_cells, 9 * width), axis=1)
    block_counts = counts[np.minimum(block, n_cells - 1)] * (block < n_cells)
    cand_of_cell = cand_of_cell[:, : int(block_counts.reshape(n_cells, 9).sum(axis=1).max())]

    px = np.r_[pts[:, 0], np.inf]
    py = np.r_[pts[:, 1], np.inf]
    cand = cand_of_cell[cell]
    d2 = _sq_dist(px[:m], py[:m], px[cand], py[cand])
    d2[cand == np.arange(m)[:, None]] = np.inf
    near, near_d2 = _k_smallest(d2, cand, k)

    # exact unless a point outside the block could be closer than the k-th candidate
    kth = np.sqrt(near_d2[:, -1])
    inner = pts - lo - cxy * cell_m
    margin = np.column_stack(
        [
            np.where(cxy[:, 0] > 0, inner[:, 0], np.inf),
            np.where(cxy[:, 0] < side - 1, cell_m - inner[:, 0], np.inf),
            np.where(cxy[:, 1] > 0, inner[:, 1], np.inf),
            np.where(cxy[:, 1] < side - 1, cell_m - inner[:, 1], np.inf),
        ]
    ).min(axis=1)
    redo = np.flatnonzero(~(kth <= cell_m + margin))
    if len(redo):
        near[redo] = _dense_rows(pts, redo, k)
    return near
