"""Soak test: `uav-route serve` on loopback under a bounded closed-loop load, then a verdict.

    .venv/bin/python scripts/soak.py                       # 3 minutes, concurrency 16, 200 ms budget
    .venv/bin/python scripts/soak.py --duration-s 120 --out benchmarks/results/soak

The script starts the server on a free loopback port (its log goes to a temporary file, or to
`--out`), waits until it is up, records its RSS, then runs `--concurrency` clients in a closed
loop (each posts, waits for the answer, posts the next) for `--duration-s` seconds. Requests
are seeded instances of mixed sizes (`--sizes`, 10-200 by default) from the benchmark sets,
both charger presets, all at the fixed `--budget-ms` and `decoding: auto`.

Reported: requests and throughput; errors (non-200, transport errors and timeouts, and any 200
whose route the core evaluator rejects or whose mission time disagrees with it; checked after
the run, so that checking delays no client), which must be zero; latency p50 / p95 / p99 / max (client wall clock, send to last byte) against the budget
plus the stated `--margin-ms` (HTTP, JSON and the client's own share of the CPU); the server's
RSS (/proc/<pid>/status) at the start, after the warm-up minute, at the end and at its peak;
its CPU time; its own counts from /metrics; and whether SIGTERM then stops it cleanly (exit 0).
Exit status: 0 when there were no errors, p99 is within budget + margin and the stop was clean.

The client shares the machine with the server (on 2 cores, it takes a visible share).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.instances import SETS, make_instance, route_request_body  # noqa: E402
from service.core.evaluate import InfeasibleRouteError, evaluate_route  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")


@dataclass
class Sample:
    at_s: float  # since the load began
    rss_mb: float


@dataclass
class SoakReport:
    duration_s: float
    concurrency: int
    budget_ms: float
    margin_ms: float
    sizes: list[int]
    requests: int = 0
    ok: int = 0
    errors: int = 0
    error_examples: list[str] = field(default_factory=list)
    fallbacks: int = 0
    strategies: dict[str, int] = field(default_factory=dict)
    throughput_rps: float = math.nan
    p50_ms: float = math.nan
    p95_ms: float = math.nan
    p99_ms: float = math.nan
    max_ms: float = math.nan
    p99_by_size_ms: dict[str, float] = field(default_factory=dict)
    compute_p50_ms: float = math.nan  # the planner's own time (decoding.compute_ms)
    compute_p99_ms: float = math.nan
    server_mean_ms: float = math.nan  # request received to response sent, from /metrics
    client_cpu_s: float = math.nan
    rss_start_mb: float = math.nan
    rss_warm_mb: float = math.nan
    rss_end_mb: float = math.nan
    rss_peak_mb: float = math.nan
    server_cpu_s: float = math.nan
    server_counts: dict[str, float] = field(default_factory=dict)
    readiness: str = ""
    stop_exit_code: int | None = None
    rss_series: list[Sample] = field(default_factory=list)

    @property
    def latency_ok(self) -> bool:
        return self.p99_ms <= self.budget_ms + self.margin_ms

    @property
    def passed(self) -> bool:
        return self.errors == 0 and self.ok > 0 and self.latency_ok and self.stop_exit_code == 0


# --- the server process ---


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def peak_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def start_server(args, port: int, log_path: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAV_ROUTE_")}
    env["UAV_ROUTE_LOG_LEVEL"] = args.server_log_level
    env["PYTHONPATH"] = str(REPO)
    command = [
        sys.executable, "-m", "service.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
        "--model-dir", str(args.model_dir), "--threads", str(args.threads),
    ]  # fmt: skip
    if args.degraded_ok:
        command.append("--degraded-ok")
    log = log_path.open("w")
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=REPO)


def wait_up(url: str, proc: subprocess.Popen, timeout_s: float) -> str:
    import httpx

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited with code {proc.returncode} before it was up")
        try:
            ready = httpx.get(f"{url}/readyz", timeout=5.0)
            if ready.status_code in (200, 503):
                body = ready.json()
                return body["status"] + ("" if ready.status_code == 200 else f" ({body.get('reason')})")
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    raise RuntimeError(f"the server was not up within {timeout_s:.0f} s")


def stop_server(proc: subprocess.Popen, timeout_s: float = 60.0) -> int:
    proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -9


def server_counts(url: str) -> dict[str, float]:
    """A few totals from the server's own /metrics."""
    import httpx

    wanted = {
        "uav_route_request_duration_seconds_count": "requests",
        "uav_route_request_duration_seconds_sum": "seconds",
        "uav_route_budget_misses_total": "budget_misses",
        "uav_route_fallbacks_total": "fallbacks",
        "uav_route_rejected_requests_total": "rejected",
    }
    counts = dict.fromkeys(wanted.values(), 0.0)
    for line in httpx.get(f"{url}/metrics", timeout=10.0).text.splitlines():
        if line.startswith("#") or " " not in line:
            continue
        series, value = line.rsplit(" ", 1)
        name = series.split("{", 1)[0]
        if name in wanted:
            counts[wanted[name]] += float(value)
    return counts


