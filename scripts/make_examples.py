"""Write the seeded example missions that the shipped policy serves (examples/mission_*.json,
examples/replan_30_xy.json).

    .venv/bin/python scripts/make_examples.py          # rewrite them
    .venv/bin/python scripts/make_examples.py --check  # exit 1 when a committed file differs

Each mission has its task points in a few kilometres around the base (inside the policy's
trained range: 10-200 points, R/s within `trained_on` of checkpoints/policy/manifest.json),
the limited charger of examples/mission.json, and comes twice: x/y metres with an `origin`
(so the geographic exports work) and the same points as lat/lon degrees.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from service.core.geo import local_m_to_wgs84  # noqa: E402

EXAMPLES = REPO / "examples"
ORIGIN = {"lat": 47.3769, "lon": 8.5417}  # the base station, as in examples/mission.json
MISSIONS = {30: (30, 3000.0), 120: (120, 4000.0)}  # name: (points, radius in metres)
SEED = 30


def mission_points(n: int, radius_m: float, seed: int) -> np.ndarray:
    """`n` points uniform in a disc of `radius_m` around the base, rounded to 0.1 m."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    dist = radius_m * np.sqrt(rng.uniform(0.04, 1.0, n))  # not on top of the base
    return np.round(np.column_stack([dist * np.cos(angle), dist * np.sin(angle)]), 1)


def missions() -> dict[str, dict]:
    out: dict[str, dict] = {}
    for name, (n, radius_m) in MISSIONS.items():
        xy = mission_points(n, radius_m, SEED + n)
        ids = [f"wp-{k + 1:03d}" for k in range(n)]
        common = {"charger": {"max_charge_power_w": 87.6}, "latency_budget_ms": 200, "decoding": "auto"}
        out[f"mission_{name}_xy.json"] = {
            "base": {"x": 0.0, "y": 0.0},
            "origin": dict(ORIGIN),
            "altitude_m": 30.0,
            "points": [{"x": float(x), "y": float(y), "id": i} for (x, y), i in zip(xy, ids)],
            **common,
        }
        latlon = local_m_to_wgs84(xy[:, 0], xy[:, 1], ORIGIN["lat"], ORIGIN["lon"])
        out[f"mission_{name}_latlon.json"] = {
            "base": dict(ORIGIN),
            "altitude_m": 30.0,
            "points": [
                {"lat": round(float(lat), 7), "lon": round(float(lon), 7), "id": i}
                for (lat, lon), i in zip(latlon, ids)
            ],
            **common,
        }
    out["replan_30_xy.json"] = replan_example(out["mission_30_xy.json"])
    return out


def replan_example(mission: dict) -> dict:
    """The 30-point mission re-planned in flight (PROBLEM.md section 6): the UAV is 1.2 km east of
    the base at 55 % charge, flying to its nearest point (committed), and two points need a 60 s
    and a 30 s inspection hover."""
    points = [dict(p) for p in mission["points"]]
    xy = np.array([[p["x"], p["y"]] for p in points])
    start = np.array([1200.0, 0.0])
    nearest = int(np.argmin(np.hypot(*(xy - start).T))) + 1
    points[4]["hover_s"], points[11]["hover_s"] = 60.0, 30.0
    return {
        **{k: v for k, v in mission.items() if k != "points"},
        "start": {"x": float(start[0]), "y": float(start[1]), "soc": 0.55},
        "committed": [nearest],
        "points": points,
    }


def render(payload: dict) -> str:
    """One point per line: readable, and diffs stay small."""
    head = {k: v for k, v in payload.items() if k != "points"}
    lines = [f"  {json.dumps(k)}: {json.dumps(v)}," for k, v in head.items()]
    points = ",\n".join(f"    {json.dumps(p)}" for p in payload["points"])
    return "{\n" + "\n".join(lines) + '\n  "points": [\n' + points + "\n  ]\n}\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--check", action="store_true", help="compare with the committed files only")
    args = parser.parse_args(argv)
    stale = []
    for name, payload in missions().items():
        path, text = EXAMPLES / name, render(payload)
        if args.check:
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                stale.append(name)
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(REPO)} ({len(payload['points'])} points)")
    if stale:
        print(f"out of date: {', '.join(stale)} (run scripts/make_examples.py)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
