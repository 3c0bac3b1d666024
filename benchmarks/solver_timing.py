"""Classical solver timings and refinement budgets: prints two tables (not a test).

    .venv/bin/python benchmarks/solver_timing.py [--sizes 100 200 500 1000] [--seeds 3] [--preset paper]

Instances: n uniform points in a square of half-width 5 km, base at the centre
(R = 20.19 km, so n = 1000 needs ~17 trips), seeds 0.. (`tests.conftest.uniform_instance`).

Table 1, per method: wall time (mean and max over seeds; model building included) and
distance relative to Clarke-Wright. "LS" is our local search from Clarke-Wright to
convergence (its time excludes Clarke-Wright); "PyVRP first" is PyVRP's own
construction until its first feasible solution; "PyVRP t ms" runs PyVRP unseeded for a
t ms limit; OR-Tools counts as solved only when it finds a feasible route in time.

Table 2, per budget: `refine` from the Clarke-Wright trips with method numpy, pyvrp
(seeded with the trips) or auto (numpy, then PyVRP for the time left), the budget
counted from the call.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from service.core.instance import Instance  # noqa: E402
from service.core.trips import route_to_trips, trip_distances_m  # noqa: E402
from service.solvers.clarke_wright import clarke_wright_trips  # noqa: E402
from service.solvers.errors import SolverTimeout  # noqa: E402
from service.solvers.local_search import local_search, refine  # noqa: E402
from service.solvers.ortools_adapter import solve_ortools  # noqa: E402
from service.solvers.pyvrp_adapter import pyvrp_first_answer, solve_pyvrp  # noqa: E402
from tests.conftest import LIMITED_CHARGER, uniform_instance  # noqa: E402

HALF_WIDTH_M = 5000.0
PYVRP_LIMITS_MS = (10, 50, 200)
ORTOOLS_LIMIT_MS = 200
REFINE_BUDGETS_MS = (10, 50, 200, 1000)
REFINE_SIZES = (100, 200, 1000)


def distance_m(instance: Instance, trips) -> float:
    return float(trip_distances_m(instance, trips).sum())


def timed(fn):
    start = time.perf_counter()
    try:
        out = fn()
    except SolverTimeout:
        out = None
    return out, time.perf_counter() - start


def solver_rows(instance: Instance, seed: int) -> dict[str, tuple[float | None, float]]:
    """method -> (distance or None when unsolved, wall seconds)."""
    rows: dict[str, tuple[float | None, float]] = {}
    cw, secs = timed(lambda: clarke_wright_trips(instance))
    rows["Clarke-Wright"] = (distance_m(instance, cw), secs)
    ls, secs = timed(lambda: local_search(instance, cw))
    rows["LS (from CW)"] = (distance_m(instance, ls), secs)
    route, first_s = pyvrp_first_answer(instance, seed=seed)
    rows["PyVRP first"] = (distance_m(instance, route_to_trips(route)), first_s)
    for limit_ms in PYVRP_LIMITS_MS:
        route, secs = timed(
            lambda limit_ms=limit_ms: solve_pyvrp(instance, time_limit_ms=limit_ms, seed=seed)
        )
        rows[f"PyVRP {limit_ms} ms"] = (
            None if route is None else distance_m(instance, route_to_trips(route)),
            secs,
        )
    route, secs = timed(lambda: solve_ortools(instance, time_limit_ms=ORTOOLS_LIMIT_MS, seed=seed))
    rows[f"OR-Tools {ORTOOLS_LIMIT_MS} ms"] = (
        None if route is None else distance_m(instance, route_to_trips(route)),
        secs,
    )
    return rows


def print_table(title: str, header: list[str], lines: list[list[str]]) -> None:
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(header, widths))))
    print("  ".join("-" * w for w in widths))
    for line in lines:
        print("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(line, widths))))


def gap(values: list[float | None], reference: list[float]) -> str:
    solved = [(v, r) for v, r in zip(values, reference) if v is not None]
    if not solved:
        return "-"
    return f"{100.0 * np.mean([v / r - 1.0 for v, r in solved]):+.2f}%"


def solver_table(sizes, seeds: int, charger) -> None:
    lines = []
    for n in sizes:
        per_method: dict[str, list[tuple[float | None, float]]] = {}
        for seed in range(seeds):
            instance = uniform_instance(n, seed, HALF_WIDTH_M, charger=charger)
            for method, result in solver_rows(instance, seed).items():
                per_method.setdefault(method, []).append(result)
        cw = [d for d, _ in per_method["Clarke-Wright"]]
        for method, results in per_method.items():
            dists = [d for d, _ in results]
            secs = np.array([s for _, s in results]) * 1e3
            solved = sum(d is not None for d in dists)
            mean_km = np.mean([d for d in dists if d is not None]) / 1e3 if solved else float("nan")
            lines.append(
                [
                    method,
                    str(n),
                    f"{secs.mean():.1f}",
                    f"{secs.max():.1f}",
                    f"{mean_km:.1f}",
                    gap(dists, cw),
                    f"{solved}/{seeds}",
                ]
            )
    print_table(
        "Table 1: solvers (wall time includes model building)",
        ["method", "n", "mean ms", "max ms", "dist km", "vs CW", "solved"],
        lines,
    )


def refine_table(sizes, seeds: int, charger) -> None:
    lines = []
    for n in sizes:
        instances = [uniform_instance(n, seed, HALF_WIDTH_M, charger=charger) for seed in range(seeds)]
        starts = [clarke_wright_trips(inst) for inst in instances]
        cw = [distance_m(inst, trips) for inst, trips in zip(instances, starts)]
        for budget_ms in REFINE_BUDGETS_MS:
            cells = [str(n), str(budget_ms)]
            best = {}
            for method in ("numpy", "pyvrp", "auto"):
                dists, secs = [], []
                for inst, trips in zip(instances, starts):
                    start = time.perf_counter()
                    out = refine(inst, trips, start + budget_ms / 1e3, method=method)
                    secs.append(time.perf_counter() - start)
                    dists.append(distance_m(inst, out))
                best[method] = np.mean([d / r for d, r in zip(dists, cw)])
                cells.append(f"{gap(dists, cw)} ({1e3 * max(secs):.0f})")
            cells.append(min(best, key=best.get))
            lines.append(cells)
    print_table(
        "Table 2: refine from Clarke-Wright, distance vs CW (max wall ms)",
        ["n", "budget ms", "numpy", "pyvrp (seeded)", "auto", "best"],
        lines,
    )


def warm_up() -> None:
    instance = uniform_instance(30, 99, HALF_WIDTH_M)
    trips = clarke_wright_trips(instance)
    local_search(instance, trips)
    solve_pyvrp(instance, time_limit_ms=5, initial_routes=trips)
    solve_ortools(instance, time_limit_ms=20)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 200, 500, 1000])
    parser.add_argument("--refine-sizes", type=int, nargs="+", default=list(REFINE_SIZES))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--preset", choices=["paper", "limited"], default="paper")
    parser.add_argument("--skip-refine", action="store_true")
    args = parser.parse_args(argv)
    charger = LIMITED_CHARGER if args.preset == "limited" else None
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"preset {args.preset}, {args.seeds} seeds, half-width {HALF_WIDTH_M / 1e3:.0f} km, "
          f"{os.cpu_count()} CPUs, load average {load}")  # fmt: skip
    warm_up()
    solver_table(args.sizes, args.seeds, charger)
    if not args.skip_refine:
        refine_table(args.refine_sizes, args.seeds, charger)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
