"""Fleets at one charging site (PROBLEM.md section 7): the evaluator, the pad rule, the planner."""

from __future__ import annotations

import numpy as np
import pytest

from service.core.charging import ChargerParams
from service.core.evaluate import InfeasibleRouteError, evaluate_route
from service.core.fleet import FleetError, FleetInstance, FleetUav, PadUse, evaluate_fleet, schedule_problems
from service.core.start import StartState
from service.core.uav import UavParams
from service.planning import ClassicalPlanner, PlanOptions
from service.planning.fleet import plan_fleet, round_robin_plan
from service.timing import Budget

# PROBLEM.md section 7's worked example
EXAMPLE_UAV = UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0)
EXAMPLE_CHARGER = ChargerParams(max_charge_power_w=100.0)
EXAMPLE_POINTS = [(4000, 0), (1000, 0), (-4000, 0), (-1000, 0), (0, 4000), (0, 1000), (0, -4000), (0, -1000)]
EXAMPLE_ROUTES = [[0, 1, 2, 0, 5, 6, 0], [0, 3, 4, 0, 7, 8, 0]]


def example_fleet(pads: int = 1, **kwargs) -> FleetInstance:
    uavs = [FleetUav("a", EXAMPLE_UAV), FleetUav("b", EXAMPLE_UAV)]
    return FleetInstance.build((0, 0), EXAMPLE_POINTS, uavs, charger=EXAMPLE_CHARGER, pads=pads, **kwargs)


def test_worked_example_second_uav_waits_the_first_ones_charge():
    ev = evaluate_fleet(example_fleet(), EXAMPLE_ROUTES)
    a, b = ev.uavs
    # each trip: 8000 m at 6 J/m = 48 000 J, approach harvest (60 + 100) W * 100 s = 16 000 J
    assert a.evaluation.legs.harvested_j[2] == pytest.approx(16000.0)
    assert a.evaluation.trips[0].hover_charge_s == pytest.approx(320.0)
    assert a.wait_s == pytest.approx((0.0, 0.0))
    assert b.wait_s[0] == pytest.approx(a.evaluation.trips[0].hover_charge_s)
    assert b.wait_s[0] == pytest.approx(320.0)
    assert a.charge_start_s[0] == pytest.approx(800.0)
    assert b.charge_start_s[0] == pytest.approx(1120.0)
    assert a.finish_s == pytest.approx(1920.0)
    assert b.finish_s == pytest.approx(2240.0)
    assert ev.makespan_s == pytest.approx(2240.0)
    assert ev.total_time_s == pytest.approx(4160.0)
    assert ev.flight_time_s == pytest.approx(3200.0)
    kinds = [(e.uav, e.kind, e.start_s, e.end_s) for e in ev.timeline if e.kind != "flight"]
    assert kinds == [(0, "charge", 800.0, 1120.0), (1, "wait", 800.0, 1120.0), (1, "charge", 1120.0, 1440.0)]


def test_worked_example_two_pads_no_wait_and_recharge_after_last_trip():
    ev = evaluate_fleet(example_fleet(pads=2), EXAMPLE_ROUTES)
    assert [u.total_wait_s for u in ev.uavs] == [0.0, 0.0]
    assert ev.makespan_s == pytest.approx(1920.0)
    ev = evaluate_fleet(example_fleet(recharge_after_last_trip=True), EXAMPLE_ROUTES)
    # a lands at 1920 and charges to 2240; b lands at 2240 as the pad frees and charges to 2560
    assert ev.uavs[0].finish_s == pytest.approx(2240.0)
    assert ev.uavs[1].finish_s == pytest.approx(2560.0)


def test_fleet_of_one_equals_the_single_uav_evaluator():
    fleet = FleetInstance.build(
        (0, 0), EXAMPLE_POINTS, [FleetUav("only", EXAMPLE_UAV)], charger=EXAMPLE_CHARGER
    )
    route = [0, 1, 2, 0, 3, 4, 0, 5, 6, 0, 7, 8, 0]
    ev = evaluate_fleet(fleet, [route])
    single = evaluate_route(fleet.single(), route)
    assert ev.makespan_s == pytest.approx(single.mission_time_s, rel=1e-12)
    assert ev.uavs[0].total_wait_s == 0.0