# --- the load ---


def request_pool(sizes: list[int], budget_ms: float, per_size: int):
    """Seeded instances (the sets in turn, both presets) and their JSON bodies."""
    pool = []
    for n in sizes:
        for k in range(per_size):
            preset = ("paper", "limited")[k % 2]
            bench = make_instance(SETS[k % len(SETS)], n, 5000 + k, preset)
            body = route_request_body(bench.instance, budget_ms)
            pool.append((n, bench.instance, json.dumps(body).encode()))
    return pool


def check_answer(instance, status: int, content: bytes | str) -> tuple[str | None, dict]:
    """(error or None, the answer's `decoding`) for one answer: a 200 the evaluator accepts."""
    if status != 200:
        text = content if isinstance(content, str) else content[:200].decode(errors="replace")
        return f"HTTP {status}: {text}", {}
    answer = json.loads(content)
    try:
        evaluation = evaluate_route(instance, answer["route"])
    except InfeasibleRouteError as err:
        return f"infeasible route: {str(err)[:200]}", {}
    if not math.isclose(evaluation.mission_time_s, answer["mission_time_s"], rel_tol=1e-6):
        return "mission time disagrees with the evaluator", {}
    return None, answer.get("decoding") or {}


async def closed_loop(url: str, pool, args, pid: int, report: SoakReport) -> list[tuple[int, float, float]]:
    """Run the clients until the deadline; returns (size, latency ms, compute ms) of the good answers."""
    import httpx

    rng = random.Random(args.seed)
    answers: list[tuple] = []  # checked after the run: checking must not delay other clients
    limits = httpx.Limits(
        max_connections=args.concurrency + 2, max_keepalive_connections=args.concurrency + 2
    )
    began = time.perf_counter()
    deadline = began + args.duration_s

    async def client_loop(http) -> None:
        while time.perf_counter() < deadline:
            n, instance, body = pool[rng.randrange(len(pool))]
            sent = time.perf_counter()
            try:
                answer = await http.post(
                    f"{url}/route", content=body, headers={"content-type": "application/json"}
                )
                status, content = answer.status_code, answer.content
            except Exception as err:  # transport errors and timeouts are errors, not crashes
                status, content = 0, f"{type(err).__name__}: {err}"
            answers.append((n, instance, status, content, (time.perf_counter() - sent) * 1000.0))

    async def sample_rss() -> None:
        warm_at = min(60.0, args.duration_s / 3.0)
        while time.perf_counter() < deadline:
            at = time.perf_counter() - began
            rss = rss_mb(pid)
            report.rss_series.append(Sample(round(at, 1), round(rss, 1)))
            if math.isnan(report.rss_warm_mb) and at >= warm_at:
                report.rss_warm_mb = rss
            await asyncio.sleep(min(args.rss_every_s, max(0.1, deadline - time.perf_counter())))

    async with httpx.AsyncClient(timeout=args.timeout_s, limits=limits) as http:
        await asyncio.gather(sample_rss(), *(client_loop(http) for _ in range(args.concurrency)))
    elapsed_s = time.perf_counter() - began
    latencies: list[tuple[int, float, float]] = []
    for n, instance, status, content, latency_ms in answers:
        report.requests += 1
        error, decoding = check_answer(instance, status, content)
        if error is None:
            report.ok += 1
            report.fallbacks += bool(decoding.get("fallback"))
            strategy = str(decoding.get("strategy"))
            report.strategies[strategy] = report.strategies.get(strategy, 0) + 1
            latencies.append((n, latency_ms, float(decoding.get("compute_ms") or math.nan)))
        else:
            report.errors += 1
            if len(report.error_examples) < 5:
                report.error_examples.append(error)
    report.throughput_rps = report.ok / elapsed_s
    return latencies


