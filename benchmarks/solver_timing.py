"""Classical solver timings and refinement budgets: prints two tables (not a test).

    .venv/bin/python benchmarks/solver_timing.py [--sizes 100 200 500 1000] [--seeds 3] [--preset paper]

Instances: n uniform points in a square of half-width 5 km, base at the centre
(R = 20.19 km, so n = 1000 needs ~17 trips), seeds 0.. (`tests.conftest.uniform_instance`).

Table 1, per method: wall time (mean and max over seeds; model building included),
distance and mission time (the objective, trips ordered by `order_trips`) relative to
Clarke-Wright. "LS" is our local search from Clarke-Wright to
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

from benchmarks.methods import unshared  # noqa: E402
from service.core.instance import Instance  # noqa: E402
from service.core.trips import order_trips, route_to_trips, trip_distances_m, trips_mission_time_s  # noqa: E402
from service.solvers.clarke_wright import clarke_wright_trips  # noqa: E402
from service.solvers.errors import SolverTimeout  # noqa: E402
from service.solvers.local_search import local_search  # noqa: E402
from service.solvers.ortools_adapter import solve_ortools  # noqa: E402
from service.solvers.pyvrp_adapter import pyvrp_first_answer, solve_pyvrp  # noqa: E402
from service.solvers.refine import refine  # noqa: E402
from tests.conftest import LIMITED_CHARGER, uniform_instance  # noqa: E402

HALF_WIDTH_M = 5000.0
PYVRP_LIMITS_MS = (10, 50, 200)
ORTOOLS_LIMIT_MS = 200
REFINE_BUDGETS_MS = (10, 50, 200, 1000)
REFINE_SIZES = (100, 200, 1000)


def distance_m(instance: Instance, trips) -> float:
    return float(trip_distances_m(instance, trips).sum())


def mission_s(instance: Instance, trips) -> float:
    """The objective (PROBLEM.md section 4), trips oriented and ordered as the service does."""
    return trips_mission_time_s(instance, order_trips(instance, trips))


def timed(solver, instance: Instance, *args, **kwargs):
    """solver(copy of instance, *args, **kwargs) and its wall seconds; the copy has nothing
    cached from an earlier solver (`benchmarks.methods.unshared`)."""
    fresh = unshared(instance)
    start = time.perf_counter()
    try:
        out = solver(fresh, *args, **kwargs)
    except SolverTimeout:
        out = None
    return out, time.perf_counter() - start


def solver_rows(instance: Instance, seed: int) -> dict[str, tuple[list[list[int]] | None, float]]:
    """method -> (trips, or None when unsolved; wall seconds)."""
    rows: dict[str, tuple[list[list[int]] | None, float]] = {}
    cw, secs = timed(clarke_wright_trips, instance)
    rows["Clarke-Wright"] = (cw, secs)
    rows["LS (from CW)"] = timed(local_search, instance, cw)
    route, first_s = pyvrp_first_answer(unshared(instance), seed=seed)
    rows["PyVRP first"] = (route_to_trips(route), first_s)
    for limit_ms in PYVRP_LIMITS_MS:
        route, secs = timed(solve_pyvrp, instance, time_limit_ms=limit_ms, seed=seed)
        rows[f"PyVRP {limit_ms} ms"] = (None if route is None else route_to_trips(route), secs)
    route, secs = timed(solve_ortools, instance, time_limit_ms=ORTOOLS_LIMIT_MS, seed=seed)
    rows[f"OR-Tools {ORTOOLS_LIMIT_MS} ms"] = (None if route is None else route_to_trips(route), secs)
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
        instances = [uniform_instance(n, seed, HALF_WIDTH_M, charger=charger) for seed in range(seeds)]
        per_method: dict[str, list[tuple[list[list[int]] | None, float]]] = {}
        for seed, instance in enumerate(instances):
            for method, result in solver_rows(instance, seed).items():
                per_method.setdefault(method, []).append(result)
        cw_m = [distance_m(inst, t) for inst, (t, _) in zip(instances, per_method["Clarke-Wright"])]
        cw_s = [mission_s(inst, t) for inst, (t, _) in zip(instances, per_method["Clarke-Wright"])]
        for method, results in per_method.items():
            dists = [None if t is None else distance_m(inst, t) for inst, (t, _) in zip(instances, results)]
            times = [None if t is None else mission_s(inst, t) for inst, (t, _) in zip(instances, results)]
            secs = np.array([s for _, s in results]) * 1e3
            solved = [d for d in dists if d is not None]
            mean_km = f"{np.mean(solved) / 1e3:.1f}" if solved else "-"
            lines.append(
                [
                    method,
                    str(n),
                    f"{secs.mean():.1f}",
                    f"{secs.max():.1f}",
                    mean_km,
                    gap(dists, cw_m),
                    gap(times, cw_s),
                    f"{len(solved)}/{seeds}",
                ]
            )
    print_table(
        "Table 1: solvers (wall time includes model building)",
        ["method", "n", "mean ms", "max ms", "dist km", "dist vs CW", "mission vs CW", "solved"],
        lines,
    )


def refine_table(sizes, seeds: int, charger) -> None:
    lines = []
    for n in sizes:
        instances = [uniform_instance(n, seed, HALF_WIDTH_M, charger=charger) for seed in range(seeds)]
        starts = [clarke_wright_trips(inst) for inst in instances]
        cw = [mission_s(inst, trips) for inst, trips in zip(instances, starts)]
        for budget_ms in REFINE_BUDGETS_MS:
            cells = [str(n), str(budget_ms)]
            best = {}
            for method in ("numpy", "pyvrp", "auto"):
                dists, secs = [], []
                for inst, trips in zip(instances, starts):
                    fresh = unshared(inst)
                    start = time.perf_counter()
                    out = refine(fresh, trips, start + budget_ms / 1e3, method=method)
                    secs.append(time.perf_counter() - start)
                    dists.append(mission_s(inst, out))
                best[method] = np.mean([d / r for d, r in zip(dists, cw)])
                cells.append(f"{gap(dists, cw)} ({1e3 * max(secs):.0f})")
            cells.append(min(best, key=best.get))
            lines.append(cells)
    print_table(
        "Table 2: refine from Clarke-Wright, mission time vs CW (max wall ms)",
        ["n", "budget ms", "numpy", "pyvrp (seeded)", "auto", "best"],
        lines,
    )


def warm_up() -> None:
    instance = uniform_instance(30, 99, HALF_WIDTH_M)
    trips = clarke_wright_trips(instance)
    local_search(instance, trips)
    solve_pyvrp(instance, time_limit_ms=5, initial_routes=trips)
    solve_ortools(instance, time_limit_ms=200)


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
