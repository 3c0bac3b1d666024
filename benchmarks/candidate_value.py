"""Mission time after `auto`'s refinement with the policy's candidate lists or the nearest points.

    python -m benchmarks.candidate_value --out benchmarks/results/policy_candidates

The rule it answers: benchmarks/results/policy_candidates/rule_session27b.md. For instances
drawn as `uav-route label` draws them (master seed `--seed`), Clarke-Wright's trips are
refined by `refine(..., "auto")` to each deadline twice, from a fresh `Instance` each time:
with every solver's lists from `point_neighbours` (`distance`), and with the policy's ranking
(`benchmarks.candidate_recall.policy_ranking`, its time counted in the deadline) put in
their place (`policy`). Prints and writes `value.md`: per size and deadline the geometric
mean of the policy / distance mission-time ratios, with the count of instances better and
worse; `value_raw.csv` has every run.
"""

from __future__ import annotations

import argparse
import csv
import gc
import math
import time
from pathlib import Path

from benchmarks.candidate_recall import policy_ranking
from model_export.label import DEFAULT_SIZES, draw_instance, parse_sizes
from service.core.evaluate import evaluate_route
from service.core.trips import trips_mission_time_s, trips_to_route
from service.inference.onnx_policy import OnnxPolicy
from service.solvers import neighbours
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.refine import refine

ARMS = ("distance", "policy")


def run_arm(arm: str, drawn, start_trips, deadline_ms: float, policy: OnnxPolicy) -> tuple[float, float]:
    """(mission time s, wall ms) of one refinement from a fresh Instance."""
    instance, _ = drawn.instance()
    gc.collect()
    gc.freeze()
    began = time.perf_counter()
    if arm == "policy":
        ranking = policy_ranking(policy, instance)
        ranking.flags.writeable = False
        with neighbours._shared_lock:
            neighbours._shared[instance] = ranking
    trips = refine(instance, start_trips, began + deadline_ms / 1000.0, "auto")
    wall_ms = (time.perf_counter() - began) * 1000.0
    gc.unfreeze()
    evaluate_route(instance, trips_to_route(trips))  # raises for a broken route
    return trips_mission_time_s(instance, trips), wall_ms


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/policy_candidates"))
    parser.add_argument("--model", type=Path, default=Path("checkpoints/policy"))
    parser.add_argument("--seed", type=int, default=2028)
    parser.add_argument("--sizes", default="50,100,200")
    parser.add_argument("--per-size", type=int, default=16)
    parser.add_argument("--deadlines-ms", default="50,200")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = [int(s) for s in args.sizes.split(",")]
    deadlines = [float(d) for d in args.deadlines_ms.split(",")]
    policy = OnnxPolicy.load(args.model)
    bands = parse_sizes(DEFAULT_SIZES)

    warm = draw_instance(args.seed, 0, 0, bands, n=100)  # loads PyVRP and the sessions
    warm_trips = clarke_wright_trips(warm.instance()[0])
    for arm in ARMS:
        run_arm(arm, warm, warm_trips, 50.0, policy)

    rows = []
    for n in sizes:
        for i in range(args.per_size):
            drawn = draw_instance(args.seed, n, i, bands, n=n)
            start = clarke_wright_trips(drawn.instance()[0])
            for deadline_ms in deadlines:
                order = ARMS if (i + int(deadline_ms)) % 2 == 0 else ARMS[::-1]
                result = {arm: run_arm(arm, drawn, start, deadline_ms, policy) for arm in order}
                for arm in ARMS:
                    rows.append(
                        {
                            "n": n,
                            "index": i,
                            "range_norm": round(drawn.range_norm, 3),
                            "deadline_ms": deadline_ms,
                            "arm": arm,
                            "mission_time_s": result[arm][0],
                            "wall_ms": round(result[arm][1], 2),
                        }
                    )
                ratio = result["policy"][0] / result["distance"][0]
                print(f"n={n} #{i} {deadline_ms:.0f} ms: policy/distance {ratio:.4f}", flush=True)

    with open(args.out / "value_raw.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    lines = [
        f"policy / distance mission time after `refine(..., 'auto')`, geometric mean; master seed "
        f"{args.seed}, policy {policy.version} ({policy.sha256[:12]}).",
        "",
        "| n | deadline ms | instances | ratio | better / worse | wall ms max (distance / policy) |",
        "|---|---|---|---|---|---|",
    ]
    for n in sizes:
        for deadline_ms in deadlines:
            cell = [r for r in rows if r["n"] == n and r["deadline_ms"] == deadline_ms]
            by = {(r["index"], r["arm"]): r for r in cell}
            ratios = [
                by[(i, "policy")]["mission_time_s"] / by[(i, "distance")]["mission_time_s"]
                for i in range(args.per_size)
            ]
            geo = math.exp(sum(math.log(r) for r in ratios) / len(ratios))
            better = sum(r < 1 - 1e-9 for r in ratios)
            worse = sum(r > 1 + 1e-9 for r in ratios)
            walls = [max(r["wall_ms"] for r in cell if r["arm"] == arm) for arm in ARMS]
            lines.append(
                f"| {n} | {deadline_ms:.0f} | {len(ratios)} | {geo:.4f} | {better} / {worse} | "
                f"{walls[0]:.1f} / {walls[1]:.1f} |"
            )
    text = "\n".join(lines) + "\n"
    print(text)
    (args.out / "value.md").write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
