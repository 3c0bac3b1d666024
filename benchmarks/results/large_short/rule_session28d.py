"""Rule 28d (rule_session28d.md): `classical_start` (the sweep where it pays) against Clarke-Wright,
both refined by refine(auto) to the same deadline. Run: python benchmarks/results/large_short/rule_session28d.py"""

import gc
import math
import time

import numpy as np

import service.solvers.sweep as sweep_module
from benchmarks.instances import make_instance
from service.core.evaluate import evaluate_route
from service.core.trips import trips_mission_time_s, trips_to_route
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.refine import refine
from service.solvers.sweep import classical_start
from service.timing import TIMING

sweep_module.SWEEP_MIN_POINTS = 500  # the change under test

warm = make_instance("uniform-corner", 300, 199).instance
refine(warm, clarke_wright_trips(warm), time.perf_counter() + 0.05)
cells, walls, swept = {}, [], 0
for n in (500, 600):
    for budget_ms in (100, 200, 300):
        for set_name in ("uniform-corner", "clustered-corner"):
            for index in range(230, 236):
                for preset in ("paper", "limited"):
                    found = {}
                    for arm in ("cw", "start") if index % 2 else ("start", "cw"):
                        instance = make_instance(set_name, n, index, preset).instance
                        gc.collect()
                        gc.freeze()
                        t0 = time.perf_counter()
                        plan_ms = budget_ms - TIMING.plan_reserve_ms(n, budget_ms)  # the planner's deadline
                        if arm == "cw":
                            name, start = "clarke-wright", clarke_wright_trips(instance)
                        else:
                            name, start = classical_start(instance, plan_ms)
                        trips = refine(instance, start, t0 + plan_ms / 1000.0)
                        wall_ms = (time.perf_counter() - t0) * 1000.0
                        gc.unfreeze()
                        evaluate_route(instance, trips_to_route(trips))
                        found[arm] = (trips_mission_time_s(instance, trips), wall_ms, name)
                    ratio = found["start"][0] / found["cw"][0]
                    cells.setdefault((n, budget_ms), []).append(ratio)
                    walls.append((found["start"][1], budget_ms))
                    swept += found["start"][2] == "sweep"
                    print(
                        f"n={n} {budget_ms} ms {set_name} {index} {preset}: {found['start'][2]} "
                        f"{ratio:.4f} wall {found['cw'][1]:.1f} / {found['start'][1]:.1f}",
                        flush=True,
                    )
every = [r for rs in cells.values() for r in rs]
for size in (500, 600):
    at = [r for (n, _), rs in cells.items() if n == size for r in rs]
    print(f"n={size}: {math.exp(np.mean(np.log(at))):.4f} over {len(at)}")
for (n, budget_ms), rs in cells.items():
    print(
        f"cell n={n} {budget_ms} ms: {math.exp(np.mean(np.log(rs))):.4f} ({sum(r < 1 for r in rs)} of {len(rs)} better)"
    )
print(
    f"all {len(every)}: {math.exp(np.mean(np.log(every))):.4f}; sweep ran in {swept}; "
    f"start arm over budget: {sum(w > b for w, b in walls)} (max {max(w - b for w, b in walls):+.1f} ms)"
)
