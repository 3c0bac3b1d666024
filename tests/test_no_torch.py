"""The server never imports torch: a fresh interpreter builds the app, serves a request, checks sys.modules."""

from __future__ import annotations

import json
import subprocess
import sys

from api_support import REPO

SCRIPT = r"""
import json, sys
from fastapi.testclient import TestClient
from service.api.app import create_app
from service.api.settings import Settings

payload = json.loads(sys.argv[1])
with TestClient(create_app(Settings(degraded_ok=True))) as client:
    response = client.post("/route", json=payload)
    ready = client.get("/readyz").json()
    client.get("/metrics")
heavy = sorted(m for m in sys.modules if m.split(".")[0] in {"torch", "model_export", "ortools", "tensorflow"})
print(json.dumps({"status": response.status_code, "planner": ready["planner"], "heavy": heavy}))
"""


def test_serving_a_request_never_imports_torch():
    payload = json.loads((REPO / "examples" / "request.json").read_text())
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, json.dumps(payload)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    outcome = json.loads(result.stdout.strip().splitlines()[-1])
    assert outcome["status"] == 200
    assert outcome["heavy"] == [], f"the server imported {outcome['heavy']} (planner: {outcome['planner']})"
