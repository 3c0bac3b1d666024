"""Session 25's rule runs: the classical planner with and without Clarke-Wright's extra link weights.

Runs against the code it judged (`savings_link_weights_share`; the link weights were removed
afterwards): the first rule at commit b8f86cf (share 0.25, instances 120-125), the second at
9678503 (share 0.1) with `python benchmarks/results/large_short/rule_session25.py 126`.
Session 26's rule (rule_session26.md) is this script at 1e8f1bb with the weights' share given:
`python benchmarks/results/large_short/rule_session25.py 132 0.25`.
"""
import sys, time, itertools, dataclasses, numpy as np
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
import service.planning.classical as cl
from benchmarks.instances import make_instance
from service.core.evaluate import mission_time_s, route_problems
from service.planning.options import PlanOptions
from service.timing import Budget
SHIPPED = cl.TIMING
PLAIN = dataclasses.replace(SHIPPED, savings_link_weights_share=0.0)
if len(sys.argv) > 2:  # the weights' share under test (default: the shipped one)
    SHIPPED = dataclasses.replace(SHIPPED, savings_link_weights_share=float(sys.argv[2]))
planner = cl.ClassicalPlanner(reason=None)
planner.warm_up()
rows = []
FIRST = int(sys.argv[1]) if len(sys.argv) > 1 else 120
for preset, s, n, idx, ms in itertools.product(("paper", "limited"), ("uniform-corner", "clustered-corner", "uniform-centre", "clustered"), (200, 500, 1000), range(FIRST, FIRST + 6), (100, 300)):
    out = {}
    for arm in (('plain', 'weights') if idx % 2 == 0 else ('weights', 'plain')):
        cl.TIMING = PLAIN if arm == 'plain' else SHIPPED
        inst = make_instance(s, n, idx, preset).instance
        t = time.perf_counter(); r = planner.plan(inst, PlanOptions(), Budget.start(ms)); wall = (time.perf_counter() - t) * 1e3
        assert not route_problems(inst, r.route)
        out[arm] = (mission_time_s(inst, r.route), r.route.count(0) - 1, wall)
    cl.TIMING = SHIPPED
    ratio = out['weights'][0] / out['plain'][0]
    rows.append(dict(preset=preset, set=s, n=n, idx=idx, ms=ms, ratio=ratio, trips_plain=out['plain'][1], trips_weights=out['weights'][1], wall_plain=out['plain'][2], wall_weights=out['weights'][2]))
    print(f"{preset:8s}{s:17s}n{n} i{idx} {ms}ms ratio {ratio:.4f} trips {out['plain'][1]}->{out['weights'][1]} wall {out['plain'][2]:.0f}/{out['weights'][2]:.0f}", flush=True)
r = np.array([x['ratio'] for x in rows])
print(f"\noverall mean {r.mean():.4f} over {len(r)} pairs; better {(r < 0.9995).sum()}, worse {(r > 1.0005).sum()}")
print('| n | 100 ms | 300 ms |\n|---:|---:|---:|')
for n in (200, 500, 1000):
    print(f"| {n} | " + ' | '.join(f"{np.mean([x['ratio'] for x in rows if x['n'] == n and x['ms'] == ms]):.4f}" for ms in (100, 300)) + ' |')
print('\n| preset | set | n = 200 (100 / 300 ms) | n = 500 | n = 1000 |\n|---|---|---:|---:|---:|')
for preset, s in itertools.product(('paper', 'limited'), ('uniform-corner', 'clustered-corner', 'uniform-centre', 'clustered')):
    cells = [' / '.join(f"{np.mean([x['ratio'] for x in rows if (x['preset'], x['set'], x['n'], x['ms']) == (preset, s, n, ms)]):.4f}" for ms in (100, 300)) for n in (200, 500, 1000)]
    print(f"| {preset} | {s} | " + ' | '.join(cells) + ' |')
for arm in ('plain', 'weights'):
    over = [x for x in rows if x[f'wall_{arm}'] > x['ms']]
    print(f"{arm}: {len(over)} runs past the budget; worst {max(x[f'wall_{arm}'] / x['ms'] for x in rows):.3f} of it")
tp = sum(x['trips_plain'] for x in rows); tw = sum(x['trips_weights'] for x in rows)
print(f"trips: plain {tp}, weights {tw}; fewer in {sum(x['trips_weights'] < x['trips_plain'] for x in rows)}, more in {sum(x['trips_weights'] > x['trips_plain'] for x in rows)}")