def test_evaluator_rejects_broken_routes():
    fleet = example_fleet()
    with pytest.raises(InfeasibleRouteError, match="points no UAV visits"):
        evaluate_fleet(fleet, [[0, 1, 2, 0], [0, 3, 4, 0, 7, 8, 0]])
    with pytest.raises(InfeasibleRouteError, match="more than once"):
        evaluate_fleet(fleet, [[0, 1, 2, 0, 5, 6, 0], [0, 1, 3, 4, 0, 7, 8, 0]])
    far = UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0, battery_wh=10.0)
    weak = FleetInstance.build(
        (0, 0), EXAMPLE_POINTS, [FleetUav("a", EXAMPLE_UAV), FleetUav("b", far)], charger=EXAMPLE_CHARGER
    )
    with pytest.raises(InfeasibleRouteError, match=r"uavs\[1\].*safe range"):
        evaluate_fleet(weak, EXAMPLE_ROUTES)


def test_schedule_checks_catch_overbooked_pads_and_idle_waits():
    two = [PadUse(0, "charge", 0, 0.0, 10.0, 0), PadUse(1, "charge", 0, 5.0, 15.0, 0)]
    assert any("at once" in p for p in schedule_problems(1, two))
    idle = [
        PadUse(0, "flight", 0, 0.0, 5.0),
        PadUse(0, "wait", 0, 5.0, 8.0),
        PadUse(0, "charge", 0, 8.0, 9.0, 0),
    ]
    assert any("while a pad is free" in p for p in schedule_problems(1, idle))


def test_bad_fleets_name_the_field_and_indices():
    u = FleetUav("a", EXAMPLE_UAV)
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), EXAMPLE_POINTS, [u, FleetUav("b"), FleetUav("a")])
    assert err.value.field == "uavs[2].id" and err.value.uav_indices == [0, 2]
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), EXAMPLE_POINTS, [u], pads=0)
    assert err.value.field == "pads"
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), [(1000, 0), (15000, 0)], [u, FleetUav("b")])
    assert err.value.field == "points" and err.value.point_indices == [2]
    lost = FleetUav("b", EXAMPLE_UAV, StartState.at(30000, 0, 0.3))
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), EXAMPLE_POINTS, [u, lost])
    assert err.value.field == "uavs[1].start" and err.value.uav_indices == [1]


def test_points_only_a_long_range_uav_serves_go_to_it():
    short = UavParams(battery_wh=15.0)
    fleet = FleetInstance.build(
        (0, 0), [(1000, 0), (9000, 0), (0, 1500)], [FleetUav("s", short), FleetUav("l")], pads=1
    )
    assert not fleet.reach()[0, 2] and fleet.reach()[1, 2]
    plan = plan_fleet(fleet, ClassicalPlanner(reason=None), PlanOptions(refine=False), Budget.start(500))
    assert 2 in plan.routes[1]
    evaluate_fleet(fleet, plan.routes)


def random_fleet(seed: int, start: bool) -> FleetInstance:
    rng = np.random.default_rng(seed)
    n, n_uavs, pads = int(rng.integers(20, 81)), int(rng.integers(2, 5)), int(rng.integers(1, 3))
    points = rng.uniform(-5000, 5000, (n, 2))
    uavs = [
        FleetUav(
            f"u{i}",
            UavParams(battery_wh=float(rng.choice([43.8, 35.0])), speed_mps=float(rng.choice([10, 12]))),
        )
        for i in range(n_uavs)
    ]
    if start:
        uavs[0] = FleetUav("u0", uavs[0].uav, StartState.at(1500.0, -800.0, 0.6))
    charger = ChargerParams(max_charge_power_w=87.6)
    return FleetInstance.build((0, 0), points, uavs, charger=charger, pads=pads)


