"""Run every method on the same seeded instances, check and cost each route, aggregate.

Every route goes through the core evaluator (`evaluate_route`) on the benchmark's own
instance; an infeasible route stops the run with `BenchmarkFailure`. The methods run
one after another on each instance, so background load spreads evenly over them.
The best known mission time of an instance is the best over every method run on it;
a method's gap is its mission time over that, minus one.
"""

from __future__ import annotations

import gc
import math
import statistics
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

from benchmarks.instances import BenchInstance
from benchmarks.methods import Method, Runner
from service.core.evaluate import InfeasibleRouteError, evaluate_route


class BenchmarkFailure(RuntimeError):
    """A method returned an infeasible route (or broke the harness's rules)."""


@dataclass
class Row:
    """One method on one instance."""

    preset: str
    set_name: str
    n: int
    index: int
    method: str
    family: str
    budget_ms: float | None
    solved: bool
    mission_time_s: float | None
    wall_ms: float
    trips: int | None
    range_norm: float
    cpu_ms: float | None = None
    strategy: str | None = None
    fallback: bool = False
    note: str | None = None
    best_s: float | None = None
    gap_pct: float | None = None
    route: list[int] | None = field(default=None, repr=False)  # not written to CSV

    @property
    def instance_key(self) -> tuple[str, str, int, int]:
        return (self.preset, self.set_name, self.n, self.index)


def run_methods(
    instances: Iterable[BenchInstance],
    methods: list[Method],
    runner: Runner,
    log: Callable[[str], None] | None = None,
) -> list[Row]:
    """Every applicable method on every instance, checked by the evaluator; gaps filled in."""
    instances = list(instances)
    rows: list[Row] = []
    started = time.perf_counter()
    for k, bench in enumerate(instances, start=1):
        for method in methods:
            if not method.applies_to(bench):
                continue
            # what the harness holds stays out of the collector's reach while a method is timed,
            # as the server's loaded objects do (a full collection of this process took 90-150 ms
            # at n = 500-1000 and ran inside timed plans)
            gc.freeze()
            outcome = runner.run(method, bench)
            row = Row(
                preset=bench.preset,
                set_name=bench.set_name,
                n=bench.n,
                index=bench.index,
                method=method.name,
                family=method.family,
                budget_ms=method.budget_ms,
                solved=outcome.route is not None,
                mission_time_s=None,
                wall_ms=outcome.wall_s * 1000.0,
                cpu_ms=None if outcome.cpu_s is None else outcome.cpu_s * 1000.0,
                trips=None,
                range_norm=bench.range_norm,
                strategy=outcome.strategy,
                fallback=outcome.fallback,
                note=outcome.note,
            )
            if outcome.route is not None:
                try:
                    evaluation = evaluate_route(bench.instance, outcome.route)
                except InfeasibleRouteError as err:
                    raise BenchmarkFailure(f"{method.name} on {bench.key}: infeasible route: {err}") from None
                row.route = list(outcome.route)
                row.mission_time_s = evaluation.mission_time_s
                row.trips = len(evaluation.trips)
            rows.append(row)
        if log is not None:
            done = [r for r in rows if r.instance_key == (bench.preset, bench.set_name, bench.n, bench.index)]
            best = min((r.mission_time_s for r in done if r.solved), default=math.nan)
            log(
                f"[{k}/{len(instances)}] {bench.key}: best {best / 3600:.3f} h, "
                f"{sum(r.wall_ms for r in done) / 1000:.1f} s, elapsed {time.perf_counter() - started:.0f} s"
            )
    fill_gaps(rows)
    return rows


def fill_gaps(rows: list[Row]) -> None:
    best: dict[tuple, float] = {}
    for r in rows:
        if r.solved:
            best[r.instance_key] = min(best.get(r.instance_key, math.inf), r.mission_time_s)
    for r in rows:
        r.best_s = best.get(r.instance_key)
        if r.solved and r.best_s:
            r.gap_pct = 100.0 * (r.mission_time_s / r.best_s - 1.0)


@dataclass
class Summary:
    """One method on one (preset, size, set) cell; set "all" pools the sets."""

    preset: str
    n: int
    set_name: str
    method: str
    family: str
    budget_ms: float | None
    instances: int
    solved: int
    mean_mission_h: float | None
    mean_gap_pct: float | None
    max_gap_pct: float | None
    mean_wall_ms: float
    p95_wall_ms: float
    max_wall_ms: float
    mean_cpu_ms: float | None
    mean_trips: float | None
    fallbacks: int
    strategies: str  # what the planner reported it ran, with counts
    within_budget_pct: float | None = None  # runs whose wall time was at most the budget (budgeted methods)


def summarise(rows: list[Row], method_order: list[str] | None = None) -> list[Summary]:
    groups: dict[tuple, list[Row]] = defaultdict(list)
    for r in rows:
        groups[(r.preset, r.n, "all", r.method)].append(r)
        groups[(r.preset, r.n, r.set_name, r.method)].append(r)
    order = {m: i for i, m in enumerate(method_order or [])}
    out = []
    for (preset, n, set_name, method), members in groups.items():
        solved = [r for r in members if r.solved]
        walls = np.array([r.wall_ms for r in members])
        out.append(
            Summary(
                preset=preset,
                n=n,
                set_name=set_name,
                method=method,
                family=members[0].family,
                budget_ms=members[0].budget_ms,
                instances=len(members),
                solved=len(solved),
                mean_mission_h=statistics.fmean(r.mission_time_s for r in solved) / 3600 if solved else None,
                mean_gap_pct=statistics.fmean(r.gap_pct for r in solved) if solved else None,
                max_gap_pct=max(r.gap_pct for r in solved) if solved else None,
                mean_wall_ms=float(walls.mean()),
                p95_wall_ms=float(np.percentile(walls, 95)),
                max_wall_ms=float(walls.max()),
                within_budget_pct=None
                if members[0].budget_ms is None
                else float(np.mean(walls <= members[0].budget_ms) * 100.0),
                mean_cpu_ms=statistics.fmean(r.cpu_ms for r in members)
                if all(r.cpu_ms is not None for r in members)
                else None,
                mean_trips=statistics.fmean(r.trips for r in solved) if solved else None,
                fallbacks=sum(r.fallback for r in members),
                strategies=", ".join(
                    f"{name} x{count}"
                    for name, count in Counter(r.strategy or "?" for r in members).most_common()
                ),
            )
        )
    out.sort(key=lambda s: (s.preset, s.n, s.set_name != "all", s.set_name, order.get(s.method, 10**6)))
    return out


def as_dicts(items) -> list[dict]:
    """Records for CSV: every field but the routes."""
    out = []
    for item in items:
        record = asdict(item)
        record.pop("route", None)
        out.append(record)
    return out


def default_log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
