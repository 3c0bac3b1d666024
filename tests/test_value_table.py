"""The decoding-value table: reading it from a manifest, the band and budget it answers with,
and `auto` choosing by it (a choice is not a fallback; nothing fitting is)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import uniform_instance

from service.core import route_problems
from service.core.features import normalised_trip_range
from service.planning import PlanOptions
from service.planning.learned import LearnedPlanner, PlannerSettings
from service.planning.value_table import CHOICES, CLASSICAL, Band, ChoiceValue, ValueTable, choice_strategy
from service.timing import Budget

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
BUDGETS = (10.0, 50.0, 200.0)


def value(start_gap, *refined) -> ChoiceValue:
    return ChoiceValue(1.0, start_gap, tuple(refined))


def band(n, lo, hi, range_band="", **choices) -> Band:
    return Band(n, lo, hi, 4, {name.replace("_", "-"): v for name, v in choices.items()}, range_band)


def table_with(best: str, n: int = 20, lo: float = 0.5, hi: float = 50.0) -> ValueTable:
    """A table of one band where `best` has the lowest expected gap at every budget."""
    choices = {name: value(5.0, 3.0, 2.0, 1.0) for name in CHOICES}
    choices[best] = value(0.5, 0.3, 0.2, 0.1)
    return ValueTable(BUDGETS, (Band(n, lo, hi, 4, choices),))


def manifest_entry(files_sha256: dict) -> dict:
    return {
        "files_sha256": files_sha256,
        "budgets_ms": list(BUDGETS),
        "bands": [
            {
                "band": "short",
                "n": 50,
                "range_norm_min": 2.0,
                "range_norm_max": 4.0,
                "instances": 4,
                "choices": {
                    "greedy": {"start_ms": 3.0, "start_gap_pct": 9.0, "refined_gap_pct": [None, 2.0, 1.0]}
                },
            }
        ],
    }


def test_a_table_counts_only_for_the_files_it_was_measured_on():
    files = {"encoder.onnx": {"sha256": "aa"}, "decoder.onnx": {"sha256": "bb"}}
    same = {"files": files, "decoding_value": manifest_entry({"encoder.onnx": "aa", "decoder.onnx": "bb"})}
    other = {"files": files, "decoding_value": manifest_entry({"encoder.onnx": "aa", "decoder.onnx": "cc"})}
    table = ValueTable.from_manifest(same)
    assert table is not None and table.budgets_ms == BUDGETS
    assert table.bands[0].choices["greedy"] == ChoiceValue(3.0, 9.0, (None, 2.0, 1.0))
    assert ValueTable.from_manifest(other) is None
    assert ValueTable.from_manifest({"files": files}) is None


def test_the_band_is_the_nearest_range_band_then_the_nearest_size():
    bands = (
        band(20, 2.0, 3.5, "short", greedy=value(1.0)),
        band(100, 2.5, 4.0, "short", greedy=value(2.0)),  # its span alone would not hold R/s 3.0
        band(20, 8.0, 14.0, "long", greedy=value(3.0)),
        band(200, 8.0, 14.0, "long", greedy=value(4.0)),
    )
    table = ValueTable(BUDGETS, bands)
    assert table.band_for(30, 3.0) is bands[0]  # inside the span, n 30 nearer 20 than 100 (log)
    assert table.band_for(60, 3.0) is bands[1]  # log 60 is nearer log 100 than log 20
    assert table.band_for(60, 2.2) is bands[1]  # the range band's span is that of all its sizes
    assert table.band_for(150, 20.0) is bands[3]  # above every span: the nearest one
    assert table.band_for(20, 5.0) is bands[0]  # log 5 is nearer log 4 than log 8
    assert table.band_for(20, 6.0) is bands[2]  # log 6 is nearer log 8 than log 4


def test_the_expected_gap_is_read_at_the_largest_budget_not_above_the_request():
    table = ValueTable(BUDGETS, (band(20, 2.0, 4.0, greedy=value(9.0, None, 2.0, 1.0)),))
    b = table.bands[0]
    assert table.expected(b, "greedy", 5.0, True) is None  # below every budget: the smallest's (null)
    assert table.expected(b, "greedy", 10.0, True) is None  # did not fit at 10 ms
    assert table.expected(b, "greedy", 120.0, True).gap_pct == 2.0  # the 50 ms figure
    assert table.expected(b, "greedy", 5000.0, True).gap_pct == 1.0
    assert table.expected(b, "greedy", 10.0, False).gap_pct == 9.0  # unrefined: the start's gap
    assert table.expected(b, "beam-4", 200.0, True) is None  # not measured


def test_every_choice_names_a_strategy():
    assert choice_strategy(CLASSICAL) is None
    assert {choice_strategy(c).name for c in CHOICES if c != CLASSICAL} == {
        "greedy",
        "multistart",
        "sample",
        "beam",
    }
    with pytest.raises(ValueError, match="unknown decoding choice"):
        choice_strategy("beam-3")


@pytest.fixture(scope="module")
def planner() -> LearnedPlanner:
    planner = LearnedPlanner.load(MODEL_DIR, threads=1, settings=PlannerSettings(policy_gap_limit_pct=None))
    planner.warm_up()
    return planner


@pytest.fixture
def instance():
    found = uniform_instance(20, seed=3)
    assert 0.5 < normalised_trip_range(found) < 50.0
    return found


def planned_with(planner, table: ValueTable, instance, budget_ms: float):
    """`auto`'s plan with `table` in place of the manifest's."""
    planner.value_table = table
    try:
        return planner.plan(instance, PlanOptions(), Budget.start(budget_ms))
    finally:
        planner.value_table = ValueTable.from_manifest(planner.policy.manifest)


def test_auto_runs_the_choice_the_table_expects_best(planner, instance):
    result = planned_with(planner, table_with("multistart"), instance, 200.0)
    assert route_problems(instance, result.route) == []
    report = result.decoding
    assert report.fallback is False
    assert report.stages[0].name.startswith("multistart")
    assert "decoding-value table" in report.reason and "multistart expected +0.10 %" in report.reason


def test_classical_chosen_by_the_table_is_a_choice_not_a_fallback(planner, instance):
    result = planned_with(planner, table_with(CLASSICAL), instance, 200.0)
    assert route_problems(instance, result.route) == []
    assert result.decoding.fallback is False
    assert result.decoding.strategy.startswith("clarke-wright")
    assert "classical expected +0.10 %" in result.decoding.reason


def test_a_budget_that_fits_no_decoding_is_a_fallback(planner, instance):
    result = planned_with(planner, table_with("multistart-x8"), instance, 1.0)
    assert route_problems(instance, result.route) == []
    assert result.decoding.fallback is True
    assert "fits none of the policy's decodings" in result.decoding.fallback_reason