@pytest.mark.parametrize("seed", range(8))
def test_random_fleets_pass_the_evaluator_and_beat_round_robin(seed):
    fleet = random_fleet(seed, start=seed % 3 == 0)
    planner, options = ClassicalPlanner(reason=None), PlanOptions(refine=False)
    plan = plan_fleet(fleet, planner, options, Budget.start(300))
    ev = evaluate_fleet(fleet, plan.routes)
    assert ev.cost == pytest.approx(plan.cost, rel=1e-9)
    naive = round_robin_plan(fleet, planner, options, Budget.start(300))
    assert ev.makespan_s <= naive.cost[0] * (1 + 1e-9)
    assert plan.compute_ms < 300 + 150


def test_total_time_objective():
    fleet = random_fleet(3, start=False)
    fleet = FleetInstance.build(
        fleet.coords_m[0],
        fleet.coords_m[1:],
        fleet.uavs,
        charger=fleet.charger,
        pads=fleet.pads,
        objective="total_time",
    )
    planner, options = ClassicalPlanner(reason=None), PlanOptions(refine=False)
    ev = evaluate_fleet(fleet, plan_fleet(fleet, planner, options, Budget.start(300)).routes)
    naive = evaluate_fleet(fleet, round_robin_plan(fleet, planner, options, Budget.start(300)).routes)
    assert ev.total_time_s <= naive.total_time_s * (1 + 1e-9)


def test_a_charger_that_cannot_recharge_one_uav_names_it():
    heavy = UavParams(flight_power_override_w=60.0, hover_power_override_w=2e6)
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), EXAMPLE_POINTS, [FleetUav("a", EXAMPLE_UAV), FleetUav("h", heavy)])
    assert err.value.field == "charger" and err.value.uav_indices == [1]


@pytest.fixture(scope="module")
def learned():
    from pathlib import Path

    from service.planning.learned import LearnedPlanner

    planner = LearnedPlanner.load(Path(__file__).resolve().parents[1] / "checkpoints" / "policy", threads=1)
    planner.warm_up()
    return planner


@pytest.mark.parametrize("seed", [11, 12])
def test_learned_trips_make_feasible_fleets_within_the_budget(learned, seed):
    fleet = random_fleet(seed, start=seed == 12)
    plan = plan_fleet(fleet, learned, PlanOptions(), Budget.start(200))
    ev = evaluate_fleet(fleet, plan.routes)
    assert ev.cost == pytest.approx(plan.cost, rel=1e-9)
    assert plan.compute_ms < 200 + 100


def test_the_search_flies_a_crossed_trip_in_the_shorter_order():
    from service.planning.fleet_schedule import State
    from service.planning.fleet_search import LocalSearch

    fleet = FleetInstance.build((0, 0), [(1000, 0), (1000, 1000), (0, 1000)], [FleetUav("a", EXAMPLE_UAV)])
    search = LocalSearch(fleet)
    crossed = State([(1, 3, 2)], [[0]], [None])  # 1000 + 1414 + 1000 + 1414 m
    assert search.t.path_m(search.t.xy[0], crossed.trips[0])[0] == pytest.approx(2000 + 2000 * 2**0.5)
    found = search.search(crossed, float("inf"))
    assert found.trips[0] in ((1, 2, 3), (3, 2, 1))
    assert search.t.path_m(search.t.xy[0], found.trips[0])[0] == pytest.approx(4000.0)


