"""The decoding-value table: reading it from a manifest, the band and budget it answers with,
and `auto` choosing by it (a choice is not a fallback; nothing fitting is)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from conftest import uniform_instance

from benchmarks.decoding_value import rebuild, table_entry
from service.core import route_problems
from service.core.features import normalised_trip_range
from service.planning import PlanOptions
from service.planning.learned import LearnedPlanner, PlannerSettings
from service.planning.value_table import (
    CHOICES,
    CLASSICAL,
    Band,
    ChoiceValue,
    Expected,
    ValueTable,
    choice_strategy,
    pick,
)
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


def expected(choice, gap, se=0.0) -> Expected:
    return Expected(choice, gap, "50 ms", se)


def test_a_policy_choice_is_picked_only_when_its_lead_exceeds_its_standard_error():
    classical = expected(CLASSICAL, 2.0)
    inside = expected("greedy", 1.5, se=0.6)  # lead 0.5 <= 0.6
    outside = expected("beam-4", 1.8, se=0.1)  # lead 0.2 > 0.1
    assert pick([classical, inside]) == (classical, [inside])
    assert pick([classical, inside, outside]) == (outside, [inside])  # the lower mean is noise
    assert pick([classical, expected("greedy", 1.5, se=0.4)])[0].choice == "greedy"
    assert pick([classical, expected("greedy", 2.0)]) == (classical, [])  # a tie keeps classical
    assert pick([inside, outside]) == (inside, [])  # classical not fitting: the lowest mean


def test_the_table_reads_each_choices_standard_error_at_the_budget_it_reads():
    greedy = ChoiceValue(1.0, 9.0, (None, 2.0, 1.0), 0.7, (None, 0.3, 0.05))
    table = ValueTable(BUDGETS, (band(20, 2.0, 4.0, greedy=greedy, classical=value(9.0, 5.0, 3.0, 2.0)),))
    b = table.bands[0]
    assert table.expected(b, "greedy", 60.0, True) == Expected("greedy", 2.0, "50 ms", 0.3)
    assert table.expected(b, "greedy", 500.0, True).lead_se_pct == 0.05
    assert table.expected(b, "greedy", 10.0, False).lead_se_pct == 0.7
    assert table.expected(b, "classical", 60.0, True).lead_se_pct == 0.0  # recorded without one


def raw_row(instance, choice, budget, gap) -> dict:
    return dict(
        band="short", n=20, instance=instance, range_norm=3.0, choice=choice, budget=budget,
        wall_ms=1.0, mission_s=100.0 + gap, strategy="", decode_ms="", decode_mission_s="",
        gap_pct=gap, decode_gap_pct="",
    )  # fmt: skip


def test_the_entry_stores_the_standard_error_of_each_lead_over_classical():
    rows = []
    for instance, classical_gap, greedy_gap in (("a", 1.0, 0.0), ("b", 3.0, 0.0)):
        for label in ("start", "50"):
            rows.append(raw_row(instance, CLASSICAL, label, classical_gap))
            rows.append(raw_row(instance, "greedy", label, greedy_gap))
    entry = table_entry(rows, (50,), {}, "test")
    choices = entry["bands"][0]["choices"]
    # leads 1 and 3: standard deviation sqrt(2), over sqrt(2) instances
    assert choices["greedy"]["refined_lead_se_pct"] == [1.0]
    assert choices["greedy"]["start_lead_se_pct"] == 1.0
    assert choices["greedy"]["refined_gap_pct"] == [0.0]
    assert choices[CLASSICAL]["refined_lead_se_pct"] == [None]
    assert choices["beam-4"]["refined_lead_se_pct"] == [None]  # not measured


def test_a_rebuilt_table_keeps_the_runs_figures_and_header(tmp_path):
    rows = []
    for instance, classical_s, greedy_s in (("a", 101.0, 100.0), ("b", 103.0, 100.0)):
        for label in ("start", "50"):
            rows.append(raw_row(instance, CLASSICAL, label, 0.0) | {"mission_s": classical_s})
            rows.append(raw_row(instance, "greedy", label, 0.0) | {"mission_s": greedy_s})
    with (tmp_path / "raw.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    entry = table_entry(rows, (50,), {"encoder.onnx": "aa"}, "the command", "2026-01-01T00:00:00Z")
    (tmp_path / "table.json").write_text(json.dumps(entry))
    (tmp_path / "results.md").write_text("# run\n\n- date: then\n\n**old picks**\n")
    rebuild(tmp_path)
    rebuilt = json.loads((tmp_path / "table.json").read_text())
    assert rebuilt["command"] == "the command" and rebuilt["measured_at"] == "2026-01-01T00:00:00Z"
    greedy = rebuilt["bands"][0]["choices"]["greedy"]
    assert greedy["refined_gap_pct"] == [0.0]  # the gaps recomputed from the missions
    assert rebuilt["bands"][0]["choices"][CLASSICAL]["refined_gap_pct"] == [2.0]  # 1 % and 3 %
    assert greedy["refined_lead_se_pct"] == [1.0]
    markdown = (tmp_path / "results.md").read_text()
    assert markdown.startswith("# run\n\n- date: then\n- table rebuilt from raw.csv")
    assert "old picks" not in markdown and "greedy 0.00 vs 2.00 (+2.00)" in markdown


def test_auto_passes_over_a_policy_choice_whose_lead_is_within_its_noise(planner, instance):
    choices = {name: value(5.0, 3.0, 2.0, 1.0) for name in CHOICES}
    choices["multistart"] = ChoiceValue(1.0, 4.0, (2.5, 1.5, 0.5), 0.1, (0.9, 0.9, 0.9))
    table = ValueTable(BUDGETS, (Band(20, 0.5, 50.0, 4, choices),))
    result = planned_with(planner, table, instance, 200.0)
    assert route_problems(instance, result.route) == []
    assert result.decoding.fallback is False and result.decoding.strategy.startswith("clarke-wright")
    assert (
        "passed over, a lead within its standard error: multistart +0.50 ± 0.90 %" in result.decoding.reason
    )
