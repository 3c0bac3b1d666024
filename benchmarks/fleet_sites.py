"""`uav-route bench --suite fleet-sites`: fleets with several charging sites (PROBLEM.md section 8).

Seeded fleets of 2, 4 or 8 UAVs (every other one with a 35 Wh battery) on a 10 km square map
(R/s about 2.9 with the base at the centre), the base and 1 or 2 further sites at the map's
corners (0.1, 0.1) and (0.9, 0.9) of the side, one pad each; n = 50, 200, 500 of the benchmark
sets; presets `limited` and `paper`. Methods, each at the same wall-clock budget:

- `auto`: `service.planning.fleet.plan_fleet` with the sites;
- `base-only`: the same planner on the same fleet without the further sites (what a tool that
  knows one charging site would answer);
- `round-robin`: one plan's trips (per site) dealt out to the UAVs in turn (`round_robin_plan`).

Every answer is re-checked by `service.core.fleet.evaluate_fleet`. Writes raw.csv and results.md.
"""

from __future__ import annotations

import csv
import statistics
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from benchmarks.instances import PRESETS, points_and_base
from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet
from service.core.fleet_instance import ChargingSite
from service.core.uav import UavParams
from service.planning import PlanOptions
from service.planning.fleet import plan_fleet, round_robin_plan
from service.timing import Budget

SIDE_M = 10000.0
SIZES = (50, 200, 500)
UAV_COUNTS = (2, 4, 8)
SITE_COUNTS = (2, 3)  # the base and 1 or 2 further sites
SETS = ("uniform-centre", "clustered")
BUDGETS_MS = (200, 1000)
SITE_CORNERS = ((0.1, 0.1), (0.9, 0.9))
METHODS = ("auto", "base-only", "round-robin")


def site_fleet(
    set_name: str, n: int, n_uavs: int, n_sites: int, preset: str, index: int = 0
) -> FleetInstance:
    base, points = points_and_base(set_name, n, index, SIDE_M)
    uavs = [FleetUav(f"u{i}", UavParams(battery_wh=43.8 if i % 2 == 0 else 35.0)) for i in range(n_uavs)]
    sites = [
        ChargingSite(f"site-{k + 1}", np.array(corner) * SIDE_M, 1, PRESETS[preset])
        for k, corner in enumerate(SITE_CORNERS[: n_sites - 1])
    ]
    return FleetInstance.build(
        base, points, uavs, charger=PRESETS[preset], pads=1, max_points=max(1000, n), sites=sites
    )


def without_sites(fleet: FleetInstance) -> FleetInstance:
    return FleetInstance.build(
        fleet.coords_m[0], fleet.coords_m[1:], fleet.uavs, charger=fleet.charger, pads=fleet.pads,
        max_points=max(1000, fleet.n_points),
    )  # fmt: skip


def run_sites(
    out: Path, planner, sizes=SIZES, sets=SETS, budgets=BUDGETS_MS, presets=("limited", "paper"), log=print
) -> list[dict]:
    rows = []
    for preset in presets:
        for set_name in sets:
            for n in sizes:
                for n_uavs in UAV_COUNTS:
                    for n_sites in SITE_COUNTS:
                        fleet = site_fleet(set_name, n, n_uavs, n_sites, preset)
                        alone = without_sites(fleet)
                        for budget_ms in budgets:
                            for method in METHODS:
                                target = alone if method == "base-only" else fleet
                                fn = round_robin_plan if method == "round-robin" else plan_fleet
                                t0 = time.perf_counter()
                                plan = fn(target, planner, PlanOptions(), Budget.start(budget_ms))
                                wall_ms = (time.perf_counter() - t0) * 1000.0
                                ev = evaluate_fleet(target, plan.routes)
                                rows.append(
                                    dict(
                                        preset=preset, set=set_name, n=n, uavs=n_uavs, sites=n_sites,
                                        budget_ms=budget_ms, method=method, makespan_s=round(ev.makespan_s, 3),
                                        wall_ms=round(wall_ms, 2), strategy=plan.strategy,
                                    )
                                )  # fmt: skip
                        log(f"fleet-sites: {preset} {set_name} n={n} uavs={n_uavs} sites={n_sites}: done")
    out.mkdir(parents=True, exist_ok=True)
    with (out / "raw.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


def results_markdown(rows: list[dict], header: list[str]) -> str:
    cells: dict[tuple, dict[str, dict]] = defaultdict(dict)
    for row in rows:
        key = (row["preset"], row["set"], row["n"], row["uavs"], row["sites"], row["budget_ms"])
        cells[key][row["method"]] = row
    lines = [
        *header,
        "",
        "**Makespan with the sites against the same planner at the base only and against "
        "round-robin (ratios: lower is better, mean of ratios)**",
        "",
        "| preset | budget ms | sites | cells | auto / base-only | better in | auto / round-robin | better in | max auto wall ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for key, m in cells.items():
        groups[(key[0], key[5], key[4])].append(m)
    for (preset, budget_ms, sites), group in sorted(groups.items()):
        base = [float(m["auto"]["makespan_s"]) / float(m["base-only"]["makespan_s"]) for m in group]
        naive = [float(m["auto"]["makespan_s"]) / float(m["round-robin"]["makespan_s"]) for m in group]
        wall = max(float(m["auto"]["wall_ms"]) for m in group)
        lines.append(
            f"| {preset} | {budget_ms} | {sites} | {len(group)} | {statistics.fmean(base):.3f} | "
            f"{sum(r < 1 - 1e-9 for r in base)}/{len(group)} | {statistics.fmean(naive):.3f} | "
            f"{sum(r < 1 - 1e-9 for r in naive)}/{len(group)} | {wall:.0f} |"
        )
    lines += [
        "",
        "**Per cell** (makespan in s)",
        "",
        "| preset | set | n | UAVs | sites | budget ms | auto | base-only | round-robin | auto wall ms |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, m in sorted(cells.items()):
        lines.append(
            f"| {' | '.join(str(k) for k in key)} | {float(m['auto']['makespan_s']):.0f} | "
            f"{float(m['base-only']['makespan_s']):.0f} | {float(m['round-robin']['makespan_s']):.0f} | "
            f"{float(m['auto']['wall_ms']):.0f} |"
        )
    return "\n".join(lines) + "\n"


def run(args, out: Path, command: str, machine: str, versions: str) -> int:
    from benchmarks.fleet import load_planner

    planner, name = load_planner(args.model_dir)
    started = time.time()
    sizes = tuple(args.sizes) if args.sizes else SIZES
    budgets = tuple(int(b) for b in args.budgets) if args.budgets else BUDGETS_MS
    rows = run_sites(out, planner, sizes=sizes, budgets=budgets)
    header = [
        "# Fleet benchmark with several charging sites (PROBLEM.md section 8)",
        "",
        f"- command: `{command}`",
        f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, run time {time.time() - started:.0f} s",
        f"- machine: {machine}; versions: {versions}",
        f"- trips from: {name}; one seeded instance per (preset, set, n, UAVs, sites) on a "
        f"{SIDE_M / 1000:g} km map, the base at the centre, further sites at (0.1, 0.1) and (0.9, 0.9) "
        "of the side, one pad per site; every answer re-checked by evaluate_fleet",
    ]
    markdown = results_markdown(rows, header)
    (out / "results.md").write_text(markdown)
    print(markdown)
    return 0
