"""`uav-route bench --suite fleet` (also `python -m benchmarks.fleet`): fleets at one base.

Seeded fleets (PROBLEM.md section 7): 2-8 UAVs (every other one with a 35 Wh battery instead of
43.8 Wh), 1-3 pads, n = 50-500 points of the benchmark sets, presets `limited` (charging time
matters) and `paper`. Methods, each at the same wall-clock budget:

- `auto`: `service.planning.fleet.plan_fleet` (trips from the learned planner in `auto`, LPT
  scheduling with pad contention, local search between UAVs to the deadline);
- `round-robin`: the naive split, one route from the same planner with the whole budget, its
  trips dealt out in turn (`round_robin_plan`);
- `ortools-fleet`: the peer, an OR-Tools routing model of the fleet problem
  (`benchmarks.peers.ortools_fleet`: the UAVs as vehicles, base copies as recharge stops with an
  energy dimension per trip, a conservative recharge-time estimate, makespan as the time
  dimension's global span) at the same budgets and at 10 s (`--peer-ms`). It has no pads: it
  is solved once per (preset, set, n, UAVs, budget) and its routes are evaluated for every pad
  count by `evaluate_fleet`, which adds the pad waits; the makespan reported is the
  evaluator's. A peer answer that is missing or fails the evaluator is a failure in the table.

Every answer is re-checked by `service.core.fleet.evaluate_fleet`. Wall times are measured
around each call (the peer's includes building its model; OR-Tools may overrun).

Writes raw.csv and results.md into --out. `--quick`: n = 50 and 200, 2 and 8 UAVs, the peer at
the two budgets only (no 10 s runs), about 5 minutes.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

from benchmarks.instances import PRESETS, points_and_base
from benchmarks.peers.ortools_fleet import run_fleet_ortools
from service.core.evaluate import InfeasibleRouteError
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
PEER_MS = [200, 1000, 10000]  # the peer at auto's budgets and with 10 s
PEER = "ortools-fleet"
QUICK = {"sizes": [50, 200], "uav_counts": [2, 8], "peer_ms": [200, 1000]}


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
        from service.api.planning import freeze_loaded_objects, resolve_model_dir
        from service.planning.learned import LearnedPlanner

        planner = LearnedPlanner.load(resolve_model_dir(Path(model_dir)), 1)
        planner.warm_up()
        freeze_loaded_objects()  # as the server does: no full collection walks the model mid-plan
        return planner, planner.model.name
    except Exception as err:  # no model: the classical planner makes the trips
        print(
            f"bench fleet: learned planner unavailable ({type(err).__name__}: {err}); classical",
            file=sys.stderr,
        )
        planner = ClassicalPlanner(reason=None)
        planner.warm_up()
        return planner, "classical"


def peer_row(fleet: FleetInstance, run, wall_ms: float) -> dict:
    """The peer's figures by the fleet evaluator; a missing or rejected answer is a failure."""
    row = {"wall_ms": round(wall_ms, 1), "strategy": PEER, "status": "ok"}
    if run.routes is None:
        return {**row, "status": "failed: no solution in time"}
    try:
        ev = evaluate_fleet(fleet, run.routes)
    except InfeasibleRouteError as err:
        return {**row, "status": f"failed: {'; '.join(err.problems)[:200]}"}
    return {
        **row,
        "makespan_s": round(ev.makespan_s, 3),
        "total_time_s": round(ev.total_time_s, 3),
        "wait_s": round(sum(u.total_wait_s for u in ev.uavs), 3),
        "trips": sum(len(u.evaluation.trips) for u in ev.uavs),
        "strategy": f"{PEER}{'+ordered' if run.ordered else ''}",
        "model_makespan_s": "" if run.model_makespan_s is None else round(run.model_makespan_s, 3),
    }


