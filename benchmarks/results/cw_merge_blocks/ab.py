"""auto at 10 ms with the Clarke-Wright merge loop before (8d41c46^) and after (8d41c46) the
blocked interior filter, interleaved on the tables suite's n = 100-200 instances, 3 repeats.

    git show 8d41c46^:service/solvers/clarke_wright.py > /tmp/cw_old.py
    .venv/bin/python benchmarks/results/cw_merge_blocks/ab.py
"""

import csv
import sys

import numpy as np

import service.inference.planner as planner_module
from benchmarks.instances import make_instance
from benchmarks.methods import Method, Runner
from service.inference.decoding import best_order_mission_time_s
from service.solvers.clarke_wright import clarke_wright_trips as cw_new

sys.path.insert(0, "/tmp")
import cw_old  # noqa: E402

with open("benchmarks/results/tables/raw.csv") as handle:
    best = {
        (r["preset"], r["set_name"], int(r["n"]), int(r["index"])): float(r["best_s"])
        for r in csv.DictReader(handle)
    }
runner = Runner()
method = Method("auto", 10.0)
runner.warm_up([method])
codes = (("old", cw_old.clarke_wright_trips), ("new", cw_new))
res = {}
keys = [k for k in sorted(best) if k[2] in (100, 150, 200)]
for rep in range(3):
    for k in keys:
        bench = make_instance(k[1], k[2], k[3], k[0])
        for name, merge in codes if rep % 2 == 0 else codes[::-1]:
            planner_module.clarke_wright_trips = merge
            out = runner.run(method, bench)
            gap = (best_order_mission_time_s(bench.instance, out.route) / best[k] - 1) * 100
            res.setdefault((name, k[2]), []).append(
                (gap, out.wall_s * 1e3, out.wall_s * 1e3 <= 10.0, out.strategy)
            )
print("| n | code | runs | mean gap to best known | mean wall ms | within 10 ms | Clarke-Wright alone |")
print("|---|---|---:|---:|---:|---:|---:|")
for n in (100, 150, 200):
    for name in ("old", "new"):
        v = res[(name, n)]
        gap, wall = np.mean([x[0] for x in v]), np.mean([x[1] for x in v])
        within, alone = sum(x[2] for x in v), sum(x[3] == "clarke-wright" for x in v)
        print(f"| {n} | {name} | {len(v)} | {gap:.2f} % | {wall:.2f} | {within} | {alone} |")