def summarise(report: SoakReport, latencies: list[tuple[int, float, float]]) -> None:
    counts = report.server_counts
    if counts.get("requests"):
        report.server_mean_ms = 1000.0 * counts.pop("seconds") / counts["requests"]
    if not latencies:
        return
    values = np.array([ms for _, ms, _ in latencies])
    compute = np.array([ms for _, _, ms in latencies])
    report.compute_p50_ms, report.compute_p99_ms = (float(np.nanpercentile(compute, q)) for q in (50, 99))
    report.p50_ms, report.p95_ms, report.p99_ms = (float(np.percentile(values, q)) for q in (50, 95, 99))
    report.max_ms = float(values.max())
    for n in report.sizes:
        of_size = [ms for size, ms, _ in latencies if size == n]
        if of_size:
            report.p99_by_size_ms[str(n)] = float(np.percentile(of_size, 99))


def markdown(report: SoakReport, args, machine: str) -> str:
    verdict = "PASS" if report.passed else "FAIL"
    over = "within" if report.latency_ok else "OVER"
    by_size = ", ".join(f"n={n}: {ms:.0f}" for n, ms in report.p99_by_size_ms.items())
    lines = [
        f"# Soak: {verdict}",
        "",
        f"- command: `python scripts/soak.py {' '.join(sys.argv[1:])}`".rstrip(),
        f"- server: `uav-route serve --threads {args.threads}`, 1 worker; {report.readiness}",
        f"- load: closed loop, concurrency {report.concurrency}, {report.duration_s:g} s, sizes "
        f"{report.sizes} (benchmark sets, paper and limited presets), `decoding: auto`, "
        f"`latency_budget_ms: {report.budget_ms:g}`",
        f"- machine: {machine} (client and server share it)",
        "",
        "| figure | value |",
        "| --- | --- |",
        f"| requests (ok / sent) | {report.ok} / {report.requests} |",
        f"| errors | {report.errors} |",
        f"| learned / fallback answers | {report.ok - report.fallbacks} / {report.fallbacks} |",
        f"| strategies | {', '.join(f'{k} {v}' for k, v in sorted(report.strategies.items(), key=lambda kv: -kv[1]))} |",
        f"| throughput | {report.throughput_rps:.1f} req/s |",
        f"| latency p50 / p95 / p99 / max | {report.p50_ms:.0f} / {report.p95_ms:.0f} / "
        f"{report.p99_ms:.0f} / {report.max_ms:.0f} ms |",
        f"| p99 vs budget + margin | {report.p99_ms:.0f} ms {over} {report.budget_ms:g} + "
        f"{report.margin_ms:g} = {report.budget_ms + report.margin_ms:g} ms |",
        f"| p99 by size | {by_size} ms |",
        f"| planner compute p50 / p99 | {report.compute_p50_ms:.0f} / {report.compute_p99_ms:.0f} ms |",
        f"| server time per request, mean (/metrics) | {report.server_mean_ms:.0f} ms |",
        f"| server RSS start / after warm-up / end / peak | {report.rss_start_mb:.0f} / "
        f"{report.rss_warm_mb:.0f} / {report.rss_end_mb:.0f} / {report.rss_peak_mb:.0f} MB |",
        f"| CPU time: server / load client | {report.server_cpu_s:.0f} / {report.client_cpu_s:.0f} s |",
        f"| server counts (/metrics) | {', '.join(f'{k} {v:g}' for k, v in report.server_counts.items())} |",
        f"| SIGTERM after the run | exit code {report.stop_exit_code} |",
    ]
    if report.error_examples:
        lines += ["", "Errors: " + " | ".join(report.error_examples)]
    return "\n".join(lines) + "\n"


