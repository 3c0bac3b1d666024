"""Check the Grafana dashboard's PromQL and the rules against a real Prometheus scraping the service.

Starts `uav-route serve` (degraded mode unless a model loads) and `prometheus` on loopback,
sends a mix of good and bad requests, then runs every dashboard query and recording rule
through Prometheus' HTTP API and prints a table: each must evaluate without error and
(except the 5xx/fallback series of a healthy service) return data.

    .venv/bin/python scripts/check_promql.py          # needs the `prometheus` binary (Debian package)
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
SERVICE_PORT = int(os.environ.get("SERVICE_PORT", "18081"))
PROM_PORT = int(os.environ.get("PROM_PORT", "19090"))
MAY_BE_EMPTY = ("5..", "fallbacks", "budget_misses")  # series a healthy run need not produce


def http(url: str, data: bytes | None = None, timeout: float = 10.0) -> tuple[int, bytes]:
    request = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            return response.status, response.read()
    except urllib.error.HTTPError as err:
        return err.code, err.read()


def wait_for(url: str, seconds: float = 60.0) -> None:
    deadline = time.time() + seconds
    while time.time() < deadline:
        try:
            http(url, timeout=2)
            return
        except OSError:
            time.sleep(0.5)
    raise SystemExit(f"{url} never answered")


def drive_traffic(base_url: str, rounds: int) -> None:
    example = json.loads((REPO / "examples" / "request.json").read_text())
    bad = [
        b"{",
        b'{"base": {"x": 0, "y": 0}, "points": []}',
        b'{"base": {"x": 0, "y": 0}, "points": [{"x": NaN, "y": 1}]}',
    ]
    for k in range(rounds):
        for decoding in ("auto", "greedy", "beam"):
            http(f"{base_url}/route", json.dumps({**example, "decoding": decoding}).encode())
        http(f"{base_url}/route", json.dumps({**example, "latency_budget_ms": 0.001}).encode())
        http(f"{base_url}/route", bad[k % len(bad)])


def query(expr: str) -> tuple[str, int, str]:
    url = f"http://127.0.0.1:{PROM_PORT}/api/v1/query?" + urllib.parse.urlencode({"query": expr})
    status, raw = http(url)
    body = json.loads(raw)
    if body.get("status") != "success":
        return "error", 0, body.get("error", str(status))
    return "ok", len(body["data"]["result"]), ""


def dashboard_queries() -> list[tuple[str, str]]:
    dashboard = json.loads((REPO / "deploy" / "grafana" / "uav-route-dashboard.json").read_text())
    out = []
    for panel in dashboard["panels"]:
        for target in panel.get("targets", []):
            expr = target["expr"].replace("$__rate_interval", "30s").replace('"$job"', '".*"')
            out.append((f"{panel['title']} [{target['refId']}]", expr))
    return out


def main() -> int:
    prometheus = shutil.which("prometheus")
    if prometheus is None:
        print("prometheus not found (apt-get install prometheus)", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="uav-route-promql-"))
    rules = yaml.safe_load((REPO / "deploy" / "prometheus" / "rules.yml").read_text())
    for group in rules["groups"]:
        group["interval"] = "2s"
    (work / "rules.yml").write_text(yaml.safe_dump(rules, sort_keys=False))
    config = {
        "global": {"scrape_interval": "1s", "evaluation_interval": "2s"},
        "rule_files": [str(work / "rules.yml")],
        "scrape_configs": [
            {"job_name": "uav-route", "static_configs": [{"targets": [f"127.0.0.1:{SERVICE_PORT}"]}]}
        ],
    }
    (work / "prometheus.yml").write_text(yaml.safe_dump(config))
    service_log = open(work / "service.log", "w")  # noqa: SIM115
    service = subprocess.Popen(
        [str(REPO / ".venv" / "bin" / "uav-route"), "serve", "--port", str(SERVICE_PORT), "--degraded-ok"],
        stdout=service_log,
        stderr=subprocess.STDOUT,
    )
    prom = subprocess.Popen(
        [
            prometheus,
            f"--config.file={work / 'prometheus.yml'}",
            f"--storage.tsdb.path={work / 'data'}",
            f"--web.listen-address=127.0.0.1:{PROM_PORT}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(work / "prometheus.log", "w"),  # noqa: SIM115
    )
    failures = 0
    try:
        base_url = f"http://127.0.0.1:{SERVICE_PORT}"
        wait_for(f"{base_url}/healthz")
        wait_for(f"http://127.0.0.1:{PROM_PORT}/-/ready")
        for _ in range(10):  # ~20 s of traffic so that rate() over 30s has several samples
            drive_traffic(base_url, 4)
            time.sleep(2)
        rows = [(name, expr) for name, expr in dashboard_queries()]
        rows += [
            (f"rule {r['record']}", r["record"]) for g in rules["groups"] for r in g["rules"] if "record" in r
        ]
        print(f"{'query':<62} {'status':<6} series")
        for name, expr in rows:
            status, n, error = query(expr)
            optional = any(marker in expr for marker in MAY_BE_EMPTY)
            bad = status != "ok" or (n == 0 and not optional)
            failures += bad
            print(
                f"{name[:62]:<62} {status:<6} {n}{'  <- ' + error if error else ''}{'  FAIL' if bad else ''}"
            )
        _, raw = http(f"http://127.0.0.1:{PROM_PORT}/api/v1/rules")
        groups = json.loads(raw)["data"]["groups"]
        unhealthy = [r["name"] for g in groups for r in g["rules"] if r.get("health") != "ok"]
        firing = [
            r["name"]
            for g in groups
            for r in g["rules"]
            if r.get("type") == "alerting" and r.get("state") != "inactive"
        ]
        print(
            f"rules evaluated: {sum(len(g['rules']) for g in groups)}, unhealthy: {unhealthy}, alerts pending/firing: {firing}"
        )
        failures += len(unhealthy)
    finally:
        for proc in (service, prom):
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutil.rmtree(work, ignore_errors=True)
    print("OK" if failures == 0 else f"{failures} problem(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
