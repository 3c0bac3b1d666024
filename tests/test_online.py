"""The online-mission simulator of `uav-route bench --suite online` (benchmarks/online.py).

A tiny mission (n = 12: 10 known, 2 arrivals, 1 cancellation; `auto` at 20 ms): every plan passes
the evaluator, the UAV's state is continuous across re-plans, the mission visits exactly the
points that were not cancelled before their visit, re-planning is not worse than naive on that
seed; and a 3-point case whose mission times are computed by hand.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from api_support import REPO

from benchmarks.online import POLICIES, Plan, Scenario, in_process_plan_fn, make_scenario, simulate
from service.core.evaluate import evaluate_route
from service.core.start import START_NODE
from service.core.uav import UavParams


@pytest.fixture(scope="module")
def plan_fn():
    from service.planning.learned import LearnedPlanner

    planner = LearnedPlanner.load(REPO / "checkpoints" / "policy")
    planner.warm_up()
    return in_process_plan_fn(planner, 20.0)


@pytest.fixture(scope="module")
def tiny():
    scenario = make_scenario(0, 12, n_known=10, n_cancel=1)
    kinds = [kind for _, kind, _ in scenario.events()]
    assert sorted(kinds) == ["arrival", "arrival", "cancel"]
    return scenario


def _check_timeline(plan: Plan):
    """Each segment starts where and with the energy the one before it ended."""
    for before, after in zip(plan.segments[:-1], plan.segments[1:]):
        assert after.t0 == pytest.approx(before.t1, abs=1e-9)
        assert plan.energy_at(before, before.t1) == pytest.approx(after.e0, rel=1e-9, abs=1e-6)
        assert np.allclose(before.xy1, after.xy0, atol=1e-6)


@pytest.mark.parametrize("policy", POLICIES)
def test_tiny_mission_plans_are_feasible_and_the_state_is_continuous(plan_fn, tiny, policy):
    mission = simulate(tiny, policy, plan_fn)
    assert mission.replans[0].kind == "start" and len(mission.plans) == len(mission.replans)
    for k, (replan, plan) in enumerate(zip(mission.replans, mission.plans)):
        if plan.instance is not None:  # every route passes the core evaluator
            evaluation = evaluate_route(plan.instance, plan.local_route)
            assert evaluation.route == plan.local_route
            if k:
                assert plan.local_route[0] == START_NODE
                committed = list(plan.instance.start.committed)
                assert plan.local_route[1 : 1 + len(committed)] == committed
        _check_timeline(plan)
        if k == 0:
            continue
        old = mission.plans[k - 1].state_at(replan.t)  # the old plan's state at the re-plan
        assert replan.old_energy_j == pytest.approx(old.energy_j, rel=1e-12)
        assert plan.segments[0].e0 == pytest.approx(old.energy_j, rel=1e-9)
        assert np.allclose(plan.segments[0].xy0, old.xy, atol=1e-6)
        assert replan.soc == pytest.approx(old.soc, rel=1e-9)
        assert plan.t_start == replan.t
    if policy != "naive":
        assert len(mission.planner_calls) == 3  # two arrivals and one cancellation
        assert all(not math.isnan(r.wall_ms) for r in mission.planner_calls)


@pytest.mark.parametrize("policy", POLICIES)
def test_tiny_mission_visits_exactly_the_points_not_cancelled(plan_fn, tiny, policy):
    mission = simulate(tiny, policy, plan_fn)
    everything = set(range(1, tiny.n_total + 1))
    assert set(mission.visited) == everything - mission.cancelled
    assert set(mission.visited) >= set(tiny.never_cancelled)
    assert len(mission.cancelled) + mission.late_cancels == 1
    for point, done in mission.visited.items():
        assert done >= tiny.release_s[point - 1]  # not before it was asked for
        assert done <= tiny.cancel_s[point - 1] or point not in mission.cancelled
    assert mission.mission_s >= max(mission.visited.values())
    final = mission.plans[-1]
    assert final.state_at(mission.mission_s + 1.0).kind == "idle"  # home at the end


def test_tiny_mission_replanning_is_not_worse_than_naive(plan_fn, tiny):
    replan = simulate(tiny, "replan", plan_fn)
    naive = simulate(tiny, "naive", plan_fn)
    assert replan.mission_s <= naive.mission_s


def _three_points() -> Scenario:
    """Base (0, 0); A (1000, 0) known; B (1000, 1000) arrives at t = 50 s and D (0, 1000) at
    t = 120 s. No hovers, no cancellation, paper charger (full on arrival at the base)."""
    return Scenario(
        seed=0,
        base=np.array([0.0, 0.0]),
        coords=np.array([[1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]]),
        hover_s=np.zeros(3),
        release_s=np.array([0.0, 50.0, 120.0]),
        cancel_s=np.full(3, np.inf),
        horizon_s=500.0,
    )


def test_three_points_by_hand(plan_fn):
    """At 10 m/s: the plan 0 -> A -> 0 (200 s). B arrives at 50 s, the UAV 500 m out towards A
    (soc 1 - (P(V)/V) 500 m / E_full): re-planning flies A (committed), B, home. D arrives at
    120 s, the UAV 200 m past A towards B (1200 m flown): B (committed), D, home, 800 + 1000 + 1000 m:
    mission 120 + 280 = 400 s. Naive: home at 200 s, then B and D in one trip, 1414.2 + 1000 +
    1000 m: 200 + 341.42 = 541.42 s."""
    scenario = _three_points()
    assert UavParams().speed_mps == 10.0
    replan = simulate(scenario, "replan", plan_fn)
    naive = simulate(scenario, "naive", plan_fn)
    first = replan.replans[0].plan
    joules_per_m, battery_j = first.energy.joules_per_m, first.energy.battery_j
    assert first.route == [0, 1, 0] and first.end_s == pytest.approx(200.0)
    at_b, at_d = replan.replans[1], replan.replans[2]
    assert (at_b.kind, at_b.t, at_b.committed) == ("arrival", 50.0, (1,))
    assert np.allclose(at_b.xy, [500.0, 0.0])
    assert at_b.soc == pytest.approx(1.0 - joules_per_m * 500.0 / battery_j, rel=1e-12)
    assert at_b.plan.route == [-1, 1, 2, 0]
    assert (at_d.kind, at_d.t, at_d.committed) == ("arrival", 120.0, (2,))
    assert np.allclose(at_d.xy, [1000.0, 200.0])
    assert at_d.soc == pytest.approx(1.0 - joules_per_m * 1200.0 / battery_j, rel=1e-12)
    assert at_d.plan.route == [-1, 2, 3, 0]
    assert replan.mission_s == pytest.approx(400.0, rel=1e-9)
    assert naive.mission_s == pytest.approx(200.0 + (math.hypot(1000.0, 1000.0) + 2000.0) / 10.0, rel=1e-9)
    assert set(replan.visited) == set(naive.visited) == {1, 2, 3}


def test_the_suite_runs_at_a_tiny_scale(tmp_path):
    from benchmarks.cli import main as bench_main
    from benchmarks.writeup import build

    out = tmp_path / "online"
    argv = ["--suite", "online", "--missions", "2", "--n-range", "12,16", "--budgets", "20"]
    argv += ["--clairvoyant-ms", "200", "--out", str(out), "--model-dir", str(REPO / "checkpoints")]
    assert bench_main(argv) == 0
    rows = list(csv.DictReader((out / "raw.csv").open()))
    assert len(rows) == 2
    for row in rows:
        assert float(row["bound_s"]) <= min(float(row[k]) for k in ("replan_s", "replan_trip_s", "naive_s"))
    text = (out / "results.md").read_text()
    assert "| **mean** |" in text and "clairvoyant bound" in text
    assert list(out.glob("replans_mission*.png"))
    replans = list(csv.DictReader((out / "replans.csv").open()))
    assert all(float(r["continuity_j"]) < 1e-6 for r in replans)
    assert "## Online re-planning" in build(tmp_path, None)
