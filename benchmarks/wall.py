"""`uav-route bench --suite wall`: does the service hold a latency budget in the caller's wall time?

One `uav-route serve` on a free loopback port, one client with one kept-alive connection
(httpx.Client), concurrency 1: for each size n and budget, seeded requests (`decoding: auto`,
the four instance sets in turn) are posted one after the other (with `--idle-ms`, each after
that long without a request: sporadic traffic), and each is timed with the client's own clock
(time.perf_counter around the call: sending the body to reading the last byte of the answer). Every answer's route is re-checked with the core evaluator afterwards.
Reported per (n, budget): p50 / p99 / max client wall time, how many answers took longer than
the budget + 2 ms, and the server's own `decoding.wall_ms` (arrival to body ready) and
`compute_ms` (the planner).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from benchmarks.instances import make_instance, route_request_body
from benchmarks.load import LOAD_SETS, check_answer, free_port, start_server, stop_server, wait_ready

TOLERANCE_MS = 2.0  # the target: p99 client wall time within budget + this


@dataclass
class WallCell:
    n: int
    budget_ms: float
    requests: int
    errors: int
    fallbacks: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    over_tolerance: int  # answers slower than budget + TOLERANCE_MS
    server_wall_p50_ms: float
    server_wall_p99_ms: float
    compute_p50_ms: float
    error_examples: str = ""


def request_pool(n: int, budget_ms: float, count: int = 8):
    pool = []
    for k in range(count):
        bench = make_instance(LOAD_SETS[k % len(LOAD_SETS)], n, 2000 + k // len(LOAD_SETS), "paper")
        pool.append((bench.instance, json.dumps(route_request_body(bench.instance, budget_ms)).encode()))
    return pool


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def run_cell(
    client, url: str, n: int, budget_ms: float, requests: int, warmup: int, idle_ms: float = 0.0
) -> tuple[WallCell, list[dict]]:
    """One (n, budget) cell: its summary and one row per timed request (each after `idle_ms`
    without one: sporadic traffic finds the server's caches cold)."""
    pool = request_pool(n, budget_ms)
    headers = {"content-type": "application/json"}
    for k in range(warmup):
        client.post(url, content=pool[k % len(pool)][1], headers=headers)
    records: list[tuple[float, int, bytes, int]] = []
    for k in range(requests):
        body = pool[k % len(pool)][1]
        if idle_ms > 0.0:
            time.sleep(idle_ms / 1000.0)
        began = time.perf_counter()
        answer = client.post(url, content=body, headers=headers)
        content = answer.content  # read to the last byte inside the timed span
        records.append(((time.perf_counter() - began) * 1000.0, answer.status_code, content, k % len(pool)))
    walls, server_walls, computes, errors, fallbacks, rows = [], [], [], [], 0, []
    for wall_ms, status, content, k in records:
        error, compute_ms, fallback = check_answer(pool[k][0], status, content)
        row = {
            "n": n,
            "budget_ms": budget_ms,
            "instance": k,
            "status": status,
            "client_ms": round(wall_ms, 3),
        }
        rows.append(row)
        if error:
            errors.append(error)
            row["error"] = error[:200]
            continue
        decoding = json.loads(content)["decoding"]
        walls.append(wall_ms)
        fallbacks += fallback
        computes.append(compute_ms)
        row |= {
            "server_wall_ms": decoding.get("wall_ms"),
            "compute_ms": compute_ms,
            "strategy": decoding["strategy"],
        }
        if decoding.get("wall_ms") is not None:
            server_walls.append(decoding["wall_ms"])
    cell = WallCell(
        n=n,
        budget_ms=budget_ms,
        requests=len(records),
        errors=len(errors),
        fallbacks=fallbacks,
        p50_ms=percentile(walls, 50),
        p99_ms=percentile(walls, 99),
        max_ms=max(walls) if walls else math.nan,
        over_tolerance=sum(w > budget_ms + TOLERANCE_MS for w in walls),
        server_wall_p50_ms=percentile(server_walls, 50),
        server_wall_p99_ms=percentile(server_walls, 99),
        compute_p50_ms=percentile(computes, 50),
        error_examples="; ".join(sorted(set(errors))[:3]),
    )
    return cell, rows


def markdown(cells: list[WallCell], header: str) -> str:
    lines = [
        header,
        "",
        "| n | budget (ms) | requests | client p50 (ms) | client p99 (ms) | client max (ms) "
        f"| p99 - budget (ms) | over budget + {TOLERANCE_MS:g} ms | server `wall_ms` p50 / p99 "
        "| `compute_ms` p50 | errors | fallbacks |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in cells:
        lines.append(
            f"| {c.n} | {c.budget_ms:g} | {c.requests} | {c.p50_ms:.1f} | {c.p99_ms:.1f} | {c.max_ms:.1f} | "
            f"{c.p99_ms - c.budget_ms:+.1f} | {c.over_tolerance} | {c.server_wall_p50_ms:.1f} / "
            f"{c.server_wall_p99_ms:.1f} | {c.compute_p50_ms:.1f} | {c.errors} | {c.fallbacks} |"
        )
    examples = [f"n={c.n} {c.budget_ms:g} ms: {c.error_examples}" for c in cells if c.error_examples]
    if examples:
        lines += ["", "Errors: " + " | ".join(examples)]
    return "\n".join(lines) + "\n"


def write_csv(path: Path, records: list[dict]) -> None:
    fields = list(dict.fromkeys(key for record in records for key in record))
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        writer.writerows(records)


def run_wall(args: argparse.Namespace, config: dict, command: str) -> int:
    """The `wall` suite: writes results.md and raw.csv into config["out"]; 1 on any error."""
    import httpx

    from benchmarks.machine import machine_description, versions

    out = Path(config["out"])
    out.mkdir(parents=True, exist_ok=True)
    server_args = argparse.Namespace(
        model_dir=args.model_dir, threads=args.threads, workers=1, degraded_ok=False
    )
    port = free_port()
    base_url = f"http://127.0.0.1:{port}"
    proc, log = start_server(server_args, port, out / "server.log")
    cells: list[WallCell] = []
    rows: list[dict] = []
    load_before = os.getloadavg()
    started = time.perf_counter()
    try:
        readiness = wait_ready(base_url, proc, 180.0)
        print(f"server {base_url}: {readiness}", file=sys.stderr, flush=True)
        limits = httpx.Limits(max_connections=1, max_keepalive_connections=1)
        with httpx.Client(timeout=60.0, limits=limits) as client:
            for n in config["sizes"]:
                for budget_ms in config["budgets"]:
                    cell, cell_rows = run_cell(
                        client,
                        f"{base_url}/route",
                        n,
                        budget_ms,
                        config["requests"],
                        config["warmup"],
                        config.get("idle_ms", 0.0),
                    )
                    cells.append(cell)
                    rows += cell_rows
                    print(
                        f"n={n} budget {budget_ms:g} ms: p50 {cell.p50_ms:.1f} ms, p99 {cell.p99_ms:.1f} ms, "
                        f"max {cell.max_ms:.1f} ms, server wall p99 {cell.server_wall_p99_ms:.1f} ms",
                        file=sys.stderr,
                        flush=True,
                    )
    except RuntimeError as err:
        print(f"bench wall: {err}", file=sys.stderr)
        return 1
    finally:
        stop_server(proc, log)
    elapsed = time.perf_counter() - started
    load_after = os.getloadavg()
    header = "\n".join(
        [
            "# Benchmark `wall`: latency budgets in the caller's wall time",
            "",
            f"- command: `{command}`",
            f"- server: `uav-route serve` on loopback, 1 worker x {args.threads} inference thread(s); {readiness}",
            "- client: one httpx.Client, one kept-alive connection, concurrency 1, its own clock "
            "(perf_counter from sending the request to the last byte of the answer)",
            f"- requests: `decoding: auto`, preset paper, 8 seeded instances per size (the four sets in turn), "
            f"{config['requests']} timed per (n, budget) after {config['warmup']} untimed"
            + (f", each after {config['idle_ms']:g} ms without a request" if config.get("idle_ms") else ""),
            f"- machine: {machine_description()} (client and server share it); {versions()}",
            f"- run time {elapsed:.0f} s; load average (1, 5, 15 min) at the start "
            f"{', '.join(f'{x:.1f}' for x in load_before)}, at the end {', '.join(f'{x:.1f}' for x in load_after)} "
            "(everything runnable on the machine, this run's client and server included)",
        ]
    )
    text = markdown(cells, header)
    (out / "results.md").write_text(text, encoding="utf-8")
    write_csv(out / "summary.csv", [asdict(c) for c in cells])
    write_csv(out / "raw.csv", rows)
    print(text)
    return 0 if all(c.errors == 0 for c in cells) else 1
