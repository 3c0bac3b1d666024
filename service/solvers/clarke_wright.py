"""Clarke-Wright savings with the trip-length constraint: the fast classical fallback.

Savings s_ij = d(0,i) + d(0,j) - d(i,j), merged in decreasing order while the joined
trip stays within the safe range R. Above `all_pairs_up_to` points only each point's
`neighbours` nearest points are candidates, which keeps n = 1000 in tens of ms.
"""

from __future__ import annotations

import numpy as np

from service.core.instance import Instance
from service.core.trips import order_trips, trips_to_route


def _candidate_pairs(coords: np.ndarray, neighbours: int, all_pairs_up_to: int):
    n = len(coords) - 1
    pts = coords[1:]
    if n <= all_pairs_up_to:
        i, j = np.triu_indices(n, k=1)
    else:
        k = min(neighbours, n - 1)
        diff = pts[:, None, :] - pts[None, :, :]
        dist2 = np.einsum("ijk,ijk->ij", diff, diff)
        np.fill_diagonal(dist2, np.inf)
        nearest = np.argpartition(dist2, k - 1, axis=1)[:, :k]
        i = np.repeat(np.arange(n), k)
        j = nearest.ravel()
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        pairs = np.unique(lo * n + hi)
        i, j = pairs // n, pairs % n
    return i + 1, j + 1


def clarke_wright_trips(
    instance: Instance, neighbours: int = 40, all_pairs_up_to: int = 300
) -> list[list[int]]:
    """Trips (unordered) from the savings algorithm; every trip within the range."""
    coords = instance.coords_m
    n = instance.n_points
    d0 = instance.depot_distance_m
    i_idx, j_idx = _candidate_pairs(coords, neighbours, all_pairs_up_to)
    dij = np.hypot(*(coords[i_idx] - coords[j_idx]).T)
    savings = d0[i_idx] + d0[j_idx] - dij
    order = np.argsort(-savings, kind="stable")
    order = order[savings[order] > 0]

    limit_m = instance.max_trip_distance_m
    routes: dict[int, list[int]] = {p: [p] for p in range(1, n + 1)}
    length_m = {p: 2.0 * d0[p] for p in range(1, n + 1)}
    route_of = np.arange(n + 1)
    for i, j, s in zip(i_idx[order].tolist(), j_idx[order].tolist(), savings[order].tolist()):
        ri, rj = route_of[i], route_of[j]
        if ri == rj:
            continue
        a, b = routes[ri], routes[rj]
        if (a[0] != i and a[-1] != i) or (b[0] != j and b[-1] != j):
            continue
        merged_m = length_m[ri] + length_m[rj] - s
        if merged_m > limit_m:
            continue
        if a[-1] != i:
            a.reverse()
        if b[0] != j:
            b.reverse()
        if len(a) < len(b):
            keep, drop = rj, ri
            routes[rj] = a + b
            route_of[a] = rj
        else:
            keep, drop = ri, rj
            a.extend(b)
            route_of[b] = ri
        length_m[keep] = merged_m
        del routes[drop], length_m[drop]
    return list(routes.values())


def solve_clarke_wright(instance: Instance, **kwargs) -> list[int]:
    """A feasible route in API index convention, trips ordered for mission time."""
    return trips_to_route(order_trips(instance, clarke_wright_trips(instance, **kwargs)))
