"""Inference engine timings and `auto` quality against PyVRP / OR-Tools: prints tables (not a test).

    .venv/bin/python benchmarks/inference_bench.py [--seeds 2] [--reference-ms 10000] [--preset paper]

Instances: n uniform points in a square of half-width 5 km, base at the centre, seeds 0..
(`tests.conftest.uniform_instance`), default (paper) or limited charger.

Table 1, decoding cost per request (one process, 1 intra-op thread): greedy at n = 100 and
200 (median over repeats), sampling 1280 and beam 1000 (one run each). Wall time and this
thread's CPU time: on a machine shared with other work the CPU time is the closer estimate
of an idle machine's wall time.

Table 2, `auto` at 10/50/200/1000 ms against PyVRP and OR-Tools given the same time limit
("model always tried": auto without the manifest-validation check, so the policy runs first),
on the same instances: mean mission time, gap to PyVRP run for `--reference-ms`, mean wall
time, and how many runs stayed within the budget (OR-Tools: how many found a route).

Table 3, above the trained size (n = 500, 1000 at 100 and 300 ms): the sector decomposition
(explicit greedy over all sectors in one batched pass, then refine across borders in the
time left) against Clarke-Wright + refine and `auto`.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from conftest import LIMITED_CHARGER, uniform_instance  # noqa: E402

from benchmarks.methods import unshared  # noqa: E402
from service.core.evaluate import mission_time_s  # noqa: E402
from service.core.instance import Instance  # noqa: E402
from service.inference.decoding import BeamSearch, DecodeContext, Greedy, Sampling  # noqa: E402
from service.inference.problems import RoutingBatch  # noqa: E402
from service.planning import PlanOptions  # noqa: E402
from service.planning.learned import LearnedPlanner, PlannerSettings  # noqa: E402
from service.solvers.errors import SolverTimeout  # noqa: E402
from service.timing import Budget  # noqa: E402

MODEL_DIR = REPO / "checkpoints" / "policy"


def fresh(instance: Instance) -> Instance:
    """A fresh copy of `instance` (`unshared`), as every service request builds its own: no plan
    finds what an earlier one cached on the instance."""
    return unshared(instance)


def timed(fn):
    wall, cpu = time.perf_counter(), time.thread_time()
    out = fn()
    return out, (time.perf_counter() - wall) * 1000.0, (time.thread_time() - cpu) * 1000.0


def decoding_table(planner: LearnedPlanner, seeds: int, preset) -> list[str]:
    rows = [
        "| strategy | n | wall ms (median) | CPU ms (median) | trips | runs |",
        "|---|---|---|---|---|---|",
    ]
    policy = planner.policy
    for n in (100, 200):
        instances = [uniform_instance(n, s, charger=preset) for s in range(seeds)]
        for strategy, repeats in ((Greedy(), 15), (Sampling(1280, seed=0), 1), (BeamSearch(1000), 1)):
            walls, cpus, trips = [], [], []
            for instance in instances:
                for _ in range(repeats):
                    # one request: encoder + decoding + scoring, from a fresh context
                    decoded, wall, cpu = timed(
                        lambda i=instance, s=strategy: s.decode(DecodeContext(policy, RoutingBatch.whole(i)))
                    )
                    walls.append(wall)
                    cpus.append(cpu)
                    trips.append(len(decoded.trips))
            label = {"greedy": "greedy", "sample": "sample 1280", "beam": "beam 1000"}[strategy.name]
            rows.append(
                f"| {label} | {n} | {statistics.median(walls):.1f} | {statistics.median(cpus):.1f} "
                f"| {statistics.mean(trips):.1f} | {len(walls)} |"
            )
            print(rows[-1], flush=True)
    return rows


def classical(name: str, instance: Instance, budget_ms: float, seed: int = 0):
    """(mission time or None, wall ms) for PyVRP / OR-Tools with a time limit."""
    if name == "pyvrp":
        from service.solvers.pyvrp_adapter import solve_pyvrp as solve
    else:
        from service.solvers.ortools_adapter import solve_ortools as solve
    fresh = unshared(instance)
    start = time.perf_counter()
    try:
        route = solve(fresh, time_limit_ms=budget_ms, seed=seed)
    except SolverTimeout:
        return None, (time.perf_counter() - start) * 1000.0
    return mission_time_s(instance, route), (time.perf_counter() - start) * 1000.0


def references(instances: dict, reference_ms: float) -> dict:
    out = {}
    for key, instance in instances.items():
        out[key], _ = classical("pyvrp", instance, reference_ms)
        print(f"  reference {key}: {out[key]:.1f} s", flush=True)
    return out


def summarise(label: str, budget: float, results, reference: dict, keys) -> str:
    solved = [(k, m, ms) for k, (m, ms) in zip(keys, results) if m is not None]
    within = sum(1 for _, _, ms in solved if ms <= budget)
    if not solved:
        return f"| {label} | {budget:g} | - | - | - | 0/{len(keys)} solved |"
    mean = statistics.mean(m for _, m, _ in solved)
    gap = statistics.mean(100.0 * (m / reference[k] - 1.0) for k, m, _ in solved)
    wall = statistics.mean(ms for _, _, ms in solved)
    note = (
        f"{within}/{len(keys)} in budget" if len(solved) == len(keys) else f"{len(solved)}/{len(keys)} solved"
    )
    return f"| {label} | {budget:g} | {mean:.1f} | {gap:+.2f}% | {wall:.1f} | {note} |"


def plan_row(planner: LearnedPlanner, instance: Instance, budget: float):
    result, wall, _ = timed(lambda: planner.plan(fresh(instance), PlanOptions(), Budget.start(budget)))
    return mission_time_s(instance, result.route), wall, result.decoding


def quality_table(planner, sizes, budgets, seeds, reference_ms, preset) -> list[str]:
    eager = LearnedPlanner(planner.policy, PlannerSettings(policy_gap_limit_pct=None))
    eager.costs = planner.costs
    rows = [
        "| method | budget ms | mean mission s | gap to PyVRP ref | mean wall ms | note |",
        "|---|---|---|---|---|---|",
    ]
    for n in sizes:
        instances = {f"n{n}/s{s}": uniform_instance(n, s, charger=preset) for s in range(seeds)}
        reference = references(instances, reference_ms)
        keys = list(instances)
        rows.append(f"| **n = {n}** | | {statistics.mean(reference.values()):.1f} (ref) | | | |")
        for budget in budgets:
            for label, plan in (("auto", planner), ("auto, model always tried", eager)):
                runs, chosen = [], []
                for key in keys:
                    mission, wall, decoding = plan_row(plan, instances[key], budget)
                    runs.append((mission, wall))
                    chosen.append(decoding.strategy)
                rows.append(
                    summarise(label, budget, runs, reference, keys) + f" {', '.join(sorted(set(chosen)))}"
                )
                print(rows[-1], flush=True)
            for name in ("pyvrp", "ortools"):
                runs = [classical(name, instances[k], budget) for k in keys]
                rows.append(summarise(name, budget, runs, reference, keys))
                print(rows[-1], flush=True)
    return rows


def decomposition_table(planner, sizes, budgets, seeds, reference_ms, preset) -> list[str]:
    greedy_refine = PlanOptions(decoding="greedy", refine=True)
    rows = [
        "| method | n | budget ms | mean mission s | gap to PyVRP ref | mean wall ms | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in sizes:
        instances = {f"n{n}/s{s}": uniform_instance(n, s, charger=preset) for s in range(seeds)}
        reference = references(instances, reference_ms)
        keys = list(instances)
        for budget in budgets:
            runs: dict[str, list] = {"sectors greedy + refine": [], "CW + refine": [], "auto": []}
            notes: dict[str, set] = {k: set() for k in runs}
            for key in keys:
                instance = instances[key]
                for label, plan in (
                    (
                        "sectors greedy + refine",
                        lambda i=instance, b=budget: planner.plan(fresh(i), greedy_refine, Budget.start(b)),
                    ),
                    (
                        "CW + refine",
                        lambda i=instance, b=budget: planner.plan_classical(fresh(i), Budget.start(b)),
                    ),
                    (
                        "auto",
                        lambda i=instance, b=budget: planner.plan(fresh(i), PlanOptions(), Budget.start(b)),
                    ),
                ):
                    result, wall, _ = timed(plan)
                    runs[label].append((mission_time_s(instance, result.route), wall))
                    notes[label].add(result.decoding.strategy)
            for label, results in runs.items():
                row = summarise(label, budget, results, reference, keys)
                row = row.replace(f"| {label} | {budget:g} |", f"| {label} | {n} | {budget:g} |")
                rows.append(row + f" {', '.join(sorted(notes[label]))}")
                print(rows[-1], flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--reference-ms", type=float, default=10_000.0)
    parser.add_argument("--preset", choices=["paper", "limited"], default="paper")
    parser.add_argument("--budgets", type=float, nargs="+", default=[10.0, 50.0, 200.0, 1000.0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 200])
    parser.add_argument("--decomposition-sizes", type=int, nargs="+", default=[500, 1000])
    parser.add_argument("--decomposition-budgets", type=float, nargs="+", default=[100.0, 300.0])
    parser.add_argument("--model-dir", type=Path, default=MODEL_DIR)
    parser.add_argument("--skip", nargs="*", default=[], choices=["decoding", "quality", "decomposition"])
    args = parser.parse_args(argv)
    preset = LIMITED_CHARGER if args.preset == "limited" else None

    planner = LearnedPlanner.load(args.model_dir, threads=1)
    manifest = planner.policy.manifest
    costs = planner.warm_up()
    load = " ".join(f"{x:.2f}" for x in np.loadtxt("/proc/loadavg", usecols=(0, 1, 2)))
    print(f"model {manifest['name']} version {manifest['version']}; preset {args.preset}; load avg {load}")
    print(f"calibrated: step {costs.step}, encoder {costs.encoder}, steps/point {costs.steps_per_point:.2f}")
    tables = []
    if "decoding" not in args.skip:
        tables.append(decoding_table(planner, args.seeds, preset))
    if "quality" not in args.skip:
        tables.append(quality_table(planner, args.sizes, args.budgets, args.seeds, args.reference_ms, preset))
    if "decomposition" not in args.skip:
        tables.append(
            decomposition_table(
                planner,
                args.decomposition_sizes,
                args.decomposition_budgets,
                args.seeds,
                args.reference_ms,
                preset,
            )
        )
    print()
    for table in tables:
        print("\n".join(table))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
