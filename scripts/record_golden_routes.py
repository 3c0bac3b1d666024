"""Record the routes of the deterministic planning paths on seeded instances (tests/data/golden_routes.json).

Run before a restructuring and commit the file: tests/test_golden_routes.py then holds every
later change of the code to the same routes. Paths: Clarke-Wright, our local search from it
(run to its local optimum), and the policy's explicit strategies without refinement, through
the planner's explicit path (ordered for mission time). `auto` refines to a deadline and is
not deterministic; `--auto` records its mission times for a by-hand comparison instead.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.instances import make_instance  # noqa: E402
from service.core.trips import ordered_route, trips_to_route  # noqa: E402
from service.solvers.clarke_wright import clarke_wright_trips  # noqa: E402
from service.solvers.local_search import local_search  # noqa: E402

CASES = [  # (set, n, index)
    ("uniform-centre", 5, 0),
    ("uniform-corner", 20, 1),
    ("uniform-inside", 50, 2),
    ("clustered", 100, 3),
    ("uniform-centre", 200, 4),
    ("uniform-corner", 300, 5),
    ("clustered", 1000, 6),
]
PRESETS = ("paper", "limited")
STRATEGIES = [  # request fields of an explicit strategy
    {"decoding": "greedy"},
    {"decoding": "sample", "samples": 16, "seed": 3},
    {"decoding": "beam", "beam_width": 4},
    {"decoding": "multistart", "augment": False},
    {"decoding": "multistart", "augment": True},
]
MAX_POLICY_POINTS = 300


def strategy_key(fields: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in fields.items())


def record(auto: bool) -> dict:
    from service.api.solve import DEFAULT_MODEL_DIR
    from service.core.evaluate import evaluate_route
    from service.planning import PlanOptions
    from service.planning.learned import LearnedPlanner
    from service.timing import Budget

    planner = LearnedPlanner.load(DEFAULT_MODEL_DIR / "policy")
    if auto:
        planner.warm_up()
    out: dict = {}
    for preset in PRESETS:
        for set_name, n, index in CASES:
            bench = make_instance(set_name, n, index, preset)
            instance = bench.instance
            cw = clarke_wright_trips(instance)
            entry = {
                "clarke-wright": ordered_route(instance, trips_to_route(cw)),
                "local-search": trips_to_route(local_search(instance, cw)),
            }
            if n <= MAX_POLICY_POINTS:
                for fields in STRATEGIES:
                    options = PlanOptions(**fields, refine=False)
                    entry[strategy_key(fields)] = planner.plan(instance, options, Budget.start(60000.0)).route
            if auto:
                result = planner.plan(instance, PlanOptions(), Budget.start(1000.0))
                entry["auto@1000ms"] = evaluate_route(instance, result.route).mission_time_s
            out[bench.key] = entry
            print(bench.key, flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(REPO / "tests" / "data" / "golden_routes.json"))
    parser.add_argument("--auto", action="store_true", help="also auto at 1 s (mission times only)")
    args = parser.parse_args()
    routes = record(args.auto)
    Path(args.out).write_text(json.dumps(routes, separators=(",", ":")) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
