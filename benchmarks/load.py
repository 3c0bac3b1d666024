"""HTTP load on `uav-route serve` over loopback: throughput and latency percentiles.

    python benchmarks/load.py                      # starts the server, runs, stops it
    python benchmarks/load.py --url http://127.0.0.1:8000   # an already running server

A closed loop (asyncio + httpx): at concurrency C, C clients each post a request,
wait for the answer and post the next, until `--requests` answers per level or
`--duration-s` seconds, whichever comes first. Bodies are seeded instances
(benchmarks.instances, cycled) at a fixed `latency_budget_ms` and `decoding: auto`.
Latency is the client's wall clock from sending to the last byte of the body; an
error is a non-200 answer, a transport error or timeout, or a 200 whose route the
core evaluator rejects or whose mission time disagrees with it (checked after each
level, so checking costs the server nothing). The client shares the machine's cores
with the server: on a 2-core box throughput is a lower bound.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import csv
import json
import math
import os
import socket
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from benchmarks.instances import make_instance, route_request_body
from service.core.evaluate import InfeasibleRouteError, evaluate_route

LOAD_SETS = ("uniform-centre", "uniform-corner", "uniform-inside", "clustered")


@dataclass
class LevelResult:
    n: int
    concurrency: int
    budget_ms: float
    requests: int
    ok: int
    errors: int
    fallbacks: int
    elapsed_s: float
    throughput_rps: float
    p50_ms: float
    p95_ms: float
    p99_ms: float
    max_ms: float
    mean_compute_ms: float
    error_examples: str = ""


def request_pool(n: int, budget_ms: float, preset: str, count: int = 8):
    """`count` seeded instances of size n (the sets in turn) and their JSON bodies."""
    pool = []
    for k in range(count):
        bench = make_instance(LOAD_SETS[k % len(LOAD_SETS)], n, 1000 + k // len(LOAD_SETS), preset)
        body = route_request_body(bench.instance, budget_ms)
        pool.append((bench.instance, json.dumps(body).encode()))
    return pool


async def run_level(client, url: str, pool, concurrency: int, max_requests: int, duration_s: float):
    """Closed loop at `concurrency`; returns (latency_s, status, body or error, pool index) and elapsed s."""
    issued = 0
    records: list[tuple[float, int, bytes | str, int]] = []
    deadline = time.perf_counter() + duration_s

    async def worker():
        nonlocal issued
        while issued < max_requests and time.perf_counter() < deadline:
            k = issued % len(pool)
            issued += 1
            began = time.perf_counter()
            try:
                answer = await client.post(
                    url, content=pool[k][1], headers={"content-type": "application/json"}
                )
                records.append((time.perf_counter() - began, answer.status_code, answer.content, k))
            except Exception as err:  # transport errors and timeouts are counted, not raised
                records.append((time.perf_counter() - began, 0, f"{type(err).__name__}: {err}", k))

    started = time.perf_counter()
    await asyncio.gather(*(worker() for _ in range(concurrency)))
    return records, time.perf_counter() - started


def check_answer(instance, status: int, body) -> tuple[str | None, float | None, bool]:
    """(error or None, server compute ms, fallback) for one answer."""
    if status != 200:
        text = body if isinstance(body, str) else body[:200].decode(errors="replace")
        return f"HTTP {status}: {text}", None, False
    answer = json.loads(body)
    try:
        evaluation = evaluate_route(instance, answer["route"])
    except InfeasibleRouteError as err:
        return f"infeasible route: {err}", None, False
    if not math.isclose(evaluation.mission_time_s, answer["mission_time_s"], rel_tol=1e-6):
        return "mission time disagrees with the evaluator", None, False
    decoding = answer.get("decoding") or {}
    return None, decoding.get("compute_ms"), bool(decoding.get("fallback"))


def summarise_level(n, concurrency, budget_ms, records, elapsed_s, pool) -> LevelResult:
    latencies, computes, errors, fallbacks = [], [], [], 0
    for latency_s, status, body, k in records:
        error, compute_ms, fallback = check_answer(pool[k][0], status, body)
        if error:
            errors.append(error)
            continue
        latencies.append(latency_s * 1000.0)
        fallbacks += fallback
        if compute_ms is not None:
            computes.append(compute_ms)
    lat = np.array(latencies) if latencies else np.array([math.nan])
    return LevelResult(
        n=n,
        concurrency=concurrency,
        budget_ms=budget_ms,
        requests=len(records),
        ok=len(latencies),
        errors=len(errors),
        fallbacks=fallbacks,
        elapsed_s=elapsed_s,
        throughput_rps=len(latencies) / elapsed_s if elapsed_s > 0 else math.nan,
        p50_ms=float(np.percentile(lat, 50)),
        p95_ms=float(np.percentile(lat, 95)),
        p99_ms=float(np.percentile(lat, 99)),
        max_ms=float(lat.max()),
        mean_compute_ms=float(np.mean(computes)) if computes else math.nan,
        error_examples="; ".join(sorted(set(errors))[:3]),
    )


async def run_load(base_url: str, args) -> list[LevelResult]:
    import httpx

    results = []
    limits = httpx.Limits(
        max_connections=max(args.concurrency) + 4, max_keepalive_connections=max(args.concurrency) + 4
    )
    async with httpx.AsyncClient(timeout=args.timeout_s, limits=limits) as client:
        for n in args.sizes:
            pool = request_pool(n, args.budget_ms, args.preset)
            await run_level(client, f"{base_url}/route", pool, 1, args.warmup, 60.0)
            for concurrency in args.concurrency:
                records, elapsed = await run_level(
                    client, f"{base_url}/route", pool, concurrency, args.requests, args.duration_s
                )
                level = summarise_level(n, concurrency, args.budget_ms, records, elapsed, pool)
                results.append(level)
                print(
                    f"n={n} c={concurrency}: {level.ok}/{level.requests} ok, {level.throughput_rps:.2f} req/s, "
                    f"p50 {level.p50_ms:.0f} ms, p99 {level.p99_ms:.0f} ms",
                    file=sys.stderr,
                    flush=True,
                )
    return results


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_ready(base_url: str, proc, timeout_s: float) -> str:
    """Wait for /healthz; returns the /readyz status ("ready" or the reason it is not)."""
    import httpx

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the server exited with code {proc.returncode} before it was up")
        try:
            if httpx.get(f"{base_url}/healthz", timeout=2.0).status_code == 200:
                ready = httpx.get(f"{base_url}/readyz", timeout=5.0)
                return "ready" if ready.status_code == 200 else f"not ready: {ready.text[:300]}"
        except httpx.HTTPError:
            pass
        time.sleep(0.25)
    raise RuntimeError(f"the server did not answer /healthz within {timeout_s:.0f} s")


def start_server(args, port: int, log_path: Path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAV_ROUTE_")}
    command = [
        sys.executable, "-m", "service.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
        "--model-dir", args.model_dir, "--threads", str(args.threads), "--workers", str(args.workers),
    ]  # fmt: skip
    if args.degraded_ok:
        command.append("--degraded-ok")
    log = log_path.open("w")
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env), log


def stop_server(proc, log) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    log.close()


def markdown(results: list[LevelResult], header: str) -> str:
    lines = [
        header,
        "",
        "| n | concurrency | answers (ok / sent) | errors | fallbacks | throughput (req/s) "
        "| p50 (ms) | p95 (ms) | p99 (ms) | max (ms) | server compute, mean (ms) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r.n} | {r.concurrency} | {r.ok} / {r.requests} | {r.errors} | {r.fallbacks} | "
            f"{r.throughput_rps:.2f} | {r.p50_ms:.0f} | {r.p95_ms:.0f} | {r.p99_ms:.0f} | {r.max_ms:.0f} | "
            f"{r.mean_compute_ms:.0f} |"
        )
    examples = [f"n={r.n} c={r.concurrency}: {r.error_examples}" for r in results if r.error_examples]
    if examples:
        lines += ["", "Errors: " + " | ".join(examples)]
    return "\n".join(lines) + "\n"


def parse_args(argv=None):
    def ints(text):
        return [int(x) for x in text.split(",") if x]

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--url", default=None, help="a running server (default: start one on a free port)")
    parser.add_argument("--sizes", type=ints, default=[50, 200])
    parser.add_argument("--concurrency", type=ints, default=[1, 4, 16])
    parser.add_argument("--budget-ms", type=float, default=200.0)
    parser.add_argument("--preset", default="paper", choices=["paper", "limited"])
    parser.add_argument("--requests", type=int, default=64, help="answers per level at most")
    parser.add_argument("--duration-s", type=float, default=20.0, help="seconds per level at most")
    parser.add_argument("--warmup", type=int, default=4, help="untimed requests per size first")
    parser.add_argument("--timeout-s", type=float, default=60.0, help="per request")
    parser.add_argument("--model-dir", default="checkpoints")
    parser.add_argument("--threads", type=int, default=1, help="server inference threads per worker")
    parser.add_argument("--workers", type=int, default=1, help="server worker processes")
    parser.add_argument("--degraded-ok", action="store_true", help="let the server start without a model")
    parser.add_argument("--startup-timeout-s", type=float, default=180.0)
    parser.add_argument("--out", default="benchmarks/results/load")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    from benchmarks.machine import machine_description, versions

    args = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    proc = log = None
    base_url = args.url.rstrip("/") if args.url else None
    try:
        if base_url is None:
            port = free_port()
            base_url = f"http://127.0.0.1:{port}"
            proc, log = start_server(args, port, out / "server.log")
        readiness = wait_ready(base_url, proc, args.startup_timeout_s)
        print(f"server {base_url}: {readiness}", file=sys.stderr, flush=True)
        started = time.perf_counter()
        results = asyncio.run(run_load(base_url, args))
        elapsed = time.perf_counter() - started
    except RuntimeError as err:
        print(f"load: {err}", file=sys.stderr)
        return 1
    finally:
        if proc is not None:
            stop_server(proc, log)
    header = "\n".join(
        [
            "# Service load (closed loop over loopback)",
            "",
            f"- command: `{' '.join(['python benchmarks/load.py', *(argv if argv is not None else sys.argv[1:])])}`",
            f"- server: `uav-route serve`, {args.workers} worker(s) x {args.threads} inference thread(s); {readiness}",
            f"- requests: `decoding: auto`, `latency_budget_ms: {args.budget_ms:g}`, preset {args.preset}, "
            f"8 seeded instances per size cycled; at most {args.requests} answers or {args.duration_s:g} s per level",
            f"- machine: {machine_description()} (client and server share it); {versions()}",
            f"- run time {elapsed:.0f} s",
        ]
    )
    text = markdown(results, header)
    (out / "load.md").write_text(text, encoding="utf-8")
    records = [asdict(r) for r in results]
    with (out / "load.csv").open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)
    print(text)
    return 0 if all(r.errors == 0 for r in results) else 1


if __name__ == "__main__":
    with contextlib.suppress(KeyboardInterrupt):
        sys.exit(main())