def run_fleet(
    out: Path,
    sizes=SIZES,
    uav_counts=UAV_COUNTS,
    pads_list=PADS,
    sets=SETS,
    budgets=BUDGETS_MS,
    presets=("limited", "paper"),
    model_dir: str = "checkpoints",
    peer_ms=PEER_MS,
) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    planner, planner_name = load_planner(model_dir)
    options = PlanOptions()
    rows = []
    for preset in presets:
        for set_name in sets:
            for n in sizes:
                for n_uavs in uav_counts:
                    # the peer has no pads: one solve per budget, evaluated below for every pad count
                    peer_runs = {}
                    for limit_ms in peer_ms:
                        t0 = time.perf_counter()
                        run = run_fleet_ortools(fleet_instance(set_name, n, n_uavs, 1, preset), limit_ms)
                        peer_runs[limit_ms] = (run, (time.perf_counter() - t0) * 1000.0)
                    for pads in pads_list:
                        fleet = fleet_instance(set_name, n, n_uavs, pads, preset)
                        cell = {"preset": preset, "set": set_name, "n": n, "uavs": n_uavs, "pads": pads}
                        for budget_ms in budgets:
                            for method, fn in (("auto", plan_fleet), ("round-robin", round_robin_plan)):
                                t0 = time.perf_counter()
                                plan = fn(fleet, planner, options, Budget.start(budget_ms))
                                wall_ms = (time.perf_counter() - t0) * 1000.0
                                ev = evaluate_fleet(fleet, plan.routes)
                                rows.append(
                                    {
                                        **cell,
                                        "budget_ms": budget_ms,
                                        "method": method,
                                        "makespan_s": round(ev.makespan_s, 3),
                                        "total_time_s": round(ev.total_time_s, 3),
                                        "wait_s": round(sum(u.total_wait_s for u in ev.uavs), 3),
                                        "trips": sum(len(u.evaluation.trips) for u in ev.uavs),
                                        "wall_ms": round(wall_ms, 1),
                                        "strategy": plan.strategy,
                                        "status": "ok",
                                    }
                                )
                            a, r = rows[-2], rows[-1]
                            print(
                                f"{preset} {set_name} n={n} U={n_uavs} pads={pads} {budget_ms} ms: auto "
                                f"{a['makespan_s']:.0f} s ({a['wall_ms']:.0f} ms), round-robin {r['makespan_s']:.0f} s",
                                flush=True,
                            )
                        for limit_ms, (run, wall_ms) in peer_runs.items():
                            row = {
                                **cell,
                                "budget_ms": limit_ms,
                                "method": PEER,
                                **peer_row(fleet, run, wall_ms),
                            }
                            rows.append(row)
                            print(
                                f"{preset} {set_name} n={n} U={n_uavs} pads={pads} {limit_ms} ms: {PEER} "
                                f"{row.get('makespan_s', float('nan')):.0f} s ({row['wall_ms']:.0f} ms, "
                                f"model {row.get('model_makespan_s') or float('nan'):.0f} s) {row['status']}",
                                flush=True,
                            )
    fields = list(dict.fromkeys(k for row in rows for k in row))
    with (out / "raw.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    (out / "results.md").write_text(summary_markdown(rows, planner_name))
    return rows


def _ok(row: dict | None) -> bool:
    return row is not None and row.get("status", "ok") == "ok" and row.get("makespan_s") not in (None, "")


def _ms(row: dict | None) -> str:
    if row is None:
        return "-"
    return f"{float(row['makespan_s']):.0f}" if _ok(row) else "failed"


def peer_comparison(cells: list[dict], budget: int, peer_budget: int) -> dict:
    """auto at `budget` against the peer at `peer_budget` over `cells` (method, budget) -> row: how
    many cells, where the peer failed, where auto is better (a failed peer counts for auto), and
    the auto / peer makespan ratios where the peer answered."""
    pairs = [(c.get(("auto", budget)), c.get((PEER, peer_budget))) for c in cells]
    pairs = [(a, p) for a, p in pairs if a is not None and p is not None]
    failed = sum(not _ok(p) for _, p in pairs)
    ratios = [float(a["makespan_s"]) / float(p["makespan_s"]) for a, p in pairs if _ok(p)]
    better = failed + sum(r < 1.0 - 1e-9 for r in ratios)
    walls = [float(p["wall_ms"]) for _, p in pairs]
    return {"cells": len(pairs), "failed": failed, "better": better, "ratios": ratios, "walls": walls}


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
    pairs = {k: m for k, m in pairs.items() if "auto" in m}  # the peer's extra budgets are read below
    by_cell: dict[tuple, dict] = {}
    for row in rows:
        key = (row["preset"], row["set"], int(row["n"]), int(row["uavs"]), int(row["pads"]))
        by_cell.setdefault(key, {})[(row["method"], int(row["budget_ms"]))] = row
    budgets = sorted({k[5] for k in pairs})
    peer_budgets = sorted({b for c in by_cell.values() for (m, b) in c if m == PEER})
    long_ms = max((b for b in peer_budgets if b not in budgets), default=None)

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
        for budget in budgets:
            cells = [m for k, m in pairs.items() if k[0] == preset and k[5] == budget]
            ratios = [ratio(m) for m in cells]
            walls = [float(m["auto"]["wall_ms"]) for m in cells]
            better = sum(r < 1.0 - 1e-9 for r in ratios)
            lines.append(
                f"| {preset} | {budget} | {len(cells)} | {statistics.mean(ratios):.3f} | {min(ratios):.3f} | "
                f"{max(ratios):.3f} | {better}/{len(cells)} | {max(walls):.0f} |"
            )
    if peer_budgets:
        lines += _peer_lines(by_cell, budgets, peer_budgets, long_ms)
    lines += [
        "",
        "**Per cell**",
        "",
        "| preset | set | n | UAVs | pads | budget ms | auto | round-robin | ratio | auto wall ms |"
        + (" peer | auto / peer | peer wall ms |" if peer_budgets else "")
        + (f" peer {long_ms / 1000:g} s |" if long_ms else ""),
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
        + ("---:|---:|---:|" if peer_budgets else "")
        + ("---:|" if long_ms else ""),
    ]
    for key, m in sorted(pairs.items()):
        line = (
            f"| {' | '.join(str(k) for k in key)} | {float(m['auto']['makespan_s']):.0f} | "
            f"{float(m['round-robin']['makespan_s']):.0f} | {ratio(m):.3f} | {float(m['auto']['wall_ms']):.0f} |"
        )
        if peer_budgets:
            peer = m.get(PEER)
            share = f"{float(m['auto']['makespan_s']) / float(peer['makespan_s']):.3f}" if _ok(peer) else "-"
            wall = f"{float(peer['wall_ms']):.0f}" if peer is not None else "-"
            line += f" {_ms(peer)} | {share} | {wall} |"
        if long_ms:
            line += f" {_ms(by_cell[key[:5]].get((PEER, long_ms)))} |"
        lines.append(line)
    return "\n".join(lines) + "\n"


def _peer_lines(by_cell: dict, budgets: list[int], peer_budgets: list[int], long_ms: int | None) -> list[str]:
    """The auto-against-peer summary: the headline line and one row per (preset, budget)."""
    same = [peer_comparison(list(by_cell.values()), b, b) for b in budgets if b in peer_budgets]
    cells = sum(c["cells"] for c in same)
    ratios = [r for c in same for r in c["ratios"]]
    failed = sum(c["failed"] for c in same)
    lines = [
        "",
        f"**auto against the OR-Tools fleet peer** (`{PEER}`, benchmarks/peers/ortools_fleet.py: no pads in "
        "its model, one solve per (preset, set, n, UAVs, budget) evaluated for each pad count by "
        "`evaluate_fleet`; its wall time includes building the model). `auto / peer` = auto's "
        "makespan over the peer's (lower is better); a failed peer answer counts as auto better and "
        "has no ratio.",
        "",
    ]
    if cells:
        lines.append(
            f"- auto vs peer at the same budget: better in {sum(c['better'] for c in same)}/{cells} cells, "
            f"mean ratio {statistics.mean(ratios) if ratios else float('nan'):.3f}"
            f" (peer failed in {failed})"
        )
    if long_ms:
        for b in budgets:
            c = peer_comparison(list(by_cell.values()), b, long_ms)
            if c["cells"]:
                lines.append(
                    f"- auto at {b} ms vs peer at {long_ms / 1000:g} s: better in {c['better']}/{c['cells']} "
                    f"cells, mean ratio {statistics.mean(c['ratios']) if c['ratios'] else float('nan'):.3f} "
                    f"(peer failed in {c['failed']})"
                )
    lines += [
        "",
        "| preset | auto ms | peer ms | cells | peer failed | auto better in | mean auto / peer | best | worst "
        "| peer wall ms mean | peer wall ms max |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for preset in sorted({k[0] for k in by_cell}):
        cells_p = [c for k, c in by_cell.items() if k[0] == preset]
        for b in budgets:
            for pb in [x for x in (b, long_ms) if x in peer_budgets]:
                c = peer_comparison(cells_p, b, pb)
                if not c["cells"]:
                    continue
                r = c["ratios"]
                stats = f"{statistics.mean(r):.3f} | {min(r):.3f} | {max(r):.3f}" if r else "- | - | -"
                lines.append(
                    f"| {preset} | {b} | {pb} | {c['cells']} | {c['failed']} | {c['better']}/{c['cells']} | "
                    f"{stats} | {statistics.mean(c['walls']):.0f} | {max(c['walls']):.0f} |"
                )
    return lines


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
        "--peer-ms",
        default=",".join(map(str, PEER_MS)),
        help=f"the {PEER} peer's budgets, ms (empty: no peer)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="reduced grid: n = 50, 200; 2 and 8 UAVs; the peer at 200 and 1000 ms only",
    )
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
    sizes, uav_counts, peer_ms = ints(args.sizes), ints(args.uavs), ints(args.peer_ms)
    if args.quick:
        sizes, uav_counts, peer_ms = QUICK["sizes"], QUICK["uav_counts"], QUICK["peer_ms"]
    run_fleet(
        Path(args.out),
        sizes,
        uav_counts,
        ints(args.pads),
        args.sets.split(","),
        ints(args.budgets),
        tuple(args.presets.split(",")),
        args.model_dir,
        peer_ms,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
