"""An example client: fly a simulated online mission against a running `uav-route serve`.

    uav-route serve --port 8000 &                # the service (model in checkpoints/)
    python examples/replan.py --url http://127.0.0.1:8000 --n 60 --seed 3 --budget-ms 100

The mission is the one `uav-route bench --suite online` flies (benchmarks/online.py: seeded points
in a 7 km square, the base at the centre, 40 % known at t = 0, the rest arriving as a Poisson stream,
10 % of the known ones cancelled). The UAV is simulated the same way: it flies its current plan, and at
every arrival or cancellation it posts `POST /route` with

- `start`: where it is now and its state of charge (interpolated along the leg it is flying, or at a
  task point during its hover, or at the base while it charges),
- `committed`: the point it is flying to or hovering at (1-based; it does not turn around
  mid-leg unless that very point was cancelled), whose `hover_s` is the hover time left,
- `points`: every point not yet visited (visited ones are left out), with their `hover_s`,

and flies the answer's `route` (which starts at -1, the start) from there. Each answer is checked
with the core evaluator before it is flown. At the end it prints the mission time, the re-plans
and the client's wall time per request against the budget; `--naive` flies the naive policy
instead (finish the plan, then plan the new points), `--keep-trip` commits the rest of the trip in
flight too, `--best` keeps the old plan (a cancelled point dropped, an arrival inserted where it
adds least) when it ends earlier than the server's answer. Needs the standard library, numpy and
this repository (the simulator and the evaluator); set `--api-key` when the server requires one
(sent as `Authorization: Bearer <key>`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.online import PlanCall, Problem, make_scenario, simulate  # noqa: E402


def request_body(problem: Problem, budget_ms: float) -> dict:
    """The POST /route JSON of one re-plan (x/y metres)."""
    body = {
        "base": {"x": float(problem.base[0]), "y": float(problem.base[1])},
        "points": [
            {"x": float(x), "y": float(y), "hover_s": float(h)}
            for (x, y), h in zip(problem.coords, problem.hover_s)
        ],
        "latency_budget_ms": budget_ms,
        "decoding": "auto",
    }
    if problem.start_xy is not None:
        body["start"] = {"x": float(problem.start_xy[0]), "y": float(problem.start_xy[1]), "soc": problem.soc}
        if problem.committed:
            body["committed"] = list(problem.committed)
    return body


def http_plan_fn(url: str, budget_ms: float, api_key: str | None = None, timeout_s: float = 30.0):
    """A planner for the simulator that asks the server (one request per re-plan)."""
    headers = {"Content-Type": "application/json"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"

    def plan_fn(problem: Problem) -> PlanCall:
        data = json.dumps(request_body(problem, budget_ms)).encode()
        request = urllib.request.Request(
            url.rstrip("/") + "/route", data=data, headers=headers, method="POST"
        )
        started = time.perf_counter()
        try:
            with urllib.request.urlopen(request, timeout=timeout_s) as response:
                answer = json.loads(response.read())
        except urllib.error.HTTPError as err:
            raise SystemExit(
                f"POST /route answered {err.code}: {err.read().decode(errors='replace')[:500]}"
            ) from None
        wall_ms = (time.perf_counter() - started) * 1000.0
        decoding = answer.get("decoding", {})
        return PlanCall(
            [int(i) for i in answer["route"]],
            wall_ms,
            bool(decoding.get("fallback", False)),
            float(decoding.get("compute_ms", float("nan"))),
        )

    return plan_fn


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--api-key", default=None)
    parser.add_argument("--n", type=int, default=60, help="points in the mission, known and arriving")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--budget-ms", type=float, default=100.0)
    parser.add_argument("--known-fraction", type=float, default=0.4)
    parser.add_argument("--cancel-fraction", type=float, default=0.1)
    parser.add_argument("--hover-max-s", type=float, default=30.0)
    policy = parser.add_mutually_exclusive_group()
    policy.add_argument("--naive", action="store_true", help="finish the plan, then plan the new points")
    policy.add_argument("--keep-trip", action="store_true", help="commit the rest of the trip in flight too")
    policy.add_argument(
        "--best",
        action="store_true",
        help="keep the old plan (repaired) when it ends earlier than the answer",
    )
    args = parser.parse_args(argv)

    scenario = make_scenario(args.seed, args.n, args.known_fraction, args.cancel_fraction, args.hover_max_s)
    name = (
        "naive"
        if args.naive
        else "replan-trip"
        if args.keep_trip
        else "replan-best"
        if args.best
        else "replan"
    )
    mission = simulate(scenario, name, http_plan_fn(args.url, args.budget_ms, args.api_key))
    for r in mission.replans:
        took = f"{r.wall_ms:7.1f} ms" if r.planned else "  no call "
        print(
            f"t = {r.t:8.1f} s  {r.kind:8s} {r.point or '':>4}  at ({r.xy[0]:7.1f}, {r.xy[1]:7.1f}) soc {r.soc:.3f}  "
            f"committed {list(r.committed)}  {r.n_points:3d} points  {took}  plan ends {r.plan.end_s:8.1f} s"
        )
    calls = [r.wall_ms for r in mission.planner_calls]
    print(
        f"{name}: mission time {mission.mission_s:.1f} s ({mission.mission_s / 60:.1f} min), "
        f"{len(mission.visited)} points visited, {len(mission.cancelled)} cancelled, "
        f"{mission.late_cancels} cancellations too late"
    )
    if calls:
        print(
            f"{len(calls)} re-plans: client wall time p50 {np.percentile(calls, 50):.1f} ms, "
            f"p99 {np.percentile(calls, 99):.1f} ms, max {max(calls):.1f} ms (budget {args.budget_ms:g} ms)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
