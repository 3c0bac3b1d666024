"""Several charging sites (PROBLEM.md section 8): the evaluator, the 422s, the planner, the API."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from service.core.charging import ChargerParams
from service.core.evaluate import InfeasibleRouteError
from service.core.fleet import ChargingSite, FleetError, FleetInstance, FleetUav, PadUse, evaluate_fleet
from service.core.fleet_pads import schedule_problems
from service.core.start import StartState
from service.core.uav import UavParams
from service.planning import ClassicalPlanner, PlanOptions
from service.planning.fleet import plan_fleet, round_robin_plan
from service.planning.fleet_sites import base_only
from service.timing import Budget

# PROBLEM.md section 8's worked example (section 7's UAVs and charger)
UAV = UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0)
CHARGER = ChargerParams(max_charge_power_w=100.0)
POINTS = [(5000, 0), (6500, 0), (6000, 4000), (6000, 1000), (1000, 0)]
ROUTES = [[0, 1, -2, 3, 4, -2], [0, 2, -2, 5, 0]]
PLANNER, OPTIONS = ClassicalPlanner(reason=None), PlanOptions(refine=False)


def east(pads: int = 1, charger: ChargerParams = CHARGER, **kwargs) -> FleetInstance:
    uavs = [FleetUav("a", UAV), FleetUav("b", UAV)]
    site = ChargingSite("east", np.array([6000.0, 0.0]), pads, charger)
    return FleetInstance.build((0, 0), POINTS, uavs, charger=CHARGER, sites=[site], **kwargs)


def test_worked_example_trips_between_sites_harvest_recharge_and_wait_there():
    ev = evaluate_fleet(east(), ROUTES)
    a, b = ev.uavs
    assert a.trip_sites == ((0, 1), (1, 1)) and b.trip_sites == ((0, 1), (1, 0))
    # a, trip 0: 6000 m (36 000 J), final leg 1000 m into east harvests 16 000 J, 200 s recharge there
    assert a.evaluation.trips[0].distance_m == pytest.approx(6000.0)
    assert a.evaluation.legs.harvested_j[1] == pytest.approx(16000.0)
    assert a.evaluation.trips[0].soc_at_return == pytest.approx(137680.0 / 157680.0)
    assert a.evaluation.trips[0].hover_charge_s == pytest.approx(200.0)
    # b, trip 0: 7000 m, final leg 500 m harvests 8 000 J, 340 s recharge; waits landed 700-800 s
    assert b.evaluation.legs.harvested_j[1] == pytest.approx(8000.0)
    assert b.evaluation.trips[0].hover_charge_s == pytest.approx(340.0)
    assert b.wait_s == pytest.approx((100.0, 0.0))
    assert a.charge_start_s[0] == pytest.approx(600.0) and b.charge_start_s[0] == pytest.approx(800.0)
    # b, trip 1: east -> base, harvest at the base's charger
    assert b.evaluation.legs.harvested_j[-1] == pytest.approx(16000.0)
    assert a.finish_s == pytest.approx(1600.0) and b.finish_s == pytest.approx(1740.0)
    assert ev.makespan_s == pytest.approx(1740.0)
    assert ev.total_time_s == pytest.approx(3340.0)
    assert ev.flight_time_s == pytest.approx(2700.0)
    stretches = [(e.uav, e.kind, e.start_s, e.end_s, e.site) for e in ev.timeline if e.kind != "flight"]
    assert stretches == [
        (0, "charge", 600.0, 800.0, 1),
        (1, "wait", 700.0, 800.0, 1),
        (1, "charge", 800.0, 1140.0, 1),
    ]


def test_worked_example_variants():
    assert evaluate_fleet(east(pads=2), ROUTES).makespan_s == pytest.approx(1640.0)
    ev = evaluate_fleet(east(recharge_after_last_trip=True), ROUTES)
    assert [u.finish_s for u in ev.uavs] == pytest.approx([1920.0, 1940.0])
    # east's charger at 50 W: harvest 110 L / 10 J, recharge at 50 W
    ev = evaluate_fleet(east(charger=ChargerParams(max_charge_power_w=50.0)), ROUTES)
    a, b = ev.uavs
    assert a.evaluation.legs.harvested_j[1] == pytest.approx(11000.0)
    assert a.evaluation.trips[0].hover_charge_s == pytest.approx(500.0)
    assert b.evaluation.legs.harvested_j[1] == pytest.approx(5500.0)
    assert b.wait_s[0] == pytest.approx(400.0)
    assert b.evaluation.trips[0].hover_charge_s == pytest.approx(730.0)
    assert ev.makespan_s == pytest.approx(2430.0)


@pytest.mark.parametrize("variant", ["plain", "hovers and a start"])
def test_routes_at_the_base_only_equal_the_one_site_evaluator(variant):
    fleet = east()
    routes = [[0, 1, 2, 0, 3, 0], [0, 4, 0, 5, 0]]
    if variant != "plain":
        uavs = [FleetUav("a", UAV, StartState.at(2000.0, 500.0, 0.7)), FleetUav("b", UAV)]
        fleet = dataclasses.replace(
            fleet,
            uavs=tuple(uavs),
            hover_s=np.array([0.0, 30.0, 0.0, 120.0, 10.0, 0.0]),
            recharge_after_last_trip=True,
        )
        routes[0] = [-1, *routes[0][1:]]
    with_sites, one_site = evaluate_fleet(fleet, routes), evaluate_fleet(base_only(fleet), routes)
    assert with_sites.makespan_s == pytest.approx(one_site.makespan_s, rel=1e-12)
    for x, y in zip(with_sites.uavs, one_site.uavs):
        assert x.finish_s == pytest.approx(y.finish_s, rel=1e-12)
        for name in ("mission_time_s", "task_hover_time_s", "final_recharge_s", "hover_charge_time_s"):
            assert getattr(x.evaluation, name) == pytest.approx(getattr(y.evaluation, name), rel=1e-12)
        assert x.evaluation.route == y.evaluation.route
        for name in ("distance_m", "soc_depart", "soc_arrive", "harvested_j"):
            assert getattr(x.evaluation.legs, name) == pytest.approx(
                getattr(y.evaluation.legs, name), rel=1e-12
            )


def test_ferries_and_broken_site_routes():
    fleet = east()
    ev = evaluate_fleet(fleet, [[0, -2, 1, 2, 3, 4, -2], [0, 5, 0]])  # a ferries to east first
    assert ev.uavs[0].trip_sites == ((0, 1), (1, 1))
    assert ev.uavs[0].evaluation.trips[0].points == [] and ev.uavs[0].evaluation.trips[0].distance_m == 6000.0
    for routes, match in (
        ([[0, 1, -2, -2, 3, 4, -2], [0, 2, -2, 5, 0]], "twice in a row"),
        ([[0, 1, -2, 3, 4], [0, 2, -2, 5, 0]], "end at a charging site"),
        ([[0, 1, -3, 3, 4, -2], [0, 2, -2, 5, 0]], "neither a site"),
        ([[0, 1, -2, 3, 4, -2], [0, 2, -2, 0]], "points no UAV visits"),
    ):
        with pytest.raises(InfeasibleRouteError, match=match):
            evaluate_fleet(fleet, routes)
    far = FleetInstance.build(
        (0, 0), [(1000, 0)], [FleetUav("a")], sites=[ChargingSite("far", np.array([25000.0, 0.0]))]
    )
    with pytest.raises(InfeasibleRouteError, match="safe range"):
        evaluate_fleet(far, [[0, 1, -2]])


def test_pads_are_checked_per_site():
    two = [PadUse(0, "charge", 0, 0.0, 10.0, 0, site=1), PadUse(1, "charge", 0, 5.0, 15.0, 0, site=1)]
    assert any("site 1" in p and "at once" in p for p in schedule_problems([1, 1], two))
    apart = [
        PadUse(0, "flight", 0, -5.0, 0.0, site=0),
        PadUse(0, "charge", 0, 0.0, 10.0, 0, site=0),
        PadUse(1, "flight", 0, 0.0, 5.0, site=1),
        PadUse(1, "charge", 0, 5.0, 15.0, 0, site=1),
    ]
    assert schedule_problems([1, 1], apart) == []
    assert schedule_problems([1, 0], apart)  # site 1 without a pad


def test_bad_sites_name_the_field_and_indices():
    u, v = FleetUav("a", UAV), FleetUav("b", UAV)

    def build(sites, uavs=(u, v), points=POINTS):
        return FleetInstance.build((0, 0), points, list(uavs), charger=CHARGER, sites=sites)

    s = ChargingSite("s", np.array([6000.0, 0.0]))
    with pytest.raises(FleetError) as err:
        build([s, ChargingSite("t", np.array([1.0, 0.0])), ChargingSite("s", np.array([2.0, 0.0]))])
    assert err.value.field == "chargers[2].id" and err.value.site_indices == [0, 2]
    with pytest.raises(FleetError) as err:
        build([dataclasses.replace(s, pads=0)])
    assert err.value.field == "chargers[0].pads"
    with pytest.raises(FleetError) as err:
        build([dataclasses.replace(s, id="base")])
    assert err.value.field == "chargers[0].id"
    weak = ChargingSite("w", np.array([6000.0, 0.0]), 1, ChargerParams(tx_power_dbw=-10.0))
    with pytest.raises(FleetError) as err:
        build([s, weak])
    assert err.value.field == "chargers[1]" and err.value.uav_indices == [0]
    assert err.value.site_indices == [1] and "'w'" in err.value.message
    with pytest.raises(FleetError) as err:
        build([s], points=[(1000, 0), (30000, 0), (-15000, 0)])
    assert err.value.field == "points" and err.value.point_indices == [2, 3]
    lost = FleetUav("b", UAV, StartState.at(3000, 30000, 0.3))
    with pytest.raises(FleetError) as err:
        build([s], uavs=(u, lost))
    assert err.value.field == "uavs[1].start" and err.value.uav_indices == [1]
    # a start far from the base but near a site is fine
    near = FleetUav("b", UAV, StartState.at(16000, 0, 0.3))
    build([ChargingSite("s", np.array([15000.0, 0.0]))], uavs=(u, near))


def test_a_point_beyond_the_base_is_served_through_ferries():
    sites = [ChargingSite("mid", np.array([15000.0, 0.0])), ChargingSite("far", np.array([30000.0, 0.0]))]
    fleet = FleetInstance.build((0, 0), [(1000, 0), (32000, 0)], [FleetUav("a"), FleetUav("b")], sites=sites)
    assert not base_only_servable(fleet, 2)
    plan = plan_fleet(fleet, PLANNER, OPTIONS, Budget.start(300))
    ev = evaluate_fleet(fleet, plan.routes)
    route = next(r for r in plan.routes if 2 in r)
    assert -2 in route and -3 in route  # via mid to far
    assert ev.cost == pytest.approx(plan.cost, rel=1e-9)


def base_only_servable(fleet: FleetInstance, point: int) -> bool:
    return bool(fleet.site_reach()[:, point, 0].any())


def random_site_fleet(seed: int, n_sites: int, start: bool = False, pads: int = 1) -> FleetInstance:
    rng = np.random.default_rng(seed)
    n, n_uavs = int(rng.integers(30, 71)), int(rng.integers(2, 5))
    points = rng.uniform(-8000, 8000, (n, 2)) * np.array([1.0, 0.6])
    xy = [(7000.0, 0.0), (-7000.0, 0.0), (0.0, 6000.0)][: n_sites - 1]
    charger = ChargerParams(max_charge_power_w=87.6)
    sites = [ChargingSite(f"s{k}", np.array(p), int(rng.integers(1, 3)), charger) for k, p in enumerate(xy)]
    uavs = [
        FleetUav(
            f"u{i}",
            UavParams(battery_wh=float(rng.choice([43.8, 35.0])), speed_mps=float(rng.choice([10, 12]))),
        )
        for i in range(n_uavs)
    ]
    if start:
        uavs[0] = FleetUav("u0", uavs[0].uav, StartState.at(6500.0, -800.0, 0.5))
    return FleetInstance.build((0, 0), points, uavs, charger=charger, pads=pads, sites=sites)


@pytest.mark.parametrize("seed", range(6))
def test_planned_site_fleets_pass_the_evaluator_within_the_budget(seed):
    fleet = random_site_fleet(seed, 2 + seed % 2, start=seed % 3 == 0)
    plan = plan_fleet(fleet, PLANNER, OPTIONS, Budget.start(300))
    ev = evaluate_fleet(fleet, plan.routes)
    assert ev.cost == pytest.approx(plan.cost, rel=1e-9)
    assert plan.compute_ms < 300 + 150
    naive = round_robin_plan(fleet, PLANNER, OPTIONS, Budget.start(300))
    assert ev.cost[0] <= naive.cost[0] * (1 + 1e-9)


def test_three_sites_beat_the_base_alone():
    fleet = random_site_fleet(7, 3)
    sites = evaluate_fleet(fleet, plan_fleet(fleet, PLANNER, OPTIONS, Budget.start(400)).routes)
    alone = base_only(fleet)
    base = evaluate_fleet(alone, plan_fleet(alone, PLANNER, OPTIONS, Budget.start(400)).routes)
    assert sites.makespan_s < 0.95 * base.makespan_s


def test_total_time_objective_with_sites():
    fleet = dataclasses.replace(random_site_fleet(2, 3), objective="total_time")
    plan = plan_fleet(fleet, PLANNER, OPTIONS, Budget.start(300))
    assert evaluate_fleet(fleet, plan.routes).cost == pytest.approx(plan.cost, rel=1e-9)


# ------------------------------------------------------------------------------------------- API

POWERS = {"flight_power_w": 60.0, "hover_power_w": 80.0}
REQUEST = {
    "base": {"x": 0.0, "y": 0.0},
    "points": [{"x": float(x), "y": float(y)} for x, y in POINTS],
    "uavs": [{"id": "a", **POWERS}, {"id": "b", **POWERS, "start": {"x": 500.0, "y": 0.0, "soc": 0.9}}],
    "charger": {"max_charge_power_w": 100.0},
    "chargers": [{"id": "east", "x": 6000.0, "y": 0.0, "pads": 2, "max_charge_power_w": 50.0}],
    "latency_budget_ms": 300,
}


def request(**changes):
    body = copy.deepcopy(REQUEST)
    body.update(changes)
    return body


def test_api_answer_with_sites_passes_the_evaluator(client):
    r = client.post("/route", json=request())
    assert r.status_code == 200, r.text
    body = r.json()
    site = ChargingSite("east", np.array([6000.0, 0.0]), 2, ChargerParams(max_charge_power_w=50.0))
    fleet = FleetInstance.build(
        (0, 0),
        POINTS,
        [FleetUav("a", UAV), FleetUav("b", UAV, StartState.at(500.0, 0.0, 0.9))],
        charger=CHARGER,
        sites=[site],
    )
    ev = evaluate_fleet(fleet, [entry["route"] for entry in body["fleet"]])
    assert body["makespan_s"] == pytest.approx(ev.makespan_s, rel=1e-9)
    assert body["sites"] == [
        {"id": "base", "index": 0, "pads": 1, "x": 0.0, "y": 0.0},
        {"id": "east", "index": -2, "pads": 2, "x": 6000.0, "y": 0.0},
    ]
    for entry, figures in zip(body["fleet"], ev.uavs):
        assert entry["finish_s"] == pytest.approx(figures.finish_s, rel=1e-9)
        for trip, (origin, land) in zip(entry["trips"], figures.trip_sites):
            assert trip["to_site"] == ("base", "east")[land]
            assert trip["from_site"] == (None if origin < 0 else ("base", "east")[origin])
    assert body["fleet"][1]["trips"][0]["from_site"] is None
    assert {e["site"] for e in body["timeline"]} <= {"base", "east"}
    assert body["decoding"]["strategy"].startswith("sites+")
    assert body["decoding"]["wall_ms"] <= 300 + 100


def test_geojson_with_sites_lands_each_trip_where_the_answer_says(client):
    r = client.post("/route?format=geojson", json=request(origin={"lat": 48.137, "lon": 11.575}))
    assert r.status_code == 200, r.text
    features = r.json()["features"]
    (east,) = [f for f in features if f["properties"]["kind"] == "site"]
    assert east["properties"] == {"kind": "site", "id": "east", "index": -2, "pads": 2}
    lon, lat = east["geometry"]["coordinates"]  # 6 km east of the base
    assert lat == pytest.approx(48.137, abs=1e-4)  # the tangent plane bends away from the parallel
    assert (lon - 11.575) * 111320.0 * np.cos(np.radians(48.137)) == pytest.approx(6000.0, rel=2e-3)
    where = {"base": [11.575, 48.137], "east": [lon, lat]}
    trips = [f for f in features if f["properties"]["kind"] == "trip"]
    assert trips and {f["properties"]["to_site"] for f in trips} <= {"base", "east"}
    for f in trips:
        line, props = f["geometry"]["coordinates"], f["properties"]
        assert line[-1] == pytest.approx(where[props["to_site"]], abs=1e-12)
        if props["from_site"] is not None:
            assert line[0] == pytest.approx(where[props["from_site"]], abs=1e-12)
    r = client.post("/route?format=wpl&uav_id=a", json=request(origin={"lat": 48.137, "lon": 11.575}))
    assert r.status_code == 200 and r.text.startswith("QGC WPL 110"), r.text


def test_api_one_site_answer_has_no_site_fields(client):
    body = request()
    body.pop("chargers")
    r = client.post("/route", json=body)
    assert r.status_code == 200
    answer = r.json()
    assert "sites" not in answer and all("site" not in e for e in answer["timeline"])
    assert all("to_site" not in t for entry in answer["fleet"] for t in entry["trips"])


@pytest.mark.parametrize(
    ("chargers", "field"),
    [
        ([{"id": "e", "x": 1.0, "y": 0.0}, {"id": "e", "x": 2.0, "y": 0.0}], "chargers[1].id"),
        ([{"id": "e", "x": 1.0, "y": 0.0, "pads": 0}], "chargers[0].pads"),
        ([{"id": "e", "lat": 1.0, "lon": 0.0}], "chargers[0]"),
        ([{"id": "e", "x": 1.0, "y": 0.0, "hover_height_m": 5000.0}], "chargers[0]"),
        ([{"id": "e", "x": 1.0, "y": 0.0, "frequency_hz": -1.0}], "chargers[0].frequency_hz"),
        ([{"id": "base", "x": 1.0, "y": 0.0}], "chargers[0].id"),
        ([{"id": "e", "x": 1.0, "y": 0.0, "color": "red"}], "chargers[0].color"),
    ],
)
def test_api_bad_sites_are_422_naming_the_field(client, chargers, field):
    r = client.post("/route", json=request(chargers=chargers))
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field


def test_api_duplicate_site_ids_name_both_indices(client):
    chargers = [{"id": "e", "x": 1.0, "y": 0.0}, {"id": "e", "x": 2.0, "y": 0.0}]
    r = client.post("/route", json=request(chargers=chargers))
    assert r.json()["details"][0]["site_indices"] == [0, 1]


def test_api_point_no_uav_serves_from_any_site_and_lost_start(client):
    points = [*REQUEST["points"], {"x": 0.0, "y": 30000.0}]
    r = client.post("/route", json=request(points=points))
    assert r.status_code == 422 and r.json()["field"] == "points" and r.json()["point_indices"] == [6]
    uavs = [REQUEST["uavs"][0], {"id": "b", **POWERS, "start": {"x": 0.0, "y": 30000.0, "soc": 0.3}}]
    r = client.post("/route", json=request(uavs=uavs))
    assert r.status_code == 422 and r.json()["field"] == "uavs[1].start"


def test_api_single_uav_with_chargers_is_422_and_include_geojson_has_the_sites(client):
    body = request(uav=POWERS)
    body.pop("uavs")
    r = client.post("/route", json=body)
    assert r.status_code == 422 and r.json()["field"] == "chargers"
    r = client.post("/route", json=request(origin={"lat": 50.0, "lon": 8.0}, include_geojson=True))
    assert r.status_code == 200, r.text
    kinds = [f["properties"]["kind"] for f in r.json()["geojson"]["features"]]
    assert kinds.count("site") == 1 and kinds.count("base") == 1


def test_api_lat_lon_sites(client):
    body = {
        "base": {"lat": 50.0, "lon": 8.0},
        "points": [{"lat": 50.0, "lon": 8.07}, {"lat": 50.01, "lon": 8.09}, {"lat": 50.0, "lon": 8.01}],
        "uavs": [{"id": "a"}, {"id": "b"}],
        "chargers": [{"id": "east", "lat": 50.0, "lon": 8.08}],
        "latency_budget_ms": 200,
    }
    r = client.post("/route", json=body)
    assert r.status_code == 200, r.text
    sites = r.json()["sites"]
    assert sites[1]["lat"] == pytest.approx(50.0) and sites[1]["lon"] == pytest.approx(8.08)
    assert sites[1]["x"] == pytest.approx(5736, rel=1e-3)  # 0.08 deg of longitude at 50 N
    r = client.post("/route?format=geojson", json=body)
    assert r.status_code == 200, r.text
    (east,) = [f for f in r.json()["features"] if f["properties"]["kind"] == "site"]
    assert east["geometry"]["coordinates"] == [8.08, 50.0]  # the request's own position


@pytest.fixture(scope="module")
def learned():
    from pathlib import Path

    from service.planning.learned import LearnedPlanner

    planner = LearnedPlanner.load(Path(__file__).resolve().parents[1] / "checkpoints" / "policy", threads=1)
    planner.warm_up()
    return planner


def test_learned_trips_with_sites_within_the_budget(learned):
    fleet = random_site_fleet(21, 3, start=True)
    plan = plan_fleet(fleet, learned, PlanOptions(), Budget.start(250))
    assert evaluate_fleet(fleet, plan.routes).cost == pytest.approx(plan.cost, rel=1e-9)
    assert plan.compute_ms < 250 + 100


@pytest.mark.parametrize("recharge_after_last_trip", [False, True])
def test_a_fleet_of_one_with_sites(recharge_after_last_trip):
    rng = np.random.default_rng(3)
    points = rng.uniform(-6000, 6000, (25, 2))
    sites = [ChargingSite("e", np.array([5000.0, 0.0])), ChargingSite("w", np.array([-5000.0, 0.0]), 2)]
    fleet = FleetInstance.build(
        (0, 0),
        points,
        [FleetUav("solo", UAV, StartState.at(4000.0, 3000.0, 0.4))],
        charger=CHARGER,
        sites=sites,
        recharge_after_last_trip=recharge_after_last_trip,
    )
    plan = plan_fleet(fleet, PLANNER, OPTIONS, Budget.start(200))
    ev = evaluate_fleet(fleet, plan.routes)
    assert ev.cost == pytest.approx(plan.cost, rel=1e-9)
    assert plan.routes[0][0] == -1 and ev.uavs[0].total_wait_s == 0.0
    alone = evaluate_fleet(
        base_only(fleet), plan_fleet(base_only(fleet), PLANNER, OPTIONS, Budget.start(200)).routes
    )
    assert ev.makespan_s <= alone.makespan_s * (1 + 1e-9)


def test_worked_example_missions_charge_and_land_at_the_site_each_trip_ends_at():
    """Section 8's worked example as QGroundControl missions: a charges 200 s over east and ends
    there (NAV_LAND, not RTL home); b lands at east, waits 100 s, charges 340 s, flies home (RTL)."""
    from fleet_support import given_answer

    from service.api.fleet import uav_mission

    fleet = east(charger=dataclasses.replace(CHARGER, hover_height_m=3.0))
    sites = [{"id": "east", "x": 6000.0, "y": 0.0, "hover_height_m": 3.0}]
    body, frame, request = given_answer(fleet, ROUTES, POINTS, chargers=sites)

    def items(uav):
        mission = uav_mission("plan", fleet, frame, body, request, uav)["mission"]["items"]
        return [(i["command"], i["params"][0], round(i["params"][5], 5), i["params"][6]) for i in mission]

    lon_east = round(items("a")[3][2], 5)
    assert lon_east == pytest.approx(11.575 + 6000.0 / (111320.0 * np.cos(np.radians(48.137))), abs=2e-4)
    base_hover = CHARGER.hover_height_m
    a, b = items("a"), items("b")
    assert [c for c, *_ in a] == [22, 178, 16, 16, 19, 16, 16, 16, 21]
    assert a[4] == (19, pytest.approx(200.0), lon_east, 3.0)  # a's charge over east, at east's height
    assert a[7][2] == lon_east and a[8] == (21, 0.0, lon_east, 0.0)  # ends at east: lands there
    assert [c for c, *_ in b] == [22, 178, 16, 16, 21, 93, 22, 19, 16, 20]
    assert b[4] == (21, 0.0, lon_east, 0.0) and b[5][:2] == (93, pytest.approx(100.0))
    assert b[6] == (22, 0.0, lon_east, 3.0) and b[7] == (19, pytest.approx(340.0), lon_east, 3.0)
    assert base_hover != 3.0  # (east's own hover height, not the base's)


def test_committed_points_with_sites_are_a_422_naming_the_uav(client):
    uavs = [REQUEST["uavs"][0], {**REQUEST["uavs"][1], "committed": [1]}]
    r = client.post("/route", json=request(uavs=uavs))
    assert (
        r.status_code == 422
        and r.json()["field"] == "uavs[1].committed"
        and "not supported" in r.json()["error"]
    )
