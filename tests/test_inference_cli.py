"""`uav-route solve --solver model`: the request's decoding fields apply unless a flag overrides them."""

from __future__ import annotations

import json

import numpy as np

from service.api.solve import model_available
from service.cli import build_parser
from service.cli import main as cli_main
from service.core import evaluate_route


def write_request(tmp_path, **fields):
    points = np.random.default_rng(0).uniform(-3000.0, 3000.0, (15, 2))
    payload = {"base": {"x": 0.0, "y": 0.0}, "points": [{"x": float(x), "y": float(y)} for x, y in points]}
    path = tmp_path / "request.json"
    path.write_text(json.dumps({**payload, **fields}))
    return path


def solve(capsys, *argv) -> dict:
    assert cli_main(["solve", *map(str, argv)]) == 0
    return json.loads(capsys.readouterr().out)


def test_model_is_the_default_solver_when_a_checkpoint_exists():
    assert model_available()
    assert build_parser().parse_args(["solve", "x.json"]).solver == "model"


def test_the_requests_own_decoding_applies(tmp_path, capsys):
    body = solve(capsys, write_request(tmp_path, decoding="beam", beam_width=3), "--solver", "model")
    assert body["decoding"]["strategy"] == "beam" and body["decoding"]["width"] == 3
    assert body["model"]["sha256"] and not body["decoding"]["refined"]


def test_flags_override_the_request(tmp_path, capsys):
    path = write_request(tmp_path, decoding="beam", beam_width=3, latency_budget_ms=500)
    body = solve(capsys, path, "--decoding", "sample", "--samples", "5", "--refine", "--time-limit-ms", "300")
    assert body["decoding"]["strategy"] == "sample+refine" and body["decoding"]["width"] == 5
    assert body["decoding"]["budget_ms"] == 300


def test_the_printed_response_is_the_servers_body(tmp_path, capsys):
    from service.api.convert import request_to_instance
    from service.api.schemas import RouteRequest

    path = write_request(tmp_path, decoding="greedy")
    body = solve(capsys, path)
    parsed = request_to_instance(RouteRequest.model_validate(json.loads(path.read_text())))
    evaluation = evaluate_route(parsed.instance, body["route"])
    assert body["mission_time_s"] == evaluation.mission_time_s
    assert {"route", "trips", "legs", "decoding", "model", "max_trip_distance_m"} <= set(body)


def test_a_bad_model_directory_is_a_clear_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("UAV_ROUTE_MODEL_DIR", str(tmp_path / "nowhere"))
    assert cli_main(["solve", str(write_request(tmp_path)), "--solver", "model"]) == 3
    assert "no manifest.json" in capsys.readouterr().err
