"""scripts/soak.py end to end, a few seconds long (the real soak runs for minutes: docs/reliability.md)."""

from __future__ import annotations

import importlib.util
import json
import sys

from api_support import REPO


def test_soak_script_smoke(tmp_path):
    spec = importlib.util.spec_from_file_location("soak", REPO / "scripts" / "soak.py")
    soak = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = soak  # dataclasses look their module up
    spec.loader.exec_module(soak)
    argv = ["--duration-s", "3", "--concurrency", "2", "--sizes", "10,30", "--per-size", "2"]
    argv += ["--budget-ms", "100", "--margin-ms", "5000", "--rss-every-s", "1", "--out", str(tmp_path)]
    assert soak.main(argv) == 0, (tmp_path / "soak.md").read_text()
    report = json.loads((tmp_path / "soak.json").read_text())
    assert report["errors"] == 0 and report["ok"] > 0 and report["stop_exit_code"] == 0
    assert 0 < report["rss_start_mb"] <= report["rss_peak_mb"] and report["rss_end_mb"] > 0
    assert report["p50_ms"] <= report["p95_ms"] <= report["p99_ms"] <= report["max_ms"]
    assert report["server_counts"]["requests"] == report["requests"]
    assert "# Soak: PASS" in (tmp_path / "soak.md").read_text()