def machine_description() -> str:
    cores = os.cpu_count() or 0
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = math.nan
    return f"{cores} cores, load average {load:.1f} at the end"


def parse_args(argv=None):
    def ints(text: str) -> list[int]:
        return [int(x) for x in text.split(",") if x]

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--duration-s", type=float, default=180.0, help="load duration (default 3 min)")
    parser.add_argument("--concurrency", type=int, default=16)
    parser.add_argument("--sizes", type=ints, default=[10, 25, 50, 100, 150, 200])
    parser.add_argument("--per-size", type=int, default=8, help="seeded instances per size")
    parser.add_argument("--budget-ms", type=float, default=200.0)
    parser.add_argument("--margin-ms", type=float, default=50.0, help="allowed above the budget at p99")
    parser.add_argument("--timeout-s", type=float, default=30.0, help="per request")
    parser.add_argument("--rss-every-s", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model-dir", default=str(REPO / "checkpoints"))
    parser.add_argument("--threads", type=int, default=1, help="server inference threads")
    parser.add_argument("--degraded-ok", action="store_true", help="let the server start without a model")
    parser.add_argument("--server-log-level", default="warning")
    parser.add_argument("--startup-timeout-s", type=float, default=180.0)
    parser.add_argument("--out", default=None, help="directory for soak.md, soak.json and server.log")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="uav-route-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    report = SoakReport(args.duration_s, args.concurrency, args.budget_ms, args.margin_ms, args.sizes)
    pool = request_pool(args.sizes, args.budget_ms, args.per_size)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start_server(args, port, out / "server.log")
    try:
        report.readiness = wait_up(url, proc, args.startup_timeout_s)
        report.rss_start_mb = rss_mb(proc.pid)
        cpu_before, client_before = cpu_s(proc.pid), time.process_time()
        print(f"soak: server {url} {report.readiness}, RSS {report.rss_start_mb:.0f} MB; "
              f"{args.duration_s:g} s at concurrency {args.concurrency}", file=sys.stderr, flush=True)  # fmt: skip
        latencies = asyncio.run(closed_loop(url, pool, args, proc.pid, report))
        report.server_cpu_s = cpu_s(proc.pid) - cpu_before
        report.client_cpu_s = time.process_time() - client_before
        report.rss_end_mb = rss_mb(proc.pid)
        report.rss_peak_mb = peak_rss_mb(proc.pid)
        report.server_counts = server_counts(url)
        summarise(report, latencies)
    except RuntimeError as err:
        print(f"soak: {err}; server log: {out / 'server.log'}", file=sys.stderr)
        return 1
    finally:
        report.stop_exit_code = stop_server(proc) if proc.poll() is None else proc.returncode
    text = markdown(report, args, machine_description())
    (out / "soak.md").write_text(text, encoding="utf-8")
    (out / "soak.json").write_text(json.dumps(asdict(report), indent=2), encoding="utf-8")
    print(text)
    print(f"soak: report and server log in {out}", file=sys.stderr)
    return 0 if report.passed else 1


if __name__ == "__main__":
    sys.exit(main())
