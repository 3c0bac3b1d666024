"""Rule 28 (rule_session28.md): the pass-first step with the narrower neighbourhood when the
wide one does not fit (`new`, as shipped) against the wide one only (`old`), both from
`classical_start` and refined by refine(auto) to the planner's deadline.
Run: python benchmarks/results/large_short/rule_session28.py"""

import gc
import math
import time

import numpy as np

from benchmarks.instances import make_instance
from service.core.evaluate import evaluate_route
from service.core.trips import trips_mission_time_s, trips_to_route
from service.solvers import refine as refine_module
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.sweep import classical_start
from service.timing import TIMING

shipped = refine_module.pyvrp_pass_first_neighbours
WIDE = max(TIMING.pyvrp_pass_first_per_point_trip_ms)


def wide_only(*args):
    found = shipped(*args)
    return found if found == WIDE else None


REGIMES = {"corner": ("uniform-corner", "clustered-corner"), "centre": ("uniform-centre", "clustered")}
warm = make_instance("uniform-corner", 300, 199).instance
refine_module.refine(warm, clarke_wright_trips(warm), time.perf_counter() + 0.05)
cells, walls, narrow = {}, {"new": [], "old": []}, 0
for n in (500, 750, 1000):
    for budget_ms in (100, 300):
        for regime, sets in REGIMES.items():
            for set_name in sets:
                for index in range(210, 214):
                    for preset in ("paper", "limited"):
                        found = {}
                        for arm in ("old", "new") if index % 2 else ("new", "old"):
                            instance = make_instance(set_name, n, index, preset).instance
                            refine_module.pyvrp_pass_first_neighbours = shipped if arm == "new" else wide_only
                            gc.collect()
                            gc.freeze()
                            t0 = time.perf_counter()
                            reserve_ms = TIMING.plan_reserve_ms(n, budget_ms)
                            _, start = classical_start(instance, budget_ms)
                            if arm == "new":
                                left_deadline = t0 + (budget_ms - reserve_ms) / 1000.0
                                chosen = shipped(instance, left_deadline, len(start))
                            trips = refine_module.refine(
                                instance, start, t0 + (budget_ms - reserve_ms) / 1000.0
                            )
                            wall_ms = (time.perf_counter() - t0) * 1000.0
                            gc.unfreeze()
                            evaluate_route(instance, trips_to_route(trips))
                            found[arm] = (trips_mission_time_s(instance, trips), wall_ms)
                            walls[arm].append((wall_ms, budget_ms))
                        refine_module.pyvrp_pass_first_neighbours = shipped
                        ratio = found["new"][0] / found["old"][0]
                        cells.setdefault((n, budget_ms, regime), []).append(ratio)
                        narrow += chosen is not None and chosen != WIDE
                        print(
                            f"n={n} {budget_ms} ms {set_name} {index} {preset}: pass {chosen} "
                            f"{ratio:.4f} wall old {found['old'][1]:.1f} new {found['new'][1]:.1f}",
                            flush=True,
                        )


def mean(rs):
    return math.exp(np.mean(np.log(rs)))


every = [r for rs in cells.values() for r in rs]
for (n, budget_ms, regime), rs in cells.items():
    print(
        f"cell n={n} {budget_ms} ms {regime}: {mean(rs):.4f} ({sum(r < 1 for r in rs)} of {len(rs)} better)"
    )
for arm, ws in walls.items():
    over = [w / b - 1 for w, b in ws if w > b]
    print(f"{arm}: {len(over)} runs over budget (most {max(over, default=0) * 100:+.1f} %)")
print(f"all {len(every)}: {mean(every):.4f}; the narrow pass was predicted to fit in {narrow}")
