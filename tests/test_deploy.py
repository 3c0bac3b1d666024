"""deploy/: every metric the rules and the dashboard use exists; manifests parse; promtool agrees."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest
import yaml
from api_support import REPO

from service.api.metrics import Metrics

DEPLOY = REPO / "deploy"
METRIC = re.compile(r"(?<![:\w])(uav_route_[a-z_]+)")  # not the recorded level:metric:op series


def exported_names() -> set[str]:
    names = set()
    for family in Metrics().registry.collect():
        names.add(family.name)
        names.update(sample.name for sample in family.samples)
    return names | {f"{n}{suffix}" for n in names for suffix in ("_bucket", "_count", "_sum", "_total")}


def dashboard_exprs() -> list[str]:
    dashboard = json.loads((DEPLOY / "grafana" / "uav-route-dashboard.json").read_text())
    return [t["expr"] for p in dashboard["panels"] for t in p["targets"]]


def rule_exprs() -> list[str]:
    rules = yaml.safe_load((DEPLOY / "prometheus" / "rules.yml").read_text())
    return [r["expr"] for g in rules["groups"] for r in g["rules"]]


@pytest.mark.parametrize("source", ["dashboard", "rules"])
def test_every_metric_used_is_exported(source):
    exprs = dashboard_exprs() if source == "dashboard" else rule_exprs()
    used = {name for expr in exprs for name in METRIC.findall(expr)}
    assert used, source
    assert used <= exported_names(), used - exported_names()


def test_dashboard_has_latency_quantiles_by_strategy():
    exprs = dashboard_exprs()
    for q in ("0.5", "0.95", "0.99"):
        assert any(f"histogram_quantile({q}, sum by (le, strategy)" in e for e in exprs), q


def test_kubernetes_manifests():
    docs = [
        d
        for path in sorted((DEPLOY / "k8s").glob("*.yaml"))
        for d in yaml.safe_load_all(path.read_text())
        if d
    ]
    kinds = {d["kind"] for d in docs}
    assert {"Deployment", "Service", "HorizontalPodAutoscaler"} <= kinds
    deployment = next(d for d in docs if d["kind"] == "Deployment")
    container = deployment["spec"]["template"]["spec"]["containers"][0]
    assert container["readinessProbe"]["httpGet"]["path"] == "/readyz"
    assert container["livenessProbe"]["httpGet"]["path"] == "/healthz"
    assert container["resources"]["limits"]["cpu"] and container["resources"]["limits"]["memory"]
    env = {e["name"]: e.get("value") for e in container["env"]}
    assert env["UAV_ROUTE_WORKERS"] == "1"


@pytest.mark.skipif(shutil.which("promtool") is None, reason="promtool not installed (Debian: prometheus)")
@pytest.mark.parametrize("what", ["config", "rules"])
def test_promtool_accepts(what):
    path = DEPLOY / "prometheus" / ("prometheus.yml" if what == "config" else "rules.yml")
    result = subprocess.run(
        ["promtool", "check", what, str(path)], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stdout + result.stderr
