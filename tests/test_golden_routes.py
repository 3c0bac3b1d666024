"""The deterministic planning paths give the routes recorded in tests/data/golden_routes.json.

The file was written by scripts/record_golden_routes.py before the planning layer was
restructured (issue 28); a change of any route there is a change of behaviour and must be
recorded on purpose (re-run the script) with the reason in the commit.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from service.core.evaluate import evaluate_route

REPO = Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "data" / "golden_routes.json"

pytest.importorskip("onnxruntime")


def _recorder():
    spec = importlib.util.spec_from_file_location(
        "record_golden_routes", REPO / "scripts" / "record_golden_routes.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def recorded():
    return _recorder().record(auto=False)


def test_every_recorded_route_is_reproduced(recorded):
    golden = json.loads(GOLDEN.read_text())
    assert set(recorded) == set(golden)
    differences = [
        f"{key} {path}"
        for key, paths in golden.items()
        for path, route in paths.items()
        if recorded[key].get(path) != route
    ]
    assert differences == []


def test_recorded_routes_are_feasible(recorded):
    from benchmarks.instances import make_instance

    for key, paths in recorded.items():
        preset, set_name, n, index = key.split("/")
        instance = make_instance(set_name, int(n[1:]), int(index), preset).instance
        for route in paths.values():
            assert sorted(set(route) - {0}) == list(range(1, instance.n_points + 1))
            evaluate_route(instance, route)
