"""The benchmark peers (benchmarks/peers: HGS-CVRP, VROOM, ALNS) on small seeded instances.

Each adapter's route must pass the core evaluator and keep every trip within the safe range
R; an adapter whose package is missing is skipped here, and left out of `uav-route bench`
with a message.
"""

import importlib.util

import numpy as np
import pytest

from benchmarks.instances import make_instance
from benchmarks.methods import Method, unavailable
from benchmarks.peers import PEERS, missing_package, solve_peer
from service.core.evaluate import evaluate_route
from service.core.trips import route_to_trips, trip_distances_m

CASES = [("uniform-corner", 16, "paper"), ("clustered", 20, "limited"), ("uniform-centre", 12, "paper")]


@pytest.mark.parametrize("family", sorted(PEERS))
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-n{c[1]}-{c[2]}")
def test_peer_routes_pass_the_evaluator_and_keep_every_trip_within_range(family, case):
    pytest.importorskip(PEERS[family][0])
    bench = make_instance(case[0], case[1], 0, case[2])
    instance = bench.instance
    route = solve_peer(family, instance, time_limit_ms=100.0, seed=3)
    evaluation = evaluate_route(instance, route)  # raises on an infeasible route
    trips = route_to_trips(route)
    assert sorted(p for t in trips for p in t) == list(range(1, instance.n_points + 1))
    assert np.all(trip_distances_m(instance, trips) <= instance.max_trip_distance_m * (1 + 1e-9))
    assert evaluation.mission_time_s > 0 and len(evaluation.trips) == len(trips)


@pytest.mark.parametrize("family", sorted(PEERS))
def test_a_range_that_forces_many_trips_is_kept(family):
    """Points at a corner base, most of them only just within a round trip: many short trips."""
    pytest.importorskip(PEERS[family][0])
    instance = make_instance("uniform-corner", 18, 1).instance
    route = solve_peer(family, instance, time_limit_ms=100.0, seed=1)
    evaluate_route(instance, route)
    trips = route_to_trips(route)
    assert len(trips) >= 2
    assert np.all(trip_distances_m(instance, trips) <= instance.max_trip_distance_m * (1 + 1e-9))


def test_a_missing_package_is_named_and_its_methods_left_out(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "vroom" else real(name, *a)
    )
    assert "pip install pyvroom" in missing_package("vroom")
    missing = unavailable([Method("vroom", 50.0), Method("cw"), Method("vroom", 10.0)])
    assert list(missing) == ["vroom"] and "pyvroom" in missing["vroom"]


def test_alns_operators_keep_the_points_and_the_range():
    pytest.importorskip("alns")
    from benchmarks.peers import alns_search as a

    instance = make_instance("uniform-corner", 30, 2).instance
    context = a.Context(instance)
    state = a.farthest_insertion(context)
    rng = np.random.default_rng(0)
    everyone = list(range(1, 31))
    for k in range(60):
        destroyed = a.DESTROY[k % 3](state, rng)
        assert len(destroyed.removed) >= 1
        assert sorted([p for t in destroyed.trips for p in t] + destroyed.removed) == everyone
        state = a.REPAIR[k % 2](destroyed, rng)
        assert state.feasible() and sorted(p for t in state.trips for p in t) == everyone
        assert state.objective() == pytest.approx(sum(context.trip_length(t) for t in state.trips))


def test_alns_keeps_its_time_limit_and_improves_on_its_start():
    pytest.importorskip("alns")
    import time

    from benchmarks.peers import alns_search as a

    instance = make_instance("uniform-inside", 40, 0).instance
    start = a.farthest_insertion(a.Context(instance)).objective()
    began = time.perf_counter()
    trips, iterations = a.run_alns(instance, 150.0, seed=0)
    wall_ms = 1000 * (time.perf_counter() - began)
    assert iterations > 0 and wall_ms < 150.0 + 100.0  # one iteration past the deadline at most
    assert sum(a.Context(instance).trip_length(t) for t in trips) <= start


def _summary(path, rows):
    import csv

    fields = ["preset", "n", "set_name", "method", "family", "budget_ms", "instances", "solved"]
    fields += ["mean_gap_pct", "mean_wall_ms"]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(fields)
        writer.writerows(rows)


def test_leaders_name_the_best_and_the_best_within_the_budget(tmp_path):
    from benchmarks.writeup import leaders_table

    _summary(
        tmp_path / "tables" / "summary.csv",
        [
            ("paper", 100, "all", "hgs@50ms", "hgs", 50, 8, 8, 1.9, 160.0),  # best, 3x over
            ("paper", 100, "all", "auto@50ms", "auto", 50, 8, 8, 3.2, 43.0),
            ("paper", 100, "all", "ortools@50ms", "ortools", 50, 8, 7, 0.5, 50.0),  # unsolved: out
            ("paper", 100, "all", "cw", "cw", "", 8, 8, 0.0, 1.0),  # no budget: not a contender
            ("paper", 200, "all", "pyvrp@50ms", "pyvrp", 50, 4, 4, 2.0, 52.0),
            ("paper", 200, "all", "auto@50ms", "auto", 50, 4, 4, 2.0, 47.0),  # level, faster: first
        ],
    )
    row = next(line for line in leaders_table(tmp_path).splitlines() if line.startswith("| 50 ms"))
    cells = [c.strip() for c in row.split("|")[2:-1]]
    assert cells[0] == "HGS 1.90 % (160 ms); within 1.5x the budget: `auto` 3.20 % (43 ms)"
    assert cells[1] == "`auto` 2.00 % (47 ms) = PyVRP 2.00 % (52 ms)"
    assert leaders_table(tmp_path, "limited") == ""


def test_the_paper_layout_puts_the_papers_methods_first_and_marks_what_was_not_run():
    from benchmarks.writeup import paper_layout_tables

    summary = [
        {"preset": "paper", "n": "20", "set_name": "all", "method": "hgs@1000ms", "instances": "8",
         "solved": "8", "mean_gap_pct": "0.0", "mean_wall_ms": "1016.0"},
        {"preset": "paper", "n": "20", "set_name": "all", "method": "alns@1000ms", "instances": "8",
         "solved": "7", "mean_gap_pct": "0.69", "mean_wall_ms": "1001.0"},
    ]  # fmt: skip
    gaps, times = paper_layout_tables(summary).split("\n\n**")
    rows = [line for line in gaps.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [r.split(" | ")[0] for r in rows[:5]] == [
        "| OR-Tools (ours: 1 s)", "| Clarke-Wright", "| PSO (not run here)", "| ACO (not run here)",
        "| ALNS (ours: `alns` library, 1 s)",
    ]  # fmt: skip
    assert "| PSO (not run here) | 0.80 % | not run |" in gaps  # 2.386 h over the paper's best 2.367 h
    assert "| ALNS (ours: `alns` library, 1 s) | 1.06 % | 0.69 % [7/8] |" in gaps
    assert "| HGS-CVRP @ 1 s |  | 0.00 % |" in gaps
    assert "| ALNS (ours: `alns` library, 1 s) | 12.10 | 1.00 |" in times
