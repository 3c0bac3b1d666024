"""Planning never imports torch: a fresh interpreter loads, warms up and plans."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

SCRIPT = r"""
import json, sys
from service.api.convert import request_to_instance
from service.api.schemas import RouteRequest
from service.planning.learned import LearnedPlanner
from service.timing import Budget

planner = LearnedPlanner.load("checkpoints/policy", threads=1)
planner.warm_up()
points = [{"x": 300.0 * (i % 7) - 900.0, "y": 250.0 * (i // 7) - 700.0} for i in range(40)]
for decoding in ("auto", "greedy", "sample", "beam", "multistart"):
    request = RouteRequest.model_validate(
        {"base": {"x": 0.0, "y": 0.0}, "points": points, "decoding": decoding, "samples": 8,
         "beam_width": 4, "refine": True, "latency_budget_ms": 200}
    )
    parsed = request_to_instance(request)
    planner.plan(parsed.instance, parsed.options, Budget.start(200.0))
heavy = sorted(m for m in sys.modules if m.split(".")[0] in {"torch", "model_export", "ortools"})
print(json.dumps(heavy))
"""


def test_planning_never_imports_torch():
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, timeout=180, check=False
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert json.loads(result.stdout.strip().splitlines()[-1]) == []
