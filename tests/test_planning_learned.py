"""LearnedPlanner: budgets, explicit overrides, the out-of-range fallback and the decomposition.

`auto` here runs the rule for a manifest without a decoding-value table (`use_value_table=False`);
tests/test_value_table.py covers the table's rule."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from conftest import LIMITED_CHARGER, uniform_instance

from service.api.convert import request_to_instance
from service.api.schemas import RouteRequest
from service.core import Instance, route_problems
from service.core.evaluate import mission_time_s
from service.core.trips import ordered_route
from service.inference.onnx_policy import ModelLoadError
from service.planning import DecodingReport, ModelInfo, PlanOptions, PlanResult
from service.planning.costs import CostModel
from service.planning.learned import LearnedPlanner, PlannerSettings
from service.timing import TIMING, Budget

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
DECODING_KEYS = {"strategy", "width", "compute_ms", "budget_ms", "refined", "fallback", "fallback_reason"}


@pytest.fixture(scope="module")
def planner() -> LearnedPlanner:
    # whatever model is in checkpoints/: test the mechanisms, not its validation figures
    planner = LearnedPlanner.load(
        MODEL_DIR, threads=1, settings=PlannerSettings(policy_gap_limit_pct=None, use_value_table=False)
    )
    planner.warm_up()
    return planner


def budget(ms: float) -> Budget:
    return Budget.start(ms)


def check(instance: Instance, result: PlanResult) -> None:
    assert isinstance(result, PlanResult)
    assert route_problems(instance, result.route) == []
    best_order = mission_time_s(instance, ordered_route(instance, result.route))
    assert mission_time_s(instance, result.route) == pytest.approx(best_order, rel=1e-12)
    assert isinstance(result.decoding, DecodingReport) and set(result.decoding.to_dict()) >= DECODING_KEYS
    assert isinstance(result.model, ModelInfo)


def test_load_fails_loudly_without_a_model(tmp_path):
    with pytest.raises(ModelLoadError):
        LearnedPlanner.load(tmp_path)


def test_warm_up_calibrates_positive_costs(planner):
    costs = planner.costs
    assert costs.calibrated
    assert costs.step_ms(1, 101) > 0 and costs.encoder_ms(1, 101) > 0
    assert costs.step_ms(1280, 201) > costs.step_ms(1, 201)
    assert costs.encoder_ms(8, 201) > costs.encoder_ms(1, 201)


def test_the_deadline_reserve_grows_with_size_and_budget():
    def deadline_ms(n: int, budget_ms: float) -> float:
        return Budget.start(budget_ms, 0.0).less_ms(TIMING.plan_reserve_ms(n, budget_ms)).deadline * 1000.0

    # the timing model's overrun: 1.5 ms + 0.008 ms per point + 3 % of the budget
    assert deadline_ms(100, 100.0) == pytest.approx(100.0 - 2.3 - 3.0)
    assert deadline_ms(1000, 1000.0) == pytest.approx(1000.0 - 9.5 - 30.0)
    assert deadline_ms(100, 1.0) == 0.0  # never before the start


@pytest.mark.parametrize("budget_ms", [20.0, 80.0, 250.0])
def test_auto_stays_near_its_budget(planner, budget_ms):
    """Loose on purpose (CI is busy): the planner plans to finish inside the budget."""
    instance = uniform_instance(100, 11)
    start = time.perf_counter()
    result = planner.plan(instance, PlanOptions(), budget(budget_ms))
    elapsed_ms = (time.perf_counter() - start) * 1000.0
    check(instance, result)
    assert elapsed_ms < budget_ms * 1.5 + 30.0
    assert result.decoding.budget_ms == budget_ms
    assert result.decoding.compute_ms <= elapsed_ms


def test_a_budget_below_greedy_time_answers_with_clarke_wright(planner):
    instance = uniform_instance(150, 12)
    result = planner.plan(instance, PlanOptions(), budget(2.0))
    check(instance, result)
    assert result.decoding.fallback and "greedy" in result.decoding.fallback_reason


@pytest.mark.parametrize("decoding", ["greedy", "sample", "beam", "multistart"])
def test_explicit_strategy_runs_alone(planner, decoding):
    instance = uniform_instance(30, 13, charger=LIMITED_CHARGER)
    req = PlanOptions(decoding=decoding, samples=8, beam_width=4, augment=False, seed=3)
    result = planner.plan(instance, req, budget(5000.0))
    check(instance, result)
    assert result.decoding.strategy == decoding
    assert not result.decoding.refined and not result.decoding.fallback
    assert result.model == planner.model


def test_explicit_strategy_with_refine(planner):
    instance = uniform_instance(30, 14)
    greedy = planner.plan(instance, PlanOptions(decoding="greedy"), budget(5000.0))
    refined = planner.plan(instance, PlanOptions(decoding="greedy", refine=True), budget(300.0))
    check(instance, refined)
    assert refined.decoding.strategy == "greedy+refine" and refined.decoding.refined
    assert mission_time_s(instance, refined.route) <= mission_time_s(instance, greedy.route) + 1e-6


def test_explicit_widths_are_reported(planner):
    instance = uniform_instance(20, 15)
    sample = planner.plan(instance, PlanOptions(decoding="sample", samples=24), budget(5000.0))
    beam = planner.plan(instance, PlanOptions(decoding="beam", beam_width=6), budget(5000.0))
    assert sample.decoding.width == 24 and beam.decoding.width == 6


def test_auto_without_refine_does_not_refine(planner):
    instance = uniform_instance(40, 16)
    result = planner.plan(instance, PlanOptions(refine=False), budget(100.0))
    check(instance, result)
    assert not result.decoding.refined


@pytest.mark.parametrize("n", [1, 2, 9])
def test_too_few_points_fall_back_with_the_reason(planner, n):
    instance = uniform_instance(n, 17)
    result = planner.plan(instance, PlanOptions(decoding="greedy"), budget(50.0))
    check(instance, result)
    assert result.decoding.fallback and "trained range" in result.decoding.fallback_reason
    assert result.decoding.strategy.startswith("clarke-wright")
    assert result.model.name.startswith("classical")


def test_range_far_above_the_map_scale_falls_back(planner):
    instance = uniform_instance(30, 18, half_width_m=300.0)  # R / s ~ 48
    result = planner.plan(instance, PlanOptions(), budget(50.0))
    check(instance, result)
    assert result.decoding.fallback and "R/s" in result.decoding.fallback_reason


def test_trained_range_comes_from_the_manifest(planner, monkeypatch):
    monkeypatch.setitem(planner.policy.manifest, "trained_on", {"n_min": 50})
    result = planner.plan(uniform_instance(30, 19), PlanOptions(), budget(50.0))
    assert result.decoding.fallback


@pytest.mark.parametrize("decoding", ["auto", "greedy"])
def test_above_the_trained_size_sectors_are_decoded_and_refined(planner, decoding):
    instance = uniform_instance(320, 20)
    result = planner.plan(instance, PlanOptions(decoding=decoding), budget(400.0))
    check(instance, result)
    assert not result.decoding.fallback
    assert result.decoding.sectors == 3


def test_a_parsed_api_request_plans(planner):
    req = RouteRequest.model_validate(
        {
            "base": {"x": 0.0, "y": 0.0},
            "points": [
                {"x": float(x), "y": float(y)}
                for x, y in np.random.default_rng(0).uniform(-4e3, 4e3, (25, 2))
            ],
            "latency_budget_ms": 100,
        }
    )
    parsed = request_to_instance(req)
    check(parsed.instance, planner.plan(parsed.instance, parsed.options, budget(100.0)))


def test_cost_model_predictions_grow_with_size():
    costs = CostModel()
    assert costs.greedy_ms(1, 201) > costs.greedy_ms(1, 101) > costs.greedy_ms(1, 21)


def test_auto_skips_a_model_whose_manifest_says_it_is_behind_clarke_wright(planner, monkeypatch):
    strict = LearnedPlanner(planner.policy, PlannerSettings(policy_gap_limit_pct=0.0, use_value_table=False))
    strict.costs = planner.costs
    instance = uniform_instance(60, 21)
    monkeypatch.delitem(planner.policy.manifest, "held_out", raising=False)  # the run's validation only
    monkeypatch.setitem(
        planner.policy.manifest, "validation", {"greedy_gap_cw_pct": 9.0, "multistart_gap_cw_pct": 4.0}
    )
    behind = strict.plan(instance, PlanOptions(), budget(300.0))
    check(instance, behind)
    # a choice, not a fallback: the model could be used, the manifest says Clarke-Wright is better
    assert not behind.decoding.fallback and behind.decoding.strategy.startswith("clarke-wright")
    assert "+4.0 %" in behind.decoding.reason
    greedy = strict.plan(instance, PlanOptions(decoding="greedy"), budget(300.0))
    assert greedy.decoding.strategy == "greedy"  # explicit strategies still use the model
    monkeypatch.setitem(
        planner.policy.manifest, "validation", {"greedy_gap_cw_pct": 3.0, "multistart_gap_cw_pct": -2.0}
    )
    # 1 s: a multistart search fits whatever this machine's calibrated costs (at 300 ms it
    # did not always on a 2 GHz core, and greedy alone at +3 % is behind: the other gate)
    ahead = strict.plan(instance, PlanOptions(), budget(1000.0))
    assert ahead.decoding.stages[0].name == "greedy", ahead.decoding.reason


def test_auto_skips_greedy_alone_when_its_gap_is_behind_and_no_search_fits(planner, monkeypatch):
    strict = LearnedPlanner(planner.policy, PlannerSettings(policy_gap_limit_pct=0.0, use_value_table=False))
    strict.costs = planner.costs
    instance = uniform_instance(60, 22)
    monkeypatch.delitem(planner.policy.manifest, "held_out", raising=False)
    monkeypatch.setitem(
        planner.policy.manifest, "validation", {"greedy_gap_n50": 9.0, "multistart_gap_n50": -1.0}
    )
    small = strict.plan(instance, PlanOptions(), budget(12.0))  # fits greedy, not multistart on top
    check(instance, small)
    assert not small.decoding.fallback and "greedy gap to Clarke-Wright" in small.decoding.reason
    assert "+9.0 %" in small.decoding.reason
    large = strict.plan(instance, PlanOptions(), budget(2000.0))
    check(instance, large)
    assert not large.decoding.fallback and large.decoding.stages[0].name == "greedy"


def test_auto_gates_the_model_on_the_held_out_set_in_the_requests_range(planner, monkeypatch):
    strict = LearnedPlanner(planner.policy, PlannerSettings(policy_gap_limit_pct=0.0, use_value_table=False))
    strict.costs = planner.costs
    instance = uniform_instance(20, 23)  # a 10 km square, the base at its centre
    range_norm = instance.max_trip_distance_m / instance.depot_distance_m.max()
    figures = {"greedy_gap_n20": 6.0, "multistart_gap_n20": -2.0}
    behind = {"greedy_gap_n20": 11.0, "multistart_gap_n20": 0.5}
    sets = [
        {"name": "trainer", "range_norm_min": 1.0, "range_norm_max": 30.0, "figures": behind},
        {
            "name": "map",
            "range_norm_min": range_norm / 1.5,
            "range_norm_max": range_norm * 1.5,
            "figures": figures,
        },
    ]
    monkeypatch.setitem(planner.policy.manifest, "validation", behind)
    files_sha256 = {name: entry["sha256"] for name, entry in planner.policy.manifest["files"].items()}
    monkeypatch.setitem(planner.policy.manifest, "held_out", {"files_sha256": files_sha256, "sets": sets})
    ahead = strict.plan(instance, PlanOptions(), budget(300.0))
    check(instance, ahead)
    assert not ahead.decoding.fallback and ahead.decoding.stages[0].name == "greedy"
    sets[1]["range_norm_max"] = range_norm / 1.2  # the request now lies only in the trainer's span
    fallback = strict.plan(instance, PlanOptions(), budget(300.0))
    check(instance, fallback)
    reason = fallback.decoding.reason
    assert not fallback.decoding.fallback and "+0.5 %" in reason and "held-out set `trainer`" in reason


def test_what_is_loaded_can_be_frozen_out_of_the_collectors_reach(planner):
    """A full collection walking the loaded model and solvers paused a 10 ms request by
    15-22 ms; the server freezes them after warm-up, so collections only walk newer objects."""
    import gc

    from service.api.planning import freeze_loaded_objects

    assert planner.warmed_up
    freeze_loaded_objects()
    assert gc.get_freeze_count() > 0


def test_a_strategy_the_budget_cannot_fit_is_never_worse_than_greedy(planner):
    """Anytime: multistart over 8 symmetries at n = 150 does not fit 80 ms; greedy runs first
    and the answer is the better complete route of the two, with the reason."""
    instance = uniform_instance(150, 31)
    alone = planner.plan(instance, PlanOptions(decoding="greedy"), budget(5000.0))
    cut = planner.plan(instance, PlanOptions(decoding="multistart", augment=True), budget(80.0))
    check(instance, cut)
    assert mission_time_s(instance, cut.route) <= mission_time_s(instance, alone.route) + 1e-6
    assert [s.name.split(":")[0] for s in cut.decoding.stages][:1] == ["greedy"]
    assert "does not fit multistart" in cut.decoding.reason


def test_a_strategy_that_fits_runs_alone(planner):
    instance = uniform_instance(30, 32)
    result = planner.plan(instance, PlanOptions(decoding="sample", samples=8), budget(5000.0))
    assert [s.name for s in result.decoding.stages] == ["sample:8"]
    assert result.decoding.reason is None
