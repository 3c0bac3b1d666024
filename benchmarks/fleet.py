"""`uav-route bench --suite fleet` (also `python -m benchmarks.fleet`): fleets at one base.

Seeded fleets (PROBLEM.md section 7): 2-8 UAVs (every other one with a 35 Wh battery instead of
43.8 Wh), 1-3 pads, n = 50-500 points of the benchmark sets, presets `limited` (charging time
matters) and `paper`. Methods, each at the same wall-clock budget:

- `auto`: `service.planning.fleet.plan_fleet` (trips from the learned planner in `auto`, LPT
  scheduling with pad contention, local search between UAVs to the deadline);
- `round-robin`: the naive split, one route from the same planner with the whole budget, its
  trips dealt out in turn (`round_robin_plan`).

Every answer is re-checked by `service.core.fleet.evaluate_fleet`. No PyVRP or OR-Tools fleet
peer yet: PyVRP's `max_distance` bounds a whole route, not each trip between reloads, and the
pads (a shared resource over time) have no counterpart in either model.

Writes raw.csv and results.md into --out.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

from benchmarks.instances import PRESETS, points_and_base
from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet
from service.core.uav import UavParams
from service.planning import ClassicalPlanner, PlanOptions
from service.planning.fleet import plan_fleet, round_robin_plan
from service.timing import Budget

SIZES = [50, 200, 500]
UAV_COUNTS = [2, 4, 8]
PADS = [1, 3]
SETS = ["uniform-centre", "clustered"]
BUDGETS_MS = [200, 1000]


def fleet_instance(
    set_name: str, n: int, n_uavs: int, pads: int, preset: str, index: int = 0
) -> FleetInstance:
    base, points = points_and_base(set_name, n, index)
    uavs = [FleetUav(f"u{i}", UavParams(battery_wh=43.8 if i % 2 == 0 else 35.0)) for i in range(n_uavs)]
    return FleetInstance.build(
        base, points, uavs, charger=PRESETS[preset], pads=pads, max_points=max(1000, n)
    )


def load_planner(model_dir: str):
    try:
        from service.api.planning import resolve_model_dir
        from service.planning.learned import LearnedPlanner

        planner = LearnedPlanner.load(resolve_model_dir(Path(model_dir)), 1)
        planner.warm_up()
        return planner, planner.model.name
    except Exception as err:  # no model: the classical planner makes the trips
        print(
            f"bench fleet: learned planner unavailable ({type(err).__name__}: {err}); classical",
            file=sys.stderr,
        )
        planner = ClassicalPlanner(reason=None)
        planner.warm_up()
        return planner, "classical"


def run_fleet(
    out: Path,
    sizes=SIZES,
    uav_counts=UAV_COUNTS,
    pads_list=PADS,
    sets=SETS,
    budgets=BUDGETS_MS,
    presets=("limited", "paper"),
    model_dir: str = "checkpoints",
) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    planner, planner_name = load_planner(model_dir)
    options = PlanOptions()
    rows = []
    for preset in presets:
        for set_name in sets:
            for n in sizes:
                for n_uavs in uav_counts:
                    for pads in pads_list:
                        fleet = fleet_instance(set_name, n, n_uavs, pads, preset)
                        for budget_ms in budgets:
                            for method, fn in (("auto", plan_fleet), ("round-robin", round_robin_plan)):
                                t0 = time.perf_counter()
                                plan = fn(fleet, planner, options, Budget.start(budget_ms))
                                wall_ms = (time.perf_counter() - t0) * 1000.0
                                ev = evaluate_fleet(fleet, plan.routes)
                                rows.append(
                                    {
                                        "preset": preset,
                                        "set": set_name,
                                        "n": n,
                                        "uavs": n_uavs,
                                        "pads": pads,
                                        "budget_ms": budget_ms,
                                        "method": method,
                                        "makespan_s": round(ev.makespan_s, 3),
                                        "total_time_s": round(ev.total_time_s, 3),
                                        "wait_s": round(sum(u.total_wait_s for u in ev.uavs), 3),
                                        "trips": sum(len(u.evaluation.trips) for u in ev.uavs),
                                        "wall_ms": round(wall_ms, 1),
                                        "strategy": plan.strategy,
                                    }
                                )
                            a, r = rows[-2], rows[-1]
                            print(
                                f"{preset} {set_name} n={n} U={n_uavs} pads={pads} {budget_ms} ms: auto "
                                f"{a['makespan_s']:.0f} s ({a['wall_ms']:.0f} ms), round-robin {r['makespan_s']:.0f} s",
                                flush=True,
                            )
    with (out / "raw.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "results.md").write_text(summary_markdown(rows, planner_name))
    return rows


def summary_markdown(rows: list[dict], planner_name: str) -> str:
    pairs: dict[tuple, dict] = {}
    for row in rows:
        key = (
            row["preset"],
            row["set"],
            int(row["n"]),
            int(row["uavs"]),
            int(row["pads"]),
            int(row["budget_ms"]),
        )
        pairs.setdefault(key, {})[row["method"]] = row

    def ratio(m) -> float:
        return float(m["auto"]["makespan_s"]) / float(m["round-robin"]["makespan_s"])

    lines = [
        "# Fleet benchmark (one base, pads; PROBLEM.md section 7)",
        "",
        f"- trips from: {planner_name}; one seeded instance per (preset, set, n, UAVs, pads)",
        "- makespan in s; `ratio` = auto / round-robin makespan (lower is better, mean of ratios); "
        "wall = auto's wall time around `plan_fleet`, ms",
        "",
        "| preset | budget ms | cells | mean ratio | best ratio | worst ratio | auto better in | max auto wall ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for preset in sorted({k[0] for k in pairs}):
        for budget in sorted({k[5] for k in pairs}):
            cells = [m for k, m in pairs.items() if k[0] == preset and k[5] == budget]
            ratios = [ratio(m) for m in cells]
            walls = [float(m["auto"]["wall_ms"]) for m in cells]
            better = sum(r < 1.0 - 1e-9 for r in ratios)
            lines.append(
                f"| {preset} | {budget} | {len(cells)} | {statistics.mean(ratios):.3f} | {min(ratios):.3f} | "
                f"{max(ratios):.3f} | {better}/{len(cells)} | {max(walls):.0f} |"
            )
    lines += [
        "",
        "**Per cell**",
        "",
        "| preset | set | n | UAVs | pads | budget ms | auto | round-robin | ratio | auto wall ms |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, m in sorted(pairs.items()):
        lines.append(
            f"| {' | '.join(str(k) for k in key)} | {float(m['auto']['makespan_s']):.0f} | "
            f"{float(m['round-robin']['makespan_s']):.0f} | {ratio(m):.3f} | {float(m['auto']['wall_ms']):.0f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="bench-results/fleet")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)))
    parser.add_argument("--uavs", default=",".join(map(str, UAV_COUNTS)))
    parser.add_argument("--pads", default=",".join(map(str, PADS)))
    parser.add_argument("--budgets", default=",".join(map(str, BUDGETS_MS)))
    parser.add_argument("--presets", default="limited,paper")
    parser.add_argument("--sets", default=",".join(SETS))
    parser.add_argument("--model-dir", default="checkpoints")
    parser.add_argument("--planner-name", default="uav-route-attention")
    parser.add_argument(
        "--summarise", action="store_true", help="only rewrite results.md from --out's raw.csv"
    )
    args = parser.parse_args(argv)
    if args.summarise:
        out = Path(args.out)
        with (out / "raw.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        (out / "results.md").write_text(summary_markdown(rows, args.planner_name))
        return 0
    ints = lambda text: [int(x) for x in text.split(",") if x]  # noqa: E731
    run_fleet(
        Path(args.out),
        ints(args.sizes),
        ints(args.uavs),
        ints(args.pads),
        args.sets.split(","),
        ints(args.budgets),
        tuple(args.presets.split(",")),
        args.model_dir,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
