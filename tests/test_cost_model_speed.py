"""The cost model's speed: CPU times observed in plans over the warm-up fit's, followed plan by
plan, so that a fit that came out slow (or fast) is corrected by the plans that follow it."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from service.core.instance import Instance
from service.inference.decoding import DecodeContext, Greedy
from service.inference.problems import RoutingBatch
from service.planning.auto import decode_stage
from service.planning.costs import CostModel
from service.planning.learned import LearnedPlanner
from service.planning.options import PlanOptions
from service.timing import TIMING, Budget

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
SPEED = TIMING.cost_model_speed
# encoder 1 + 0.01 rows nodes ms, a step 0.05 + 0.0001 rows nodes ms, Clarke-Wright 0.01 n ms
FIT = CostModel(encoder=(1.0, 0.01, 0.0), step=(0.05, 1e-4), clarke_wright=(0.01, 1.0), calibrated=True)


def test_a_run_moves_the_speed_a_weight_of_the_way_in_logarithms_and_scales_every_prediction():
    costs = replace(FIT)
    greedy, cw, encoder = costs.greedy_ms(1, 101), costs.cw_ms(100), costs.encoder_ms(1, 101)
    costs.observe_clarke_wright(100, 2.0)  # fitted 1 ms, took 2: twice as slow as the fit
    assert costs.speed == pytest.approx(2.0**SPEED.weight) and costs.speed_observations == 1
    for predicted, before in ((costs.greedy_ms(1, 101), greedy), (costs.cw_ms(100), cw)):
        assert predicted == pytest.approx(before * 2.0**SPEED.weight)
    assert costs.encoder_ms(1, 101) == pytest.approx(encoder * 2.0**SPEED.weight)
    assert costs.scale == pytest.approx(costs.pace * costs.speed)


def test_a_greedy_decode_is_compared_with_the_fit_for_its_own_number_of_steps():
    costs = replace(FIT)
    # 101 nodes, 110 steps: fitted 1 + 1.01 + 110 * (0.05 + 0.0101) = 8.621 ms
    costs.observe_greedy(101, 110, 8.621 / 2.0)  # half the fit's time
    assert math.log(costs.speed) == pytest.approx(SPEED.weight * math.log(0.5))


def test_short_runs_are_ignored_and_the_speed_is_bounded():
    costs = replace(FIT)
    small = int(0.5 * SPEED.min_fitted_ms / 0.01)  # Clarke-Wright fitted at half the threshold
    costs.observe_clarke_wright(small, 100.0)
    costs.observe_clarke_wright(100, 0.0)
    assert costs.speed == 1.0 and costs.speed_observations == 0
    for _ in range(200):
        costs.observe_clarke_wright(100, 1000.0)  # 1000x: taken as the bound
    assert costs.speed == pytest.approx(SPEED.max)
    for _ in range(200):
        costs.observe_clarke_wright(100, 1e-6)
    assert costs.speed == pytest.approx(SPEED.min)


@pytest.fixture(scope="module")
def planner() -> LearnedPlanner:
    planner = LearnedPlanner.load(MODEL_DIR, threads=1)
    planner.warm_up()
    return planner


def test_a_plans_greedy_decode_and_clarke_wright_are_observed(planner):
    kept = planner.costs
    planner.costs = replace(kept, speed=1.0, speed_observations=0)
    try:
        instance = Instance.build([0.0, 0.0], np.random.default_rng(3).uniform(-3000.0, 3000.0, (100, 2)))
        stages: list = []
        context = DecodeContext(planner.policy, RoutingBatch.whole(instance))
        decode_stage(planner, context, Greedy(), float("inf"), stages)
        assert planner.costs.speed_observations == 1 and stages[0].name == "greedy:1"
        assert SPEED.min < planner.costs.speed < SPEED.max
        # Clarke-Wright alone, at a size whose fit is well above `min_fitted_ms` on any machine
        large = Instance.build([0.0, 0.0], np.random.default_rng(4).uniform(-3000.0, 3000.0, (400, 2)))
        assert planner.costs._cw_fitted_ms(400) >= 2 * SPEED.min_fitted_ms
        planner.fallback(large, Budget.start(5.0), False, "a test")
        assert planner.costs.speed_observations == 2
    finally:
        planner.costs = kept


def test_a_fit_that_came_out_too_slow_does_not_keep_the_policy_out(planner):
    """The warm-up fit scaled so that greedy and Clarke-Wright are predicted at 1.25 times what a
    60 ms budget at n = 100 (2 GHz Xeon) lets them have (a start-up beside other work): the first answers
    are fallbacks ("predicted not to fit"), and their Clarke-Wright runs bring the speed down
    until the model may be used again (an answer that is not a fallback)."""
    kept = planner.costs
    honest = replace(kept, pace=1.0, speed=1.0)
    rng = np.random.default_rng(8)
    instances = [Instance.build([0.0, 0.0], rng.uniform(-3000.0, 3000.0, (100, 2))) for _ in range(16)]
    nodes = RoutingBatch.whole(instances[0]).n_nodes
    need_ms = TIMING.prediction_safety * (honest.greedy_ms(1, nodes) + honest.cw_ms(100))

    def limit_ms(budget_ms: float) -> float:  # what auto lets greedy have
        return planner.settings.max_greedy_share * (budget_ms - TIMING.plan_reserve_ms(100, budget_ms))

    budget_ms = 60.0  # the value table's 50 ms column; longer on a machine slower than this one's
    while need_ms > 0.5 * limit_ms(budget_ms):  # the honest fit fits with room to spare
        budget_ms *= 1.25
    factor = 1.25 * limit_ms(budget_ms) / need_ms  # 2.5 or more
    e0, e1, e2 = kept.encoder
    slow = replace(
        honest,
        encoder=(factor * e0, factor * e1, factor * e2),
        step=(factor * kept.step[0], factor * kept.step[1]),
        clarke_wright=(factor * kept.clarke_wright[0], kept.clarke_wright[1]),
        speed_observations=0,
    )
    slow.observe = lambda wall_ms, cpu_ms: None  # the pace stays 1: this test is about the speed
    planner.costs = slow
    try:
        reasons, speeds = [], []  # each plan's fallback reason, and the speed it was planned with
        for instance in instances:
            speeds.append(slow.speed)
            decoding = planner.plan(instance, PlanOptions(), Budget.start(budget_ms)).decoding
            reasons.append(decoding.fallback_reason)
            if not decoding.fallback:
                break
    finally:
        planner.costs = kept
    assert "predicted not to fit" in reasons[0] and reasons[-1] is None, (reasons, speeds)
    assert speeds[0] == 1.0 and speeds[-1] < 0.8, speeds  # 1 / 1.25, from about 1 / factor
