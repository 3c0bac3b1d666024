"""How many of a near-optimal solution's edges each candidate list covers (issue 29, item 3).

    python -m benchmarks.candidate_recall --out benchmarks/results/policy_candidates

Draws instances as `uav-route label` does (`model_export.label.draw_instance`, master seed
`--seed`), solves each with PyVRP at `--limit-factor` times the label limit (kept in
`--out`/solutions.npz, so a rerun only recomputes the lists), and compares three lists of
width k for every task point: its k nearest task points (`distance`, what the solvers use),
the k the shipped policy ranks highest one step ahead of it (`policy`), and the policy's
ceil(k/2) best filled up with the nearest (`merged`). The policy's ranking for point i is its
decoder's log-prob standing at i with the range left after the straight flight from the
base, every other task point unvisited (the decoding mask rules).

An edge is a pair of task points consecutive in a trip; a list covers (a, b) when b is in a's
list or a in b's. Prints and writes `recall.md`: the miss rate (edges not covered, %) per
size, list and k, pooled over the size's instances.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from model_export.label import DEFAULT_SIZES, draw_instance, limit_ms, parse_sizes, solve_label
from service.core.trips import route_to_trips
from service.inference.onnx_policy import OnnxPolicy
from service.inference.problems import RoutingBatch
from service.solvers.neighbours import point_neighbours

LISTS = ("distance", "policy", "merged")


def policy_ranking(policy: OnnxPolicy, instance) -> np.ndarray:
    """(n, n - 1) task-point indices (0-based) for each task point, highest log-prob first.

    Points the policy may not move to from there (out of range) rank last, nearest first."""
    batch = RoutingBatch.whole(instance)
    cache = policy.encode(batch.policy_coords(), batch.range_norm)
    n = instance.n_points
    distance = batch.distance_m[0]
    home = distance[0]
    reach = distance + home[None, :]  # reach[i, j]: d(i, j) + d(j, 0) (no hovers here)
    points = np.arange(1, n + 1)
    remaining_m = batch.max_trip_m - home[points]
    mask = reach[points] <= remaining_m[:, None]
    mask[:, 0] = True
    mask[np.arange(n), points] = False
    log_probs = policy.step(
        cache,
        points[None, :],
        (remaining_m / batch.scale_m[0])[None, :],
        mask[None],
    )[0][:, 1:].astype(np.float64)
    # out-of-range points after every reachable one, nearest first; never the point itself
    score = np.where(np.isfinite(log_probs), log_probs, -1e9 - distance[points][:, 1:] * 1e-6)
    score[np.arange(n), np.arange(n)] = -np.inf
    return np.argsort(-score, axis=1, kind="stable")[:, : n - 1]


def merged_lists(policy_rank: np.ndarray, nearest: np.ndarray, k: int) -> list[list[int]]:
    """The policy's ceil(k/2) best, then the nearest not yet listed, up to k."""
    out = []
    head = math.ceil(k / 2)
    for ranked, near in zip(policy_rank.tolist(), nearest.tolist()):
        chosen = ranked[:head]
        seen = set(chosen)
        for j in near:
            if len(chosen) == k:
                break
            if j not in seen:
                chosen.append(j)
                seen.add(j)
        out.append(chosen)
    return out


def edges(trips) -> list[tuple[int, int]]:
    """Consecutive task-point pairs of each trip, 0-based task-point indices."""
    return [(a - 1, b - 1) for trip in trips for a, b in zip(trip, trip[1:])]


def covered(lists: list[list[int]], pairs) -> int:
    sets = [set(row) for row in lists]
    return sum(1 for a, b in pairs if b in sets[a] or a in sets[b])


def solutions(out: Path, seed: int, sizes: list[int], per_size: int, factor: float) -> dict:
    """{(n, i): (instance, trips)}; PyVRP's routes cached in out/solutions.npz."""
    path = out / "solutions.npz"
    cached = dict(np.load(path, allow_pickle=False)) if path.exists() else {}
    bands = parse_sizes(DEFAULT_SIZES)
    found = {}
    for n in sizes:
        for i in range(per_size):
            drawn = draw_instance(seed, n, i, bands, n=n)
            instance, _ = drawn.instance()
            key = f"n{n}_{i}"
            if key not in cached:
                began = time.perf_counter()
                route, _, used = solve_label(instance, factor * limit_ms(n), drawn.solver_seed)
                cached[key] = np.asarray(route, dtype=np.int32)
                np.savez_compressed(path, **cached)
                print(f"solved {key} at {used:.0f} ms in {time.perf_counter() - began:.1f} s", flush=True)
            found[(n, i)] = (instance, drawn.range_norm, route_to_trips(cached[key].tolist()))
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/policy_candidates"))
    parser.add_argument("--model", type=Path, default=Path("checkpoints/policy"))
    parser.add_argument("--seed", type=int, default=2027)
    parser.add_argument("--sizes", default="50,100,200")
    parser.add_argument("--per-size", type=int, default=24)
    parser.add_argument("--limit-factor", type=float, default=2.0)
    parser.add_argument("--widths", default="5,10,20")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = [int(s) for s in args.sizes.split(",")]
    widths = [int(k) for k in args.widths.split(",")]
    policy = OnnxPolicy.load(args.model)
    found = solutions(args.out, args.seed, sizes, args.per_size, args.limit_factor)

    misses = {}  # (n, list, k) -> [missed, total]
    for (n, _), (instance, _, trips) in found.items():
        pairs = edges(trips)
        ranking = policy_ranking(policy, instance)
        for k in widths:
            nearest = point_neighbours(instance, k)
            lists = {
                "distance": nearest.tolist(),
                "policy": ranking[:, :k].tolist(),
                "merged": merged_lists(ranking, nearest, k),
            }
            for name in LISTS:
                cell = misses.setdefault((n, name, k), [0, 0])
                cell[0] += len(pairs) - covered(lists[name], pairs)
                cell[1] += len(pairs)

    head = ["n", "instances", "edges", *[f"{name} k={k}" for k in widths for name in LISTS]]
    lines = [
        f"Miss rate (% of the solutions' point-to-point edges no list end covers); master seed "
        f"{args.seed}, PyVRP at {args.limit_factor:g} x the label limit, policy "
        f"{policy.version} ({policy.sha256[:12]}).",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for n in sizes:
        total = misses[(n, "distance", widths[0])][1]
        count = sum(1 for key in found if key[0] == n)
        cells = [
            f"{100.0 * misses[(n, name, k)][0] / max(1, misses[(n, name, k)][1]):.2f}"
            for k in widths
            for name in LISTS
        ]
        lines.append("| " + " | ".join([str(n), str(count), str(total), *cells]) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    (args.out / "recall.md").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