def test_more_uavs_than_full_range_trips_fly_one_cluster_each():
    """Eight clusters on a 1.5 km circle that one 21 km trip covers, and eight UAVs: the shortest
    makespan flies one cluster per UAV, each UAV's only trip (no recharge counted after it). Trips
    capped at 0.5 or 0.7 of the range still cover several clusters (makespan 422 s against 327 s)."""
    angles = np.arange(8) * np.pi / 4
    centres = 1500.0 * np.c_[np.cos(angles), np.sin(angles)]
    points = [tuple(c + d) for c in centres for d in ((0, 0), (60, 60), (60, -60))]
    uavs = [FleetUav(f"u{i}", EXAMPLE_UAV) for i in range(8)]
    fleet = FleetInstance.build((0, 0), points, uavs, charger=EXAMPLE_CHARGER)
    alone = [[0, 3 * c + 1, 3 * c + 2, 3 * c + 3, 0] for c in range(8)]
    one_each = evaluate_fleet(fleet, alone).makespan_s
    single = fleet.uav_instance(0, range(1, 25))
    fewest = ClassicalPlanner(reason=None).plan(single, PlanOptions(refine=False), Budget.unlimited())
    assert fewest.route.count(0) - 1 < 8  # the single-UAV plan needs fewer trips than UAVs
    # 1.5 s: with 500 ms on a loaded 2-core host (two busy loops beside it) the sweep start that
    # flies one cluster per UAV came after the budget's last start, and the makespan was 422 s
    plan = plan_fleet(fleet, ClassicalPlanner(reason=None), PlanOptions(), Budget.start(1500))
    ev = evaluate_fleet(fleet, plan.routes)
    assert ev.makespan_s <= one_each * (1 + 1e-9)  # (a cluster flown either way: the planner's is no worse)
    assert [len(u.evaluation.trips) for u in ev.uavs] == [1] * 8


def test_a_uav_waiting_for_the_pad_lands_waits_and_takes_off_in_its_mission():
    """Section 7's worked example as QGroundControl missions: b returns with a at 800 s, lands and
    waits 320 s for a's charge, takes off to the hover height and charges 320 s; a charges at once."""
    from fleet_support import given_answer

    from service.api.fleet import uav_mission

    fleet = example_fleet()
    body, frame, request = given_answer(fleet, EXAMPLE_ROUTES, EXAMPLE_POINTS)

    def items(uav):
        mission = uav_mission("plan", fleet, frame, body, request, uav)["mission"]["items"]
        return [(i["command"], i["params"][0], i["params"][6]) for i in mission]

    hover_m = EXAMPLE_CHARGER.hover_height_m
    a, b = items("a"), items("b")
    takeoff, speed = (22, 0.0, 30.0), (178, 1.0, None)
    assert a[0] == takeoff and a[1][0] == speed[0]
    assert [c for c, _, _ in a] == [22, 178, 16, 16, 16, 19, 16, 16, 20]
    assert a[5] == (19, pytest.approx(320.0), hover_m)  # a's charge: at once
    assert [c for c, _, _ in b] == [22, 178, 16, 16, 16, 21, 93, 22, 19, 16, 16, 20]
    assert b[5] == (21, 0.0, 0.0)  # lands on the base ...
    assert b[6][:2] == (93, pytest.approx(320.0))  # ... waits 320 s for the pad ...
    assert b[7] == (22, 0.0, hover_m)  # ... takes off to the hover height and charges 320 s
    assert b[8] == (19, pytest.approx(320.0), hover_m)


