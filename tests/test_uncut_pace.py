"""PyVRP's uncut steps (set-up, one exhaustive pass) are predicted at this machine's pace: their
wall times over the timing model's predictions, followed step by step and decaying without
observations, so that a slow machine does not run them past the budget."""

import math
import time

import numpy as np
import pytest

import service.solvers.pyvrp_adapter as pyvrp_adapter
import service.solvers.refine as refine_module
from service.core.instance import Instance
from service.solvers.clarke_wright import clarke_wright_trips
from service.solvers.uncut_pace import UncutPace, pass_predicted_s, setup_predicted_s
from service.timing import TIMING

SETTINGS = TIMING.pyvrp_uncut_pace


@pytest.fixture
def pace(fresh_uncut_pace) -> UncutPace:
    """The process's pace, reset for this test (conftest's `fresh_uncut_pace`)."""
    return fresh_uncut_pace


def test_a_slow_step_moves_the_pace_a_weight_of_the_way_and_a_fast_one_keeps_the_margin():
    pace = UncutPace()
    pace.observe(0.100, 0.050)  # twice the prediction
    assert pace.pace == pytest.approx(2.0**SETTINGS.weight, rel=1e-3) and pace.observations == 1
    pace = UncutPace()
    pace.observe(0.010, 0.050)  # faster than predicted: the prediction's margin is kept
    assert pace.pace == 1.0 and pace.observations == 1
    pace.observe(1.0, 0.5 * SETTINGS.min_predicted_ms / 1000.0)  # too short a prediction to tell
    assert pace.observations == 1
    for _ in range(50):
        pace.observe(100.0, 0.010)
    assert pace.pace == pytest.approx(SETTINGS.max, rel=1e-3)


def test_without_observations_the_pace_decays_towards_one_by_its_half_life():
    pace = UncutPace(observed_pace=4.0)
    pace.observed_at = time.monotonic() - SETTINGS.half_life_s
    assert pace.pace == pytest.approx(2.0, rel=1e-3)  # log(4) halved
    pace.observed_at = time.monotonic() - 2 * SETTINGS.half_life_s
    assert pace.pace == pytest.approx(math.sqrt(2.0), rel=1e-3)


def test_after_observations_it_decays_towards_the_lowest_pace_observed():
    pace = UncutPace()
    pace.observe(0.1125, 0.050)  # 2.25 times the prediction: the pace moves half-way, to 1.5
    assert pace.pace == pytest.approx(1.5, rel=1e-3)
    for _ in range(50):
        pace.observe(100.0, 0.010)  # then far slower: up to the bound, 4
    pace.observed_at = time.monotonic() - SETTINGS.half_life_s
    assert pace.pace == pytest.approx(1.5 * math.sqrt(4.0 / 1.5), rel=1e-3)  # log(4 / 1.5) halved
    pace.observed_at = time.monotonic() - 100 * SETTINGS.half_life_s
    assert pace.pace == pytest.approx(1.5, rel=1e-3)  # never below what was seen


def test_the_pass_is_predicted_per_point_and_trip():
    per = TIMING.pyvrp_pass_first_per_point_trip_ms[50]  # 0.014 ms
    assert pass_predicted_s(1000, 17, 50) == pytest.approx(per * 1000 * 17 / 1000.0)  # 238 ms
    assert pass_predicted_s(1000, 17, 50) == pytest.approx(2.0 * pass_predicted_s(500, 17, 50))
    assert pass_predicted_s(1000, 17, 50) == pytest.approx(17 / 11 * pass_predicted_s(1000, 11, 50))
    with pytest.raises(ValueError, match="no pass time measured for 13 neighbours"):
        pass_predicted_s(1000, 17, 13)


def test_the_pass_is_measured_for_pyvrps_own_neighbourhood():
    """The pass-first step sets PyVRP up over a size the timing model lists, and PyVRP's
    default (`pyvrp_adapter.NUM_NEIGHBOURS`) must be one of them: changing that default
    without measuring its pass would leave pass-first on the old size."""
    assert pyvrp_adapter.NUM_NEIGHBOURS in TIMING.pyvrp_pass_first_per_point_trip_ms
    assert max(TIMING.pyvrp_pass_first_per_point_trip_ms) == pyvrp_adapter.NUM_NEIGHBOURS


def test_the_predictions_that_decide_pass_first_scale_with_the_pace(pace):
    n = 1000
    instance = Instance.build([0.0, 0.0], np.random.default_rng(0).uniform(-5000.0, 5000.0, (n, 2)))
    trips = len(clarke_wright_trips(instance))
    predicted_s = setup_predicted_s(n) + pass_predicted_s(n, trips, 50)  # 51 + 0.014 x n x trips ms
    # a deadline where the prediction fits its share with 20 % to spare
    left_s = 1.2 * predicted_s / TIMING.pyvrp_pass_first_share
    deadline = time.perf_counter() + left_s + TIMING.pyvrp_overrun.s(n)
    assert refine_module.pyvrp_pass_first_neighbours(instance, deadline, trips) == 50
    assert refine_module.pyvrp_setup_s(n) == pytest.approx(setup_predicted_s(n))
    pace.observed_pace = 1.5  # the set-ups and passes have run 1.5 times their predictions
    assert refine_module.pyvrp_setup_s(n) == pytest.approx(1.5 * setup_predicted_s(n), rel=1e-3)
    assert refine_module.pyvrp_pass_first_neighbours(instance, deadline, trips) is None


