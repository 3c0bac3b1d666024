"""Clarke-Wright savings with the trip-length constraint: the fast classical fallback.

Savings s_ij = d(0,i) + d(0,j) - d(i,j), merged in decreasing order while the joined
trip stays within the safe range R (task hovers count as their energy's distance,
`Instance.hover_m`; they do not change the savings). Above `all_pairs_up_to` points only each point's
`neighbours` nearest points are candidates (grid k-NN, no dense matrix), and a point
that has become interior to a trip is skipped at once, which keeps n = 1000 near 20 ms
(n = 200: 3 ms instead of 6 ms with all pairs, 0.1 % longer on average).

Most pairs reach the merge loop after one of their points has become interior (at
n = 200 about 270 of 4 700 are still open when their turn comes), so the loop takes the
pairs in blocks and drops those with an interior point in one vectorised pass first; the
merges made are the same as one pair at a time (interior never reverts).
"""

from __future__ import annotations

import numpy as np

from service.core.instance import Instance
from service.core.trips import order_trips, trips_to_route
from service.solvers.neighbours import point_neighbours

MERGE_BLOCK = 256  # savings pairs filtered per vectorised pass of the merge loop


def _candidate_pairs(instance: Instance, neighbours: int, all_pairs_up_to: int):
    """Candidate pairs (i < j, 1-based): all pairs for small n, else k-nearest-neighbour pairs."""
    n = instance.n_points
    if n <= all_pairs_up_to:
        i, j = np.triu_indices(n, k=1)
    else:
        k = min(neighbours, n - 1)
        nearest = point_neighbours(instance, k)
        i = np.repeat(np.arange(n), k)
        j = nearest.ravel()
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        pairs = np.sort(lo * n + hi)
        pairs = pairs[np.r_[True, pairs[1:] != pairs[:-1]]]
        i, j = pairs // n, pairs % n
    return i + 1, j + 1


def clarke_wright_trips(
    instance: Instance, neighbours: int = 40, all_pairs_up_to: int = 120
) -> list[list[int]]:
    """Trips (unordered) from the savings algorithm; every trip within the range."""
    coords = instance.coords_m
    n = instance.n_points
    d0 = instance.depot_distance_m
    hover_m = instance.hover_m
    limit_m = instance.max_trip_distance_m
    i_idx, j_idx = _candidate_pairs(instance, neighbours, all_pairs_up_to)
    dij = np.hypot(coords[i_idx, 0] - coords[j_idx, 0], coords[i_idx, 1] - coords[j_idx, 1])
    savings = d0[i_idx] + d0[j_idx] - dij
    # a trip through the edge i-j is at least d0[i] + dij + d0[j] long: never mergeable beyond R
    shortest_m = d0[i_idx] + d0[j_idx] + dij + hover_m[i_idx] + hover_m[j_idx]
    useful = np.flatnonzero((savings > 0) & (shortest_m <= limit_m))
    order = useful[np.argsort(-savings[useful], kind="stable")]
    i_sorted, j_sorted, s_sorted = i_idx[order], j_idx[order], savings[order]

    routes: dict[int, list[int]] = {p: [p] for p in range(1, n + 1)}
    length_m = (2.0 * d0 + hover_m).tolist()  # flight plus task hovers as distance
    route_of = list(range(n + 1))
    interior = bytearray(n + 1)  # once inside a trip, a point can never be merged at again
    interior_now = np.frombuffer(interior, dtype=np.bool_)
    for start in range(0, len(order), MERGE_BLOCK):
        # a pair with an interior end stays unmergeable: drop those in one vectorised pass
        # from the block's start state, then merge the rest in order
        block = slice(start, start + MERGE_BLOCK)
        i_block, j_block, s_block = i_sorted[block], j_sorted[block], s_sorted[block]
        live = ~(interior_now[i_block] | interior_now[j_block])
        for i, j, s in zip(i_block[live].tolist(), j_block[live].tolist(), s_block[live].tolist()):
            if interior[i] or interior[j]:
                continue
            ri, rj = route_of[i], route_of[j]
            if ri == rj:
                continue
            merged_m = length_m[ri] + length_m[rj] - s
            if merged_m > limit_m:
                continue
            a, b = routes[ri], routes[rj]
            if len(a) > 1:
                interior[i] = 1
                if a[-1] != i:
                    a.reverse()
            if len(b) > 1:
                interior[j] = 1
                if b[0] != j:
                    b.reverse()
            if len(a) < len(b):
                keep, drop = rj, ri
                routes[rj] = a + b
                for p in a:
                    route_of[p] = rj
            else:
                keep, drop = ri, rj
                a.extend(b)
                for p in b:
                    route_of[p] = ri
            length_m[keep] = merged_m
            del routes[drop]
    return list(routes.values())


def solve_clarke_wright(instance: Instance, **kwargs) -> list[int]:
    """A feasible route in API index convention, trips ordered for mission time."""
    return trips_to_route(order_trips(instance, clarke_wright_trips(instance, **kwargs)))
