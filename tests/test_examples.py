"""The shipped examples and `uav-route solve`'s refusals (issue 30, items 1 and 4).

The mission examples are inside the policy's trained range, so the model answers them (no
fallback); an explicit decoding that the model cannot serve fails instead of answering
Clarke-Wright; a solver whose install extra is missing names that extra.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from api_support import REPO

from service.api.solve import ModelNotServedError, solve_with_model
from service.cli import main as cli_main

MISSIONS = ["mission_30_xy.json", "mission_30_latlon.json", "mission_120_xy.json", "mission_120_latlon.json"]
TRAINED_ON = json.loads((REPO / "checkpoints" / "policy" / "manifest.json").read_text())["trained_on"]


def test_the_examples_are_what_the_script_writes():
    script = REPO / "scripts" / "make_examples.py"
    result = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("name", MISSIONS)
def test_the_model_serves_each_mission_example(name):
    payload = json.loads((REPO / "examples" / name).read_text())
    n = len(payload["points"])
    assert TRAINED_ON["n_min"] <= n <= TRAINED_ON["n_max"]
    assert ("origin" in payload) == ("x" in payload["base"])  # x/y examples can be exported
    for decoding in ("auto", "greedy"):
        body = solve_with_model(payload, decoding=decoding, budget_ms=100)
        assert body["decoding"]["fallback"] is False, body["decoding"]
        assert body["model"]["name"] == "uav-route-attention"
        assert len(body["route"]) == n + len(body["trips"]) + 1


def test_an_explicit_decoding_the_model_cannot_serve_is_an_error():
    payload = json.loads((REPO / "examples" / "request.json").read_text())  # 2 points
    with pytest.raises(ModelNotServedError, match="below the policy's trained range"):
        solve_with_model(payload, decoding="greedy")
    with pytest.raises(ModelNotServedError):
        solve_with_model({**payload, "decoding": "beam"})  # the request's own field is explicit too
    body = solve_with_model(payload)  # auto: the classical answer, marked as a fallback
    assert body["decoding"]["fallback"] is True


def test_the_cli_fails_clearly_when_the_model_cannot_serve(capsys):
    code = cli_main(
        ["solve", str(REPO / "examples" / "request.json"), "--solver", "model", "--decoding", "greedy"]
    )
    captured = capsys.readouterr()
    assert code == 3 and captured.out == ""
    assert "decoding=greedy" in captured.err and "below the policy's trained range [10, 200]" in captured.err
    assert "--decoding auto" in captured.err and "Traceback" not in captured.err


def test_ortools_without_its_extra_names_the_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ortools", None)  # `import ortools...` raises ImportError
    monkeypatch.delitem(sys.modules, "service.solvers.ortools_adapter", raising=False)
    code = cli_main(["solve", str(REPO / "examples" / "request.json"), "--solver", "ortools"])
    err = capsys.readouterr().err
    assert code == 2
    assert "pip install -e '.[bench]'" in err and "Traceback" not in err, err


def test_ortools_without_its_extra_in_a_fresh_process():
    """The installed command, no traceback (a process where ortools cannot be imported)."""
    code = (
        "import sys; sys.modules['ortools'] = None\n"
        "from service.cli import main\n"
        f"sys.exit(main(['solve', {str(REPO / 'examples' / 'request.json')!r}, '--solver', 'ortools']))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 2, result.stderr
    assert "needs the 'bench' install (pip install -e '.[bench]')" in result.stderr
    assert "Traceback" not in result.stderr
