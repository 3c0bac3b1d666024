"""`python -m benchmarks.refine_ablation`: the refinement's large-instance steps switched off
one at a time, on seeded instances outside the benchmark's.

Every variant plans the same instance back to back: Clarke-Wright, then `refine` ("auto") to
the budget less the planner's own reserve (`TIMING.plan_reserve_ms`), from the call. The
variants switch off the steps `service.solvers.refine` takes on large instances:

- `shipped`: as the service runs;
- `no-pass-first`: our local search first, never PyVRP's exhaustive pass (`pyvrp_pass_first_neighbours`);
- `no-fewer-trips`: no search for a route with a trip fewer (`fewer_trips_pays`);
- `neither`: both off (the refinement before session 22).

The table gives, per preset, set, size and budget, each variant's mean ratio of mission time to
`shipped`'s and its slowest run as a share of the budget. Instances are those of
`benchmarks.instances` with indices from `--first-index` (the benchmark suites use 0-5).
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager

import numpy as np

from benchmarks.instances import make_instance
from service.core.trips import trips_mission_time_s
from service.solvers import refine as refine_module
from service.solvers.clarke_wright import clarke_wright_trips
from service.timing import TIMING

VARIANTS = {
    "shipped": (),
    "no-pass-first": ("pyvrp_pass_first_neighbours",),
    "no-fewer-trips": ("fewer_trips_pays",),
    "neither": ("pyvrp_pass_first_neighbours", "fewer_trips_pays"),
}


@contextmanager
def switched_off(gates):
    """The refine module with each named gate answering False (no step, no neighbourhood)."""
    saved = {name: getattr(refine_module, name) for name in gates}
    try:
        for name in gates:
            setattr(refine_module, name, lambda *args: False)
        yield
    finally:
        for name, gate in saved.items():
            setattr(refine_module, name, gate)


def plan_s(instance, budget_ms: float, gates) -> tuple[float, float]:
    """(mission time in s, wall time in ms) of Clarke-Wright + refine with `gates` off."""
    began = time.perf_counter()
    deadline = began + (budget_ms - TIMING.plan_reserve_ms(instance.n_points, budget_ms)) / 1000.0
    with switched_off(gates):
        trips = refine_module.refine(instance, clarke_wright_trips(instance), deadline, method="auto")
    return trips_mission_time_s(instance, trips), (time.perf_counter() - began) * 1000.0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budgets", default="100,300", help="budgets in ms, comma-separated")
    parser.add_argument("--sizes", default="500,1000")
    parser.add_argument("--sets", default="uniform-corner,clustered-corner,uniform-centre,clustered")
    parser.add_argument("--presets", default="paper,limited")
    parser.add_argument("--first-index", type=int, default=19)
    parser.add_argument("--instances", type=int, default=6, help="instances per (preset, set, size)")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown or variants[0] != "shipped":
        parser.error(f"variants start with 'shipped' and are among {', '.join(VARIANTS)}; not {unknown}")
    budgets = [float(b) for b in args.budgets.split(",")]
    header = " | ".join(f"{v} (slowest)" for v in variants[1:])
    print(f"| preset | set | n | budget ms | {header} |")
    print("|---|---|---:|---:|" + "---:|" * (len(variants) - 1))
    overall = {v: [] for v in variants[1:]}
    for preset in args.presets.split(","):
        for set_name in args.sets.split(","):
            for n in map(int, args.sizes.split(",")):
                for budget_ms in budgets:
                    ratios = {v: [] for v in variants[1:]}
                    slowest = {v: 0.0 for v in variants[1:]}
                    for index in range(args.first_index, args.first_index + args.instances):
                        instance = make_instance(set_name, n, index, preset).instance
                        shipped_s, _ = plan_s(instance, budget_ms, VARIANTS["shipped"])
                        for v in variants[1:]:
                            mission_s, wall_ms = plan_s(instance, budget_ms, VARIANTS[v])
                            ratios[v].append(mission_s / shipped_s)
                            slowest[v] = max(slowest[v], wall_ms / budget_ms)
                    cells = " | ".join(f"{np.mean(ratios[v]):.4f} ({slowest[v]:.2f})" for v in variants[1:])
                    print(f"| {preset} | {set_name} | {n} | {budget_ms:g} | {cells} |", flush=True)
                    for v in variants[1:]:
                        overall[v].extend(ratios[v])
    for v, r in overall.items():
        print(f"\n{v} / shipped over {len(r)} runs: {np.mean(r):.4f}")


if __name__ == "__main__":
    main()
