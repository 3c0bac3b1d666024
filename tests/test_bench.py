"""The benchmark harness on a tiny setting: rows, gaps, feasibility, a hard failure, the CLI."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks.cli import main as bench_main
from benchmarks.harness import BenchmarkFailure, run_methods, summarise
from benchmarks.instances import SETS, make_instance
from benchmarks.methods import Method, Outcome, Runner, build_methods
from benchmarks.plot import pareto_front
from service.core.evaluate import evaluate_route

REPO = Path(__file__).resolve().parents[1]


def tiny_instances():
    return [make_instance("uniform-centre", 10, 0), make_instance("clustered", 10, 0)]


def test_instances_are_seeded_and_feasible_under_both_presets():
    for set_name in SETS:
        a = make_instance(set_name, 200, 3, "paper")
        b = make_instance(set_name, 200, 3, "limited")
        np.testing.assert_array_equal(a.instance.coords_m, b.instance.coords_m)
        assert b.instance.charger.max_charge_power_w == 87.6
        assert 2.0 <= a.range_norm <= 6.0
    assert not np.array_equal(
        make_instance("uniform-inside", 20, 0).instance.coords_m,
        make_instance("uniform-inside", 20, 1).instance.coords_m,
    )


def test_methods_expand_over_budgets_and_long_runs():
    methods = build_methods(["cw", "pyvrp", "auto"], [10, 50], long_budget_ms=10000, long_instances=1)
    assert [m.name for m in methods] == [
        "auto@10ms",
        "auto@50ms",
        "cw",
        "pyvrp@10ms",
        "pyvrp@50ms",
        "pyvrp@10000ms",
    ]
    assert methods[-1].max_ordinal == 1
    with pytest.raises(ValueError, match="unknown method"):
        build_methods(["lkh"], [10])


def test_cw_and_pyvrp_rows_are_feasible_and_gaps_are_to_the_best():
    methods = build_methods(["cw", "pyvrp"], [50])
    rows = run_methods(tiny_instances(), methods, Runner())
    assert [(r.set_name, r.method) for r in rows] == [
        ("uniform-centre", "cw"),
        ("uniform-centre", "pyvrp@50ms"),
        ("clustered", "cw"),
        ("clustered", "pyvrp@50ms"),
    ]
    by_key = {b.set_name: b for b in tiny_instances()}
    for row in rows:
        assert row.solved
        again = evaluate_route(by_key[row.set_name].instance, row.route)
        assert again.mission_time_s == pytest.approx(row.mission_time_s, rel=1e-12)
        assert row.gap_pct >= 0.0
    for set_name in by_key:
        assert min(r.gap_pct for r in rows if r.set_name == set_name) == 0.0
    summary = {(s.set_name, s.method): s for s in summarise(rows, [m.name for m in methods])}
    assert summary[("all", "cw")].instances == 2 and summary[("all", "pyvrp@50ms")].solved == 2
    assert summary[("all", "pyvrp@50ms")].mean_wall_ms < 1000.0
    walls = [r.wall_ms for r in rows if r.method == "pyvrp@50ms"]
    assert summary[("all", "pyvrp@50ms")].within_budget_pct == 100.0 * np.mean(np.array(walls) <= 50.0)
    assert summary[("all", "cw")].within_budget_pct is None


class BrokenRunner(Runner):
    def run(self, method, bench):
        return Outcome([0, *range(1, bench.n), 0], 0.001)  # the last point is never visited


def test_an_infeasible_route_stops_the_benchmark():
    with pytest.raises(BenchmarkFailure, match="points never visited"):
        run_methods(tiny_instances(), [Method("cw")], BrokenRunner())


def test_a_timeout_counts_as_unsolved(monkeypatch):
    from service.solvers.errors import SolverTimeout

    def no_route(instance, time_limit_ms=None, seed=0):
        raise SolverTimeout("ortools", time_limit_ms, instance.n_points)

    monkeypatch.setattr("service.solvers.ortools_adapter.solve_ortools", no_route)
    rows = run_methods(tiny_instances()[:1], [Method("cw"), Method("ortools", 10.0)], Runner())
    assert [r.solved for r in rows] == [True, False]
    assert summarise(rows)[1].solved == 0


def test_pareto_front():
    assert pareto_front([(1.0, 5.0), (2.0, 6.0), (3.0, 1.0), (0.5, 9.0)]) == [
        (0.5, 9.0),
        (1.0, 5.0),
        (3.0, 1.0),
    ]


def test_cli_tiny_run_writes_tables_and_plots(tmp_path):
    code = bench_main(
        [
            "--sizes", "10", "--sets", "uniform-centre,clustered", "--presets", "paper",
            "--methods", "cw,pyvrp", "--budgets", "50", "--long-budget-ms", "0",
            "--instances", "1", "--out", str(tmp_path),
        ]
    )  # fmt: skip
    assert code == 0
    with (tmp_path / "summary.csv").open() as handle:
        pooled = [r for r in csv.DictReader(handle) if r["set_name"] == "all"]
    assert [(r["n"], r["method"], r["solved"], r["instances"]) for r in pooled] == [
        ("10", "cw", "2", "2"),
        ("10", "pyvrp@50ms", "2", "2"),
    ]
    with (tmp_path / "raw.csv").open() as handle:
        raw = list(csv.DictReader(handle))
    assert len(raw) == 4 and all(r["solved"] == "True" for r in raw)
    text = (tmp_path / "results.md").read_text()
    assert "| cw |" in text and "| pyvrp@50ms |" in text
    assert (tmp_path / "gap_vs_latency_n10.png").stat().st_size > 1000


def test_load_checks_every_answer_with_the_evaluator():
    import json

    from benchmarks.load import request_pool, summarise_level
    from service.solvers.clarke_wright import solve_clarke_wright

    pool = request_pool(10, 200.0, "paper", count=2)
    instance = pool[0][0]
    route = solve_clarke_wright(instance)
    good = json.dumps(
        {
            "route": route,
            "mission_time_s": evaluate_route(instance, route).mission_time_s,
            "decoding": {"compute_ms": 3.0, "fallback": False},
        }
    ).encode()
    broken = json.dumps({"route": route[:-2] + [0], "mission_time_s": 1.0}).encode()
    records = [
        (0.010, 200, good, 0),
        (0.020, 200, broken, 0),
        (0.030, 503, b"busy", 0),
        (0.5, 0, "ReadTimeout", 0),
    ]
    level = summarise_level(10, 4, 200.0, records, 1.0, pool)
    assert (level.requests, level.ok, level.errors) == (4, 1, 3)
    assert level.p50_ms == pytest.approx(10.0) and level.mean_compute_ms == 3.0
    assert "infeasible route" in level.error_examples and "HTTP 503" in level.error_examples


def test_policy_methods_call_the_planner_with_the_paper_widths(monkeypatch):
    import sys
    import types

    from service.planning import DecodingReport, ModelInfo, PlanResult
    from service.solvers.clarke_wright import solve_clarke_wright

    calls, seen = [], []

    class FakePlanner:
        model = ModelInfo("fake", "test")

        @classmethod
        def load(cls, model_dir, threads):
            return cls()

        def warm_up(self):
            pass

        def plan(self, instance, options, budget):
            calls.append(
                (options.decoding, options.samples, options.beam_width, options.refine, budget.total_ms)
            )
            seen.append(instance)
            route = solve_clarke_wright(instance)
            return PlanResult(route, DecodingReport(options.decoding, 0.0, budget.total_ms), self.model)

    module = types.ModuleType("service.planning.learned")
    module.LearnedPlanner = FakePlanner
    monkeypatch.setitem(sys.modules, "service.planning.learned", module)
    methods = build_methods(["greedy", "sample", "beam", "multistart", "auto"], [10, 200])
    rows = run_methods(tiny_instances()[:1], methods, Runner())
    assert [r.method for r in rows] == ["greedy", "sample", "beam", "multistart", "auto@10ms", "auto@200ms"]
    assert all(r.solved and r.strategy == c[0] for r, c in zip(rows, calls))
    assert calls == [
        ("greedy", None, None, False, 60000.0),
        ("sample", 1280, None, False, 60000.0),
        ("beam", None, 1000, False, 60000.0),
        ("multistart", None, None, False, 60000.0),
        ("auto", None, None, None, 10.0),
        ("auto", None, None, None, 200.0),
    ]
    # every timed call plans on its own copy of the instance: nothing cached crosses methods
    assert len({id(instance) for instance in seen}) == len(seen) == 6
    assert all(np.array_equal(i.coords_m, seen[0].coords_m) for i in seen)


def test_unshared_copies_an_instance_without_what_was_cached_on_it():
    from benchmarks.methods import unshared
    from service.solvers.neighbours import point_neighbours

    instance = make_instance("clustered", 30, 0).instance
    near = point_neighbours(instance, 5)
    instance.distance_matrix_m  # noqa: B018 (cached on first use)
    copy = unshared(instance)
    assert copy is not instance and copy.charger == instance.charger
    assert np.array_equal(copy.coords_m, instance.coords_m)
    assert "distance_matrix_m" not in vars(copy) and "distance_matrix_m" in vars(instance)
    assert not np.shares_memory(point_neighbours(copy, 5), near)


def test_against_reference_joins_on_instances_and_gives_both_gaps(tmp_path, capsys):
    from benchmarks.against_reference import main as against_main

    header = "preset,set_name,n,index,method,solved,mission_time_s\n"
    (tmp_path / "a.csv").write_text(
        header
        + "paper,u,20,0,pyvrp@10000ms,True,100\npaper,u,20,1,pyvrp@10000ms,True,300\n"
        + "paper,u,20,0,greedy,True,110\npaper,u,20,1,greedy,True,300\npaper,u,20,2,greedy,True,999\n"
    )
    (tmp_path / "b.csv").write_text(
        header
        + "paper,u,20,0,greedy,True,100\npaper,u,20,1,greedy,False,0\npaper,u,20,0,pyvrp@10000ms,True,90\n"
    )
    assert against_main([str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--label", "", "old "]) == 0
    out = capsys.readouterr().out
    # new greedy: (110 + 300) / (100 + 300) - 1 = +2.50 %; per-instance mean (10 % + 0 %) / 2 = +5.00 %
    assert "| greedy | +2.50 % (+5.00) [2] |" in out
    assert "| old greedy | +0.00 % (+0.00) [1] |" in out  # unsolved and reference-less rows left out
    assert "old pyvrp" not in out  # the other file's run of the reference is not a method
    manifest = tmp_path / "manifest.json"
    manifest.write_text('{"name": "p", "files": {}}')
    args = [
        str(tmp_path / "a.csv"),
        "--record-in",
        str(manifest),
        "--command",
        "uav-route bench --suite policy",
    ]
    assert against_main(args) == 0
    recorded = json.loads(manifest.read_text())
    assert recorded["name"] == "p" and recorded["files"] == {}
    entry = recorded["benchmark_against_reference"]
    assert entry["command"] == "uav-route bench --suite policy" and entry["reference"] == "pyvrp@10000ms"
    assert entry["figures"]["greedy"]["20"] == {"instances": 2, "ratio_pct": 2.5, "mean_gap_pct": 5.0}


def test_policy_history_rows_every_kept_version_against_the_current_reference(tmp_path, capsys):
    from benchmarks.policy_history import kept_runs
    from benchmarks.policy_history import main as history_main

    header = "preset,set_name,n,index,method,solved,mission_time_s\n"
    results = tmp_path / "results"
    for folder, body in {
        "policy": "paper,u,20,0,pyvrp@10000ms,True,100\npaper,u,20,0,multistart,True,101\n"
        "paper,u,20,0,greedy,True,110\npaper,u,20,0,cw,True,103\n",
        # an older run with its own (slower) PyVRP: the current run's is the reference
        "policy_v1.2": "paper,u,20,0,pyvrp@10000ms,True,90\npaper,u,20,0,multistart,True,104\n"
        "paper,u,20,0,greedy,True,120\n",
        "policy_v1.10": "paper,u,20,0,multistart,True,102\npaper,u,20,0,greedy,True,115\n",
    }.items():
        (results / folder).mkdir(parents=True)
        (results / folder / "raw.csv").write_text(header + body)
    (results / "policy_vnotes").mkdir()  # not a version: ignored
    assert [v for v, _ in kept_runs(results)] == ["1.10", "1.2"]  # numeric order, newest first
    assert history_main(["--results", str(results), "--current", "1.11"]) == 0
    out = capsys.readouterr().out
    multistart = out.split("| greedy |")[0]
    assert "| 1.11 | +1.00 % |\n| 1.10 | +2.00 % |\n| 1.2 | +4.00 % |\n| cw | +3.00 % |" in multistart
    assert "| 1.11 | +10.00 % |\n| 1.10 | +15.00 % |\n| 1.2 | +20.00 % |" in out


def test_bench_writes_a_fresh_folder_by_default_and_not_the_committed_results(tmp_path, monkeypatch):
    import argparse

    from benchmarks.cli import add_arguments, resolve

    monkeypatch.chdir(tmp_path)
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    first = resolve(parser.parse_args(["--suite", "large"]))["out"]
    second = resolve(parser.parse_args(["--suite", "large"]))["out"]
    assert first != second and first.is_dir() and second.is_dir() and not any(first.iterdir())
    assert first.parent == second.parent == Path("bench-results") and first.name.startswith("large-")
    assert resolve(parser.parse_args(["--out", "x"]))["out"] == Path("x")
    assert "bench-results/" in (REPO / ".gitignore").read_text().splitlines()
    for line in (REPO / "benchmarks" / "run_full.sh").read_text().splitlines():  # it names its folders
        if "-m benchmarks --suite" in line or "benchmarks/load.py" in line:
            assert "--out benchmarks/results/" in line, line


def test_bench_help_describes_suites_by_what_they_measure():
    from service.cli import build_parser

    parser = build_parser()
    bench = next(a for a in parser._subparsers._group_actions if a.dest == "command").choices["bench"]
    text = bench.format_help()
    assert not re.search(r"issue \d", text), text
    for suite in ("tables", "large", "quick", "policy"):
        assert f"`{suite}`" in text


def test_wall_suite_times_the_service_with_the_clients_clock(tmp_path):
    from benchmarks.writeup import build

    out = tmp_path / "wall"
    argv = ["--suite", "wall", "--sizes", "20", "--budgets", "50", "--requests", "3", "--out", str(out)]
    assert bench_main([*argv, "--model-dir", str(REPO / "checkpoints")]) == 0
    text = (out / "results.md").read_text()
    assert "one kept-alive connection, concurrency 1" in text and "| 20 | 50 | 3 |" in text
    rows = list(csv.DictReader((out / "raw.csv").open()))
    assert len(rows) == 3 and all(r["status"] == "200" for r in rows)
    for row in rows:  # the server's own figures are under the client's
        assert float(row["compute_ms"]) <= float(row["server_wall_ms"]) <= float(row["client_ms"])
    assert "## Budgets in the caller's wall time" in build(tmp_path, None)


def test_refine_ablation_switches_gates_off_and_back():
    from benchmarks.refine_ablation import switched_off
    from service.solvers import refine as module

    real = module.fewer_trips_pays
    with switched_off(("fewer_trips_pays", "pyvrp_pass_first_neighbours")):
        assert module.fewer_trips_pays(None, 0.0, []) is False
        assert not module.pyvrp_pass_first_neighbours(None, 0.0, 0)
    assert module.fewer_trips_pays is real
