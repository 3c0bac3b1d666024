"""`uav-route label`: a tiny shard, read back, every route checked by the core evaluator."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

pytest.importorskip("pyvrp")

from model_export.label import (  # noqa: E402
    CALIBRATION,
    LIMITS_MS,
    draw_instance,
    iter_labels,
    limit_ms,
    load_shards,
    parse_sizes,
)
from service.cli import main as cli_main  # noqa: E402
from service.core.evaluate import evaluate_route, route_problems  # noqa: E402

ARGS = ["--count", "4", "--shard-size", "4", "--sizes", "10-15", "--time-limit-ms", "20", "--seed", "5"]


@pytest.fixture(scope="module")
def label_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("labels")
    assert cli_main(["label", "--out", str(out), "--workers", "1", *ARGS]) == 0
    return out


def test_shard_routes_are_feasible_and_reproducible(label_dir):
    labels = list(iter_labels(label_dir))
    assert len(labels) == 4
    sizes = parse_sizes("10-15")
    for label in labels:
        n = len(label.coords) - 1
        assert 10 <= n <= 15
        instance = label.instance()
        route = label.route.tolist()
        assert route[0] == 0 and route[-1] == 0
        assert sorted(p for p in route if p) == list(range(1, n + 1))  # each point exactly once
        assert route_problems(instance, route) == []
        evaluation = evaluate_route(instance, route)  # raises on an infeasible route
        assert evaluation.mission_time_s == pytest.approx(label.mission_time_s, rel=1e-9)
        assert evaluation.distance_m / label.scale_m == pytest.approx(label.distance_norm, rel=1e-9)
        assert all(t.distance_m <= instance.max_trip_distance_m * (1 + 1e-9) for t in evaluation.trips)
        # the instance is redrawn from (seed, shard, index) alone
        redrawn = draw_instance(*label.seed_key, sizes)
        np.testing.assert_array_equal(redrawn.coords, label.coords)
        assert redrawn.range_norm == label.range_norm
    arrays = next(load_shards(label_dir))
    assert np.all(arrays["solve_s"] > 0) and np.all(arrays["time_limit_ms"] == 20.0)
    assert len({lab.seed_key for lab in labels}) == 4


def test_manifest_lists_the_shard_sha256(label_dir):
    manifest = json.loads((label_dir / "manifest.json").read_text())
    assert list(manifest["shards"]) == ["shard-00000.npz"]
    entry = manifest["shards"]["shard-00000.npz"]
    digest = hashlib.sha256((label_dir / "shard-00000.npz").read_bytes()).hexdigest()
    assert entry["sha256"] == digest and entry["count"] == 4
    assert sum(entry["n_hist"].values()) == 4
    assert manifest["solver"]["name"] == "pyvrp" and manifest["solver"]["version"][0].isdigit()
    assert manifest["config"]["seed"] == 5 and manifest["config"]["count"] == 4
    assert not list(label_dir.glob(".*tmp*"))  # no leftover temporary files
    assert manifest["calibration"] == CALIBRATION and manifest["config"]["limits_ms"]["200"] == LIMITS_MS[200]


def test_limits_interpolate_by_n():
    assert limit_ms(10) == limit_ms(20) == LIMITS_MS[20]
    assert limit_ms(150) == (LIMITS_MS[100] + LIMITS_MS[200]) / 2
    assert limit_ms(500) == LIMITS_MS[200]
    assert parse_sizes("10-19:1,20-100:3") == [(10, 19, 0.25), (20, 100, 0.75)]


def test_rerun_skips_the_finished_shard(label_dir, capsys):
    shard = label_dir / "shard-00000.npz"
    before = shard.stat().st_mtime_ns, shard.read_bytes()
    assert cli_main(["label", "--out", str(label_dir), "--workers", "1", *ARGS]) == 0
    assert "1 done, 0 to solve" in capsys.readouterr().out
    assert (shard.stat().st_mtime_ns, shard.read_bytes()) == before
    # a tampered shard is caught by the reader
    data = bytearray(before[1])
    data[-1] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="sha256"):
        next(load_shards(label_dir))
    shard.write_bytes(before[1])


def test_other_settings_are_refused(label_dir):
    with pytest.raises(SystemExit, match="other settings"):
        cli_main(["label", "--out", str(label_dir), "--workers", "1", *ARGS[:-1], "6"])
