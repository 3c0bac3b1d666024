"""PROBLEM.md section 6: a start state (position, charge, committed points) and task hover times."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from service.core import ChargerParams, Instance, InstanceError, route_problems
from service.core.evaluate import InfeasibleRouteError, evaluate_route
from service.core.start import StartState
from service.core.trips import order_trips, route_to_trips, trips_mission_time_s, trips_to_route

P_FLY_W = 62.48247238814453  # P(10 m/s)
P_HOVER_W = 82.45116  # P(0)
E_FULL_J = 157680.0


def worked_vector() -> Instance:
    """Start 3 km east of the base with soc 0.5; one point at (3000, 4000) with a 60 s hover."""
    return Instance.build(
        [0.0, 0.0], [[3000.0, 4000.0]], hover_s=[60.0], start=StartState.at(3000.0, 0.0, 0.5)
    )


def test_the_worked_vector_must_go_home_first():
    instance = worked_vector()
    # [-1, 1, 0]: 9000 m (56 234.2 J) + 60 s hover (4 947.1 J) > (0.5 - 0.2) E_full = 47 304 J
    problems = route_problems(instance, [-1, 1, 0])
    assert any("longer than the safe range" in p for p in problems)
    evaluation = evaluate_route(instance, [-1, 0, 1, 0])
    assert evaluation.flight_time_s == pytest.approx(1300.0)
    assert evaluation.task_hover_time_s == 60.0
    assert evaluation.hover_charge_time_s == pytest.approx(0.0, abs=0.1)  # the paper charger: ~0.1 s
    assert evaluation.mission_time_s == pytest.approx(1360.0, abs=0.1)
    assert evaluation.legs.from_node[0] == -1
    # the first trip departs with half a battery; the approach harvest fills it on the way in
    assert_allclose(evaluation.legs.soc_depart[0], 0.5)
    assert [t.points for t in evaluation.trips] == [[], [1]]


def test_a_half_charged_start_in_the_air_under_a_charge_cap():
    """Limited charger (87.6 W): every joule missing on arrival costs hover time at the base."""
    charger = ChargerParams(max_charge_power_w=87.6)
    start = StartState.at(2000.0, 0.0, 0.5)
    instance = Instance.build([0.0, 0.0], [[2000.0, 1000.0]], charger=charger, hover_s=[60.0], start=start)
    evaluation = evaluate_route(instance, [-1, 1, 0])
    d_home = float(np.hypot(2000.0, 1000.0))
    spent_j = P_FLY_W / 10.0 * (1000.0 + d_home) + P_HOVER_W * 60.0
    harvest_j = float(charger.approach_harvest_j(d_home, 10.0, P_FLY_W))
    arrive_j = 0.5 * E_FULL_J - spent_j + harvest_j
    assert_allclose(evaluation.trips[0].soc_at_return, arrive_j / E_FULL_J, rtol=1e-7)
    # leg into the point: soc before its hover; leg out of it: after the 60 s at P(0)
    into, out = evaluation.legs.soc_arrive[0], evaluation.legs.soc_depart[1]
    assert_allclose((into - out) * E_FULL_J, P_HOVER_W * 60.0, rtol=1e-6)
    # one trip only: its recharge is the free final one
    assert evaluation.hover_charge_time_s == 0.0
    assert_allclose(evaluation.final_recharge_s, (E_FULL_J - arrive_j) / 87.6, rtol=1e-6)
    assert_allclose(evaluation.mission_time_s, (1000.0 + d_home) / 10.0 + 60.0, rtol=1e-12)


def test_a_60_s_hover_is_counted_in_energy_and_time():
    charger = ChargerParams(max_charge_power_w=87.6)
    plain = Instance.build([0.0, 0.0], [[3000.0, 0.0], [0.0, 3000.0]], charger=charger)
    hover = Instance.build([0.0, 0.0], [[3000.0, 0.0], [0.0, 3000.0]], charger=charger, hover_s=[60.0, 0.0])
    route = [0, 1, 0, 2, 0]
    a, b = evaluate_route(plain, route), evaluate_route(hover, route)
    assert b.task_hover_time_s == 60.0
    # the hover's 4 947 J are recharged at 87.6 W after the first trip (the last one is free)
    assert_allclose(b.hover_charge_time_s - a.hover_charge_time_s, P_HOVER_W * 60.0 / 87.6, rtol=1e-5)
    assert_allclose(b.mission_time_s - a.mission_time_s, 60.0 + P_HOVER_W * 60.0 / 87.6, rtol=1e-5)
    assert trips_mission_time_s(hover, route_to_trips(route)) == pytest.approx(b.mission_time_s, rel=1e-12)


def test_hover_energy_counts_in_the_range_rule():
    r_m = Instance.build([0.0, 0.0], [[1.0, 0.0]]).max_trip_distance_m  # 20 188.7 m
    far = r_m / 2.0 - 10.0  # a round trip leaves 20 m of range
    ok = Instance.build([0.0, 0.0], [[far, 0.0]], hover_s=[0.0])
    assert route_problems(ok, [0, 1, 0]) == []
    # 20 m of range is 20 * P(V)/V / P(0) = 1.5 s of hover; 10 s is too much
    with pytest.raises(InstanceError) as err:
        Instance.build([0.0, 0.0], [[far, 0.0]], hover_s=[10.0])
    assert err.value.field == "points" and err.value.point_indices == [1]


def test_committed_points_come_first():
    start = StartState.at(500.0, 0.0, 0.9, committed=(2,))
    instance = Instance.build([0.0, 0.0], [[1000.0, 0.0], [1000.0, 500.0]], start=start)
    assert route_problems(instance, [-1, 2, 1, 0]) == []
    assert any("committed" in p for p in route_problems(instance, [-1, 1, 2, 0]))
    assert any("start at the UAV's start" in p for p in route_problems(instance, [0, 2, 1, 0]))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"start": StartState.at(0.0, 0.0, 1.2)}, "start.soc"),
        ({"start": StartState.at(0.0, 0.0, 0.0)}, "start.soc"),
        ({"start": StartState.at(9000.0, 0.0, 0.25)}, "start"),  # 9 km home, energy for 2.5 km
        ({"start": StartState.at(0.0, 0.0, 0.5, committed=(3,))}, "committed"),
        ({"start": StartState.at(0.0, 0.0, 0.5, committed=(1, 1))}, "committed"),
        ({"hover_s": [-1.0, 0.0]}, "points.hover_s"),
    ],
)
def test_bad_start_states_and_hovers_name_the_field(kwargs, field):
    with pytest.raises(InstanceError) as err:
        Instance.build([0.0, 0.0], [[1000.0, 0.0], [0.0, 1000.0]], **kwargs)
    assert err.value.field == field


def test_a_start_that_reaches_only_the_base_goes_home_first():
    # 2 km from the base with energy for 2.6 km above soc_min: home yes, any point no
    start = StartState.at(2000.0, 0.0, 0.2 + 2600.0 * P_FLY_W / 10.0 / E_FULL_J)
    instance = Instance.build([0.0, 0.0], [[-3000.0, 0.0]], start=start)
    assert route_problems(instance, [-1, 1, 0]) != []
    evaluation = evaluate_route(instance, [-1, 0, 1, 0])
    assert evaluation.distance_m == pytest.approx(2000.0 + 6000.0)


def test_the_first_trip_keeps_its_place_and_direction():
    start = StartState.at(5000.0, 0.0, 0.9)
    instance = Instance.build([0.0, 0.0], [[4000.0, 0.0], [-2000.0, 0.0], [0.0, 3000.0]], start=start)
    trips = order_trips(instance, [[1], [2], [3]])
    assert trips[0] == [1]
    route = trips_to_route(trips, from_start=True)
    assert route[0] == -1 and route_problems(instance, route) == []
    assert route_to_trips([-1, 0, 2, 0]) == [[], [2]]
    with pytest.raises(InfeasibleRouteError):
        evaluate_route(instance, [0, 1, 0, 2, 0, 3, 0])
