"""The cost model keeps pace with the machine: predictions are CPU-time fits times the share
of a core the planning thread gets, followed plan by plan."""

import math
import multiprocessing
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from service.core.instance import Instance
from service.planning.costs import CostModel
from service.planning.learned import LearnedPlanner, PlannerSettings
from service.planning.options import PlanOptions
from service.timing import TIMING, Budget

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"
# c0 * n^c1 with c0 = 0.01, c1 = 1: 1 ms at n = 100, 10 ms at n = 1000
LINEAR = CostModel(clarke_wright=(0.01, 1.0), calibrated=True)
WEIGHT = TIMING.cost_model_pace.weight


def test_clarke_wright_fit_is_a_power_of_n():
    assert LINEAR.cw_ms(100) == pytest.approx(1.0)
    assert LINEAR.cw_ms(1000) == pytest.approx(10.0)
    costs = CostModel(clarke_wright=(0.002, 1.25))
    assert costs.cw_ms(1000) == pytest.approx(0.002 * 1000**1.25)  # 11.2 ms


def test_one_plan_moves_the_pace_a_weight_of_the_way_in_logarithms():
    costs = replace(LINEAR)
    before = costs.greedy_ms(1, 101)
    costs.observe(8.0, 8.0)  # the thread had the core: no change
    assert costs.pace == pytest.approx(1.0) and costs.observations == 1
    costs.observe(20.0, 10.0)  # half the core
    assert costs.pace == pytest.approx(2.0**WEIGHT)  # 1.149 with weight 0.2
    assert costs.greedy_ms(1, 101) == pytest.approx(before * 2.0**WEIGHT)
    assert costs.cw_ms(100) == pytest.approx(2.0**WEIGHT)
    assert costs.encoder_ms(1, 101) == pytest.approx(
        2.0**WEIGHT * (costs.encoder[0] + costs.encoder[1] * 101 + costs.encoder[2] * 101**2)
    )
    assert costs.step_ms(0, 101) == pytest.approx(costs.step[0] * 2.0**WEIGHT)
    assert costs.step_ms(1, 101) - costs.step_ms(0, 101) == pytest.approx(costs.step[1] * 101 * 2.0**WEIGHT)


def test_a_steady_share_is_reached_geometrically():
    costs = replace(LINEAR, pace=2.0)  # calibrated beside a competing process
    for k in range(1, 31):
        costs.observe(10.0, 10.0)  # then alone
        assert math.log(costs.pace) == pytest.approx((1.0 - WEIGHT) ** k * math.log(2.0))
    assert costs.pace == pytest.approx(1.0, abs=0.01)


def test_short_plans_are_ignored_and_the_pace_is_bounded():
    settings = TIMING.cost_model_pace
    costs = replace(LINEAR)
    costs.observe(5.0, 0.5 * settings.min_cpu_ms)  # too little CPU time to tell
    costs.observe(5.0, 0.0)
    assert costs.pace == 1.0 and costs.observations == 0
    costs.observe(1000.0, 1.0)  # 1000x: taken as the bound
    assert costs.pace == pytest.approx(settings.max**WEIGHT)
    for _ in range(200):
        costs.observe(1000.0, 1.0)
    assert costs.pace == pytest.approx(settings.max)


@pytest.fixture(scope="module")
def planner() -> LearnedPlanner:
    planner = LearnedPlanner.load(MODEL_DIR, threads=1, settings=PlannerSettings(use_value_table=False))
    planner.warm_up()
    return planner


def test_warm_up_fits_cpu_times_and_starts_the_pace_from_its_own_share(planner):
    costs = planner.costs
    assert costs.calibrated and 0.8 < costs.pace < 8.0  # about 1.0 on an idle core
    c0, c1 = costs.clarke_wright
    assert c0 > 0.0 and 0.5 < c1 < 2.5  # about 1.2-1.4 on a 2 GHz Xeon


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def test_plans_measure_the_share_of_the_core_they_get(planner):
    """Alone, a plan's wall time is about its CPU time; beside two spinning processes a core,
    wall time is well above it (each process gets about 0.4 of a core; measured 1.47-2.1x on this
    2-vCPU VM, so the test asks for 1.25x)."""
    rng = np.random.default_rng(24)

    def plan_pace(plans: int) -> float:
        costs = replace(planner.costs, pace=1.0, observations=0)
        planner.costs, kept = costs, planner.costs
        try:
            for _ in range(plans):
                instance = Instance.build([0.0, 0.0], rng.uniform(-5000.0, 5000.0, (60, 2)))
                planner.plan(instance, PlanOptions(), Budget.start(20.0))
        finally:
            planner.costs = kept
        assert costs.observations == plans
        return costs.pace

    stop = multiprocessing.Event()
    spinners = [
        multiprocessing.Process(target=_spin, args=(stop,)) for _ in range(2 * multiprocessing.cpu_count())
    ]
    for process in spinners:
        process.start()
    try:
        time.sleep(0.3)
        shared = plan_pace(20)
    finally:
        stop.set()
        for process in spinners:
            process.join()
    alone = plan_pace(20)
    assert alone < 1.3 and shared > 1.25 * alone, (alone, shared)