def test_worked_example_with_committed_points():
    """Section 7's committed-points vector: b at the base position, full, committed to 3 and 4."""
    b_start = StartState.at(0.0, 0.0, 1.0, committed=(3, 4))
    uavs = [FleetUav("a", EXAMPLE_UAV), FleetUav("b", EXAMPLE_UAV, b_start)]
    fleet = FleetInstance.build((0, 0), EXAMPLE_POINTS, uavs, charger=EXAMPLE_CHARGER)
    ev = evaluate_fleet(fleet, [EXAMPLE_ROUTES[0], [-1, 3, 4, 0, 7, 8, 0]])
    assert ev.uavs[1].wait_s[0] == pytest.approx(320.0)
    assert ev.makespan_s == pytest.approx(2240.0) and ev.total_time_s == pytest.approx(4160.0)
    for broken in ([-1, 4, 3, 0, 7, 8, 0], [-1, 7, 8, 0, 3, 4, 0]):
        with pytest.raises(InfeasibleRouteError, match="committed"):
            evaluate_fleet(fleet, [EXAMPLE_ROUTES[0], broken])
    both = [FleetUav("a", EXAMPLE_UAV, StartState.at(0.0, 0.0, 1.0, committed=(4,))), uavs[1]]
    with pytest.raises(FleetError) as err:
        FleetInstance.build((0, 0), EXAMPLE_POINTS, both, charger=EXAMPLE_CHARGER)
    assert err.value.field == "uavs[1].committed" and err.value.uav_indices == [0, 1]
    assert err.value.point_indices == [4]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_planner_flies_each_uavs_committed_points_first(seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-5000, 5000, (30, 2))
    points[[6, 2, 11]] = [(1800.0, 300.0), (2200.0, 800.0), (-1000.0, -1200.0)]  # near the starts
    uavs = [
        FleetUav("a", EXAMPLE_UAV, StartState.at(1500.0, 200.0, 0.6, committed=(7, 3))),
        FleetUav("b", EXAMPLE_UAV),
        FleetUav("c", EXAMPLE_UAV, StartState.at(-800.0, -900.0, 0.9, committed=(12,))),
    ]
    fleet = FleetInstance.build((0, 0), points, uavs, charger=EXAMPLE_CHARGER, pads=2)
    for plan in (
        plan_fleet(fleet, ClassicalPlanner(reason=None), PlanOptions(seed=seed), Budget.start(300)),
        round_robin_plan(fleet, ClassicalPlanner(reason=None), PlanOptions(), Budget.start(300)),
    ):
        a, b, c = plan.routes
        assert a[:3] == [-1, 7, 3] and c[:2] == [-1, 12] and b[0] == 0
        assert evaluate_fleet(fleet, plan.routes).cost == pytest.approx(plan.cost, rel=1e-9)
        served = sorted(p for r in plan.routes for p in r if p > 0)
        assert served == list(range(1, 31))


def test_bad_committed_points_name_the_uav_field():
    start = StartState.at(1000.0, 0.0, 0.3, committed=(1,))  # (4000, 0) and home: beyond 0.1 of the battery
    with pytest.raises(FleetError) as err:
        FleetInstance.build(
            (0, 0), EXAMPLE_POINTS, [FleetUav("a", EXAMPLE_UAV, start)], charger=EXAMPLE_CHARGER
        )
    assert err.value.field == "uavs[0].committed" and err.value.uav_indices == [0]
    start = StartState.at(1000.0, 0.0, 0.9, committed=(9,))
    with pytest.raises(FleetError) as err:
        FleetInstance.build(
            (0, 0), EXAMPLE_POINTS, [FleetUav("a", EXAMPLE_UAV, start)], charger=EXAMPLE_CHARGER
        )
    assert err.value.field == "uavs[0].committed" and err.value.point_indices == [9]


def test_sweep_trips_keep_each_sector_apart_and_cover_every_point_once():
    from service.planning.fleet_trips import sweep_trips

    centres = 2000.0 * np.array([(1, 1), (-1, 1), (-1, -1), (1, -1)]) / np.sqrt(2)  # one per quadrant
    points = [tuple(c + d) for c in centres for d in ((0, 0), (80, 40), (40, 80))]
    uavs = [FleetUav(f"u{i}", EXAMPLE_UAV) for i in range(4)]
    fleet = FleetInstance.build((0, 0), points, uavs, charger=EXAMPLE_CHARGER)
    trips = sweep_trips(fleet, 4, 0.0)
    assert sorted(p for t in trips for p in t) == list(range(1, 13))
    assert sorted(sorted({(p - 1) // 3 for p in t}) for t in trips) == [[0], [1], [2], [3]]
    whole = sweep_trips(fleet, 1, 0.0)  # one sector: the points as one UAV would fly them
    assert len(whole) < 4 and sorted(p for t in whole for p in t) == list(range(1, 13))
