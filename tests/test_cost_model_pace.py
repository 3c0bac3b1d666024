"""The cost model keeps pace with the machine: plans' Clarke-Wright runs move its predictions."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from service.core.instance import Instance
from service.planning.costs import CostModel
from service.planning.learned import LearnedPlanner, PlannerSettings
from service.planning.options import PlanOptions
from service.planning.result import Stage
from service.timing import TIMING, Budget

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"

# c0 * n^c1 with c0 = 0.01, c1 = 1: 1 ms at n = 100, 10 ms at n = 1000
LINEAR = CostModel(clarke_wright=(0.01, 1.0), calibrated=True)
WEIGHT = TIMING.cost_model_pace.weight


def cw(ms: float) -> list[Stage]:
    return [Stage("greedy:1", 3.0, 100.0), Stage("clarke-wright", ms, 90.0), Stage("refine", 5.0, 80.0)]


def test_clarke_wright_fit_is_a_power_of_n():
    assert LINEAR.cw_ms(100) == pytest.approx(1.0)
    assert LINEAR.cw_ms(1000) == pytest.approx(10.0)
    costs = CostModel(clarke_wright=(0.002, 1.25))
    assert costs.cw_ms(1000) == pytest.approx(0.002 * 1000**1.25)  # 11.2 ms


def test_one_observation_moves_the_pace_a_weight_of_the_way_in_logarithms():
    costs = replace(LINEAR)
    before = costs.greedy_ms(1, 101)
    costs.observe(cw(2.0), 200)  # fitted 2 ms, observed 2 ms: no change
    assert costs.pace == pytest.approx(1.0) and costs.observations == 1
    costs.observe(cw(2.0), 100)  # fitted 1 ms, twice as slow
    assert costs.pace == pytest.approx(2.0**WEIGHT)  # 1.149 with weight 0.2
    assert costs.greedy_ms(1, 101) == pytest.approx(before * 2.0**WEIGHT)
    assert costs.cw_ms(100) == pytest.approx(2.0**WEIGHT)
    assert costs.step_fixed_ms() == pytest.approx(costs.step[0] * 2.0**WEIGHT)


def test_a_steady_ratio_is_reached_geometrically():
    costs = replace(LINEAR)
    for k in range(1, 31):
        costs.observe(cw(0.5), 100)  # half the fitted time
        assert math.log(costs.pace) == pytest.approx((1.0 - (1.0 - WEIGHT) ** k) * math.log(0.5))
    assert costs.pace == pytest.approx(0.5, rel=0.01)


def test_short_runs_missing_stages_and_outliers_are_bounded_or_ignored():
    settings = TIMING.cost_model_pace
    costs = replace(LINEAR)
    costs.observe(cw(0.5), 20)  # fitted 0.2 ms: below min_predicted_ms, not counted
    costs.observe([Stage("greedy:1", 9.0, 100.0)], 500)  # no Clarke-Wright stage
    costs.observe(cw(0.0), 500)
    assert costs.pace == 1.0 and costs.observations == 0
    costs.observe(cw(1000.0), 100)  # 1000x: taken as max_step
    assert costs.pace == pytest.approx(settings.max_step**WEIGHT)
    for _ in range(200):
        costs.observe(cw(1000.0), 100)
    assert costs.pace == pytest.approx(settings.max)


def test_rebase_scales_the_fit_by_the_geometric_mean():
    costs = replace(LINEAR)
    costs.rebase_clarke_wright([2.0, 0.5, 4.0])  # geometric mean 1.587
    assert costs.cw_ms(100) == pytest.approx(4.0 ** (1 / 3))
    costs.rebase_clarke_wright([])
    assert costs.cw_ms(100) == pytest.approx(4.0 ** (1 / 3))


@pytest.fixture(scope="module")
def planner() -> LearnedPlanner:
    planner = LearnedPlanner.load(MODEL_DIR, threads=1, settings=PlannerSettings(use_value_table=False))
    planner.warm_up()
    return planner


def test_warm_up_starts_the_pace_at_one_with_a_positive_power_fit(planner):
    costs = planner.costs
    assert costs.pace == 1.0 and costs.observations == 0
    c0, c1 = costs.clarke_wright
    assert c0 > 0.0 and 0.5 < c1 < 2.5  # about 1.2-1.4 on a 2 GHz Xeon


def test_a_model_calibrated_under_load_comes_back_to_the_machine(planner):
    """A warm-up on a machine three times slower than now (as on a busy start): the plans'
    own Clarke-Wright runs bring the predictions back within 1.5x of the calibration."""
    calibrated = planner.costs
    slow = replace(
        calibrated,
        encoder=tuple(3.0 * e for e in calibrated.encoder),
        step=tuple(3.0 * s for s in calibrated.step),
        clarke_wright=(3.0 * calibrated.clarke_wright[0], calibrated.clarke_wright[1]),
        pace=1.0,
        observations=0,
    )
    planner.costs = slow
    try:
        rng = np.random.default_rng(24)
        for _ in range(20):
            instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (150, 2)))
            planner.plan(instance, PlanOptions(), Budget.start(60.0))
        assert slow.observations == 20
        assert 1.0 / 3.0 / 1.5 < slow.pace < 1.0 / 3.0 * 1.5
        ratio = slow.greedy_ms(1, 151) / calibrated.greedy_ms(1, 151)
        assert 1.0 / 1.5 < ratio < 1.5
    finally:
        planner.costs = calibrated
