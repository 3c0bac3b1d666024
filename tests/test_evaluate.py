"""Hand-computed mission times, SOCs and hover times (PROBLEM.md section 4)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from service.core import ChargerParams, InfeasibleRouteError, Instance, evaluate_route, route_problems
from service.core.trips import (
    order_trips,
    ordered_route,
    route_to_trips,
    trips_mission_time_s,
    trips_to_route,
)

P_FLY_W = 62.48247238814453  # P(10), PROBLEM.md test vector
E_FULL_J = 157680.0
LIMITED = ChargerParams(max_charge_power_w=87.6)


def test_api_example_paper_preset(api_example):
    ev = evaluate_route(api_example, [0, 1, 2, 0])
    assert_allclose(ev.legs.distance_m, [1250.0, 4588.779794, 4100.780414], rtol=1e-9)
    assert_allclose(ev.distance_m, 9939.560208, rtol=1e-9)
    assert_allclose(ev.flight_time_s, 993.9560208, rtol=1e-9)
    # SOC after the first leg: 1 - P(V) * 125 s / E_full
    assert_allclose(ev.legs.soc_arrive[0], 1 - P_FLY_W * 125.0 / E_FULL_J, rtol=1e-12)
    assert_allclose(ev.legs.soc_arrive[:2], [0.9504673, 0.7686318], atol=1e-7)
    # the paper charger refills the battery on the approach: gain = energy spent on the trip
    assert ev.legs.soc_arrive[2] == 1.0
    assert_allclose(ev.legs.harvested_j, [0.0, 0.0, P_FLY_W * 993.9560208], rtol=1e-9)
    assert ev.hover_charge_time_s == 0.0 and ev.final_recharge_s == 0.0
    assert ev.mission_time_s == ev.flight_time_s
    assert_allclose(ev.legs.soc_depart, [1.0, 0.9504673, 0.7686318], atol=1e-7)


def test_limited_single_trip_hover_and_recharge_flag():
    # 3-4-5 triangle: legs 3000, 4000, 5000 m; the final 5000 m leg crosses the whole charging zone.
    points = [[3000.0, 0.0], [3000.0, 4000.0]]
    inst = Instance.build([0, 0], points, charger=LIMITED)
    ev = evaluate_route(inst, [0, 1, 2, 0])
    spent_j = P_FLY_W * 1200.0  # 74 978.97 J
    # E_fly: cap (P+C) for x <= x_c = 1039.847 m, then Kc/dH (atan(x_act/dH) - atan(x_c/dH)) / V
    e_fly_j = 24227.47836
    assert_allclose(ev.legs.harvested_j[-1], e_fly_j, rtol=1e-8)
    assert_allclose(ev.trips[0].soc_at_return, (E_FULL_J - spent_j + e_fly_j) / E_FULL_J, rtol=1e-9)
    assert_allclose(ev.final_recharge_s, (spent_j - e_fly_j) / 87.6, rtol=1e-9)  # 579.355 s
    assert_allclose(ev.final_recharge_s, 579.3548916, rtol=1e-9)
    assert ev.hover_charge_time_s == 0.0 and ev.mission_time_s == 1200.0
    counted = Instance.build([0, 0], points, charger=LIMITED, recharge_after_last_trip=True)
    ev2 = evaluate_route(counted, [0, 1, 2, 0])
    assert_allclose(ev2.mission_time_s, 1200.0 + 579.3548916, rtol=1e-9)


def test_limited_two_trips_order_matters():
    inst = Instance.build([0, 0], [[3000.0, 0.0], [-2000.0, 0.0]], charger=LIMITED)
    # trip A (6000 m, final leg 3000 m) needs 151.393 s; trip B (4000 m, final 2000 m) 21.624 s.
    a_first = evaluate_route(inst, [0, 1, 0, 2, 0])
    assert_allclose([t.hover_charge_s for t in a_first.trips], [151.3927520, 21.6235085], rtol=1e-8)
    assert_allclose(a_first.mission_time_s, 1000.0 + 151.3927520, rtol=1e-9)
    b_first = evaluate_route(inst, [0, 2, 0, 1, 0])
    assert_allclose(b_first.mission_time_s, 1000.0 + 21.6235085, rtol=1e-9)
    assert_allclose(b_first.trips[0].soc_at_return, 1 - 21.6235085 * 87.6 / E_FULL_J, rtol=1e-9)
    # the trip-order rule flies the trip with the longest recharge last
    assert ordered_route(inst, [0, 1, 0, 2, 0]) == [0, 2, 0, 1, 0]
    trips = order_trips(inst, [[1], [2]])
    assert_allclose(trips_mission_time_s(inst, trips), b_first.mission_time_s, rtol=1e-12)


def test_direction_with_longer_final_leg_wins_under_limited_charger():
    # 0 -> (100,0) -> (100,3000) -> (2000,3000) -> 0 ends with a 3605 m leg through the charging
    # zone; flown backwards it ends with a 100 m leg and harvests far less.
    inst = Instance.build(
        [0, 0],
        [[100.0, 0.0], [100.0, 3000.0], [2000.0, 3000.0]],
        charger=LIMITED,
        recharge_after_last_trip=True,
    )
    forward = evaluate_route(inst, [0, 1, 2, 3, 0]).mission_time_s
    backward = evaluate_route(inst, [0, 3, 2, 1, 0]).mission_time_s
    assert forward < backward
    assert ordered_route(inst, [0, 3, 2, 1, 0]) == [0, 1, 2, 3, 0]
    assert ordered_route(inst, [0, 1, 2, 3, 0]) == [0, 1, 2, 3, 0]


@pytest.mark.parametrize(
    "route, fragment",
    [
        ([0, 1, 0], "never visited"),
        ([0, 1, 2, 2, 0], "more than once"),
        ([0, 1, 0, 0, 2, 0], "two 0s in a row"),
        ([1, 2, 0], "start and end"),
        ([0, 1, 2, 7, 0], "out of range"),
        ([0], "must start at 0"),
    ],
)
def test_broken_routes_are_refused(api_example, route, fragment):
    assert any(fragment in p for p in route_problems(api_example, route))
    with pytest.raises(InfeasibleRouteError):
        evaluate_route(api_example, route)


def test_trip_longer_than_range_is_refused():
    # Each point alone is fine (2 x 9000 < 20188.7) but together the trip is 9000+9000+12728 m.
    inst = Instance.build([0, 0], [[9000.0, 0.0], [0.0, 9000.0]])
    assert any("longer than the safe range" in p for p in route_problems(inst, [0, 1, 2, 0]))
    assert route_problems(inst, [0, 1, 0, 2, 0]) == []


def test_range_slack_is_1e9_relative():
    r = Instance.build([0, 0], [[1.0, 0.0]]).max_trip_distance_m
    exact = Instance.build([0, 0], [[r / 2, 0.0]])
    assert route_problems(exact, [0, 1, 0]) == []
    over = Instance.build([0, 0], [[r / 2 * (1 + 5e-10), 0.0]])
    assert route_problems(over, [0, 1, 0]) == []
    with pytest.raises(ValueError, match="out of range"):
        Instance.build([0, 0], [[r / 2 * (1 + 1e-8), 0.0]])


def test_route_trip_round_trip():
    assert route_to_trips([0, 3, 1, 0, 2, 0]) == [[3, 1], [2]]
    assert trips_to_route([[3, 1], [2]]) == [0, 3, 1, 0, 2, 0]


def test_vectorised_evaluation_matches_a_plain_loop():
    rng = np.random.default_rng(3)
    inst = Instance.build([0, 0], rng.uniform(-3000, 3000, (30, 2)), charger=LIMITED)
    route = [0]
    for trip in np.array_split(rng.permutation(np.arange(1, 31)), 10):
        route += trip.tolist() + [0]
    ev = evaluate_route(inst, route)
    energy = E_FULL_J
    hovers = []
    for k, (a, b) in enumerate(zip(route[:-1], route[1:])):
        d = float(np.hypot(*(inst.coords_m[b] - inst.coords_m[a])))
        assert_allclose(ev.legs.soc_depart[k], energy / E_FULL_J, rtol=1e-12)
        energy -= P_FLY_W * d / 10.0
        if b == 0:
            energy = min(
                E_FULL_J,
                energy + float(inst.charger.approach_harvest_j(d, inst.speed_mps, inst.flight_power_w)),
            )
            hovers.append((E_FULL_J - energy) / 87.6)
            assert_allclose(ev.legs.soc_arrive[k], energy / E_FULL_J, rtol=1e-12)
            energy = E_FULL_J
    assert_allclose([t.hover_charge_s for t in ev.trips], hovers, rtol=1e-9)
    assert_allclose(ev.hover_charge_time_s, sum(hovers[:-1]), rtol=1e-9)