def test_the_widest_measured_neighbourhood_that_fits_is_passed(pace, monkeypatch):
    """With a second, narrower neighbourhood measured at half the time per point and trip, a
    deadline that fits its pass but not the wide one's chooses it, and refine builds PyVRP's
    set-up over it; a deadline that fits neither leaves our search first."""
    n = 1000
    instance = Instance.build([0.0, 0.0], np.random.default_rng(0).uniform(-5000.0, 5000.0, (n, 2)))
    trips = clarke_wright_trips(instance)
    wide = TIMING.pyvrp_pass_first_per_point_trip_ms[50]
    monkeypatch.setitem(TIMING.pyvrp_pass_first_per_point_trip_ms, 20, wide / 2.0)
    narrow_s = setup_predicted_s(n) + pass_predicted_s(n, len(trips), 20)
    wide_s = setup_predicted_s(n) + pass_predicted_s(n, len(trips), 50)
    left_s = (narrow_s + wide_s) / 2.0 / TIMING.pyvrp_pass_first_share  # between the two
    deadline = time.perf_counter() + left_s + TIMING.pyvrp_overrun.s(n)
    assert refine_module.pyvrp_pass_first_neighbours(instance, deadline, len(trips)) == 20
    far = time.perf_counter() + 2.0 * wide_s / TIMING.pyvrp_pass_first_share + TIMING.pyvrp_overrun.s(n)
    assert refine_module.pyvrp_pass_first_neighbours(instance, far, len(trips)) == 50
    near = time.perf_counter() + 0.5 * narrow_s / TIMING.pyvrp_pass_first_share
    assert refine_module.pyvrp_pass_first_neighbours(instance, near, len(trips)) is None

    built = []
    real_setup = pyvrp_adapter.pyvrp_setup

    def spy(inst, seed=0, num_neighbours=pyvrp_adapter.NUM_NEIGHBOURS):
        built.append(num_neighbours)
        return real_setup(inst, seed, num_neighbours)

    monkeypatch.setattr(pyvrp_adapter, "pyvrp_setup", spy)
    monkeypatch.setattr(refine_module, "pyvrp_pass_first_neighbours", lambda *args: 20)
    refine_module.refine(instance, trips, time.perf_counter() + 0.3)
    assert built[:1] == [20]


def test_a_setup_and_a_pass_are_observed(pace):
    n = 300
    instance = Instance.build([0.0, 0.0], np.random.default_rng(1).uniform(-5000.0, 5000.0, (n, 2)))
    refine_module.warm_up_uncut_steps(instance)
    assert pace.observations == 2 and pace.pace >= 1.0


def test_a_slow_setup_stops_being_run_past_the_deadline(pace, monkeypatch):
    """PyVRP's set-up made about four times as slow as predicted (a slow machine): the first
    refinement at n = 1000 and 200 ms runs it past its deadline; once the pace has seen it,
    PyVRP's uncut steps are predicted not to fit, and the deadline holds."""
    n = 1000
    instance = Instance.build([0.0, 0.0], np.random.default_rng(2).uniform(-5000.0, 5000.0, (n, 2)))
    trips = clarke_wright_trips(instance)
    real_problem_data = pyvrp_adapter.problem_data

    def slow_problem_data(inst, *args, **kwargs):
        time.sleep(3.0 * setup_predicted_s(inst.n_points))
        return real_problem_data(inst, *args, **kwargs)

    monkeypatch.setattr(pyvrp_adapter, "problem_data", slow_problem_data)
    # the pass predicted at 80 ms, about what it takes here (centre base, 11 trips), so that the
    # first refinement begins with PyVRP's set-up and pass: with the timing model's 154 ms it
    # began with our search, and whether PyVRP then set up in that run or the next depended on
    # how long our search took (2 of 8 runs failed)
    monkeypatch.setattr(refine_module, "pass_predicted_s", lambda n_points, n_trips, num_neighbours: 0.080)
    late_ms = []
    for _ in range(3):
        deadline = time.perf_counter() + 0.2
        refine_module.refine(instance, trips, deadline)
        late_ms.append((time.perf_counter() - deadline) * 1000.0)
    assert late_ms[0] > 10.0, late_ms  # the slow set-up did run past it
    # within what the planner keeps back for a plan's own overrun (9.5 ms at n = 1000)
    assert late_ms[-1] < TIMING.plan_overrun.ms(n), (late_ms, pace.pace)
    assert pace.pace > 1.3, pace.pace  # the set-up about 4x, the pass about 1x its prediction
