"""The OR-Tools fleet peer of the fleet benchmark (benchmarks/peers/ortools_fleet.py, issue #32).

The worked example of PROBLEM.md section 7: two identical UAVs (6 J/m, hover charge 100 W), one
pad, points at 1000 m and 4000 m on the four half-axes. Section 7's routes (two trips each) give a
makespan of 2240 s; they illustrate the pad rule and are not optimal. The optimum is 1365.685 s:

- lower bound: one of the two UAVs serves at least two of the four far points (4000 m out), and
  those are at least 4000 sqrt(2) = 5656.85 m apart. In one trip that UAV flies at least
  4000 + 5656.85 + 4000 = 13 656.85 m (1365.685 s); in two trips at least 2 x 8000 m (1600 s).
- reached: a `[0, 2, 1, 5, 6, 0]`, b `[0, 4, 3, 7, 8, 0]` (each 13 656.85 m <= the safe range
  0.8 x 157 680 / 6 = 21 024 m, one trip each so no recharge counts and no pad is needed).
"""

from __future__ import annotations

import math

import pytest

from benchmarks.fleet import PEER, summary_markdown
from benchmarks.peers.ortools_fleet import Layout, run_fleet_ortools, type_matrices
from service.core.charging import ChargerParams
from service.core.fleet import FleetInstance, FleetUav, evaluate_fleet
from service.core.start import StartState
from service.core.uav import UavParams

EXAMPLE_UAV = UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0)
EXAMPLE_CHARGER = ChargerParams(max_charge_power_w=100.0)
EXAMPLE_POINTS = [(4000, 0), (1000, 0), (-4000, 0), (-1000, 0), (0, 4000), (0, 1000), (0, -4000), (0, -1000)]
OPTIMUM_S = (8000.0 + 4000.0 * math.sqrt(2.0)) / 10.0  # 1365.685 s, see the module docstring
SECTION_7_ROUTES_S = 2240.0


def example_fleet(pads: int = 1) -> FleetInstance:
    uavs = [FleetUav("a", EXAMPLE_UAV), FleetUav("b", EXAMPLE_UAV)]
    return FleetInstance.build((0, 0), EXAMPLE_POINTS, uavs, charger=EXAMPLE_CHARGER, pads=pads)


def test_recharge_estimate_of_a_section_7_trip_by_hand():
    # trip 0 -> 1 (4000, 0) -> 2 (1000, 0) -> a base copy: 8000 m, 800 s, 48 000 J spent; the
    # credit on the 1000 m final leg is min(E_fly = 16 000 J, 2 x 6 x 1000 = 12 000 J), so the
    # model counts (48 000 - 12 000) / 100 = 360 s of recharge, above the true 320 s
    fleet = example_fleet()
    layout = Layout(8, True, 1)  # base 0, points 1-8, as the last trip 9-16, a stop: 17 (in), 18 (out)
    legs, time_ms, flight_ms = type_matrices(fleet, 0, layout)
    copy = 17
    assert time_ms[0, 1] == 640_000  # 400 s + 24 000 J / 100 W
    assert time_ms[1, 2] == 480_000  # 300 s + 18 000 J / 100 W
    assert time_ms[2, copy] == 40_000  # 100 s + (6 000 - 12 000) J / 100 W
    assert time_ms[0, 1] + time_ms[1, 2] + time_ms[2, copy] == 1_160_000  # 800 s + 360 s
    assert time_ms[2, 0] == 40_000  # into the end depot: the same final-leg credit
    assert flight_ms[0, 1] + flight_ms[1, 2] + flight_ms[2, 0] == 800_000
    assert legs[0, 1] == legs[0, 9] == 4_000_000  # mm
    # the same points as the last trip flown (nodes 9, 10): no recharge counted, flight only
    assert time_ms[0, 9] + time_ms[9, 10] + time_ms[10, copy] == 800_000
    assert time_ms[0, 9] + time_ms[9, 10] + time_ms[10, 0] == 800_000


@pytest.mark.slow
def test_peer_on_the_worked_example_passes_the_evaluator_and_is_at_least_the_optimum():
    fleet = example_fleet()
    run = run_fleet_ortools(fleet, time_limit_ms=1000.0)
    assert run.routes is not None
    ev = evaluate_fleet(fleet, run.routes)  # raises if any rule is broken
    assert sorted(p for r in run.routes for p in r if p) == list(range(1, 9))
    assert ev.makespan_s >= OPTIMUM_S - 1e-6
    assert ev.makespan_s <= SECTION_7_ROUTES_S
    assert ev.makespan_s == pytest.approx(OPTIMUM_S, abs=0.01)  # OR-Tools finds it on 8 points
    # no pads in its model, and its recharge estimate is an upper bound: with a pad per UAV
    # (no waits) the evaluator's makespan is at most the model's
    assert evaluate_fleet(example_fleet(pads=2), run.routes).makespan_s <= run.model_makespan_s + 1e-3
    assert run.total_s < 3.0


@pytest.mark.slow
def test_peer_respects_each_uavs_own_range_on_a_mixed_fleet():
    # UAV "small" has a 10 Wh battery: 0.8 x 36 000 / 6 = 4800 m per trip, so it can serve only
    # the points at 1000 m; "big" serves the rest
    small = UavParams(flight_power_override_w=60.0, hover_power_override_w=80.0, battery_wh=10.0)
    uavs = [FleetUav("big", EXAMPLE_UAV), FleetUav("small", small)]
    fleet = FleetInstance.build((0, 0), EXAMPLE_POINTS, uavs, charger=EXAMPLE_CHARGER, pads=1)
    run = run_fleet_ortools(fleet, time_limit_ms=500.0)
    assert run.routes is not None
    evaluate_fleet(fleet, run.routes)
    assert {p for p in run.routes[1] if p} <= {2, 4, 6, 8}
    started = [FleetUav("a", EXAMPLE_UAV, StartState.at(500.0, 0.0, 0.9))]
    with pytest.raises(ValueError, match="start at the base"):
        run_fleet_ortools(FleetInstance.build((0, 0), EXAMPLE_POINTS[:2], started), 100.0)


def test_summary_counts_a_failed_peer_and_compares_at_the_same_budget():
    cell = {"preset": "limited", "set": "clustered", "n": 50, "uavs": 2, "pads": 1}

    def row(method, budget, makespan, status="ok"):
        return {
            **cell,
            "method": method,
            "budget_ms": budget,
            "makespan_s": makespan,
            "wall_ms": budget,
            "status": status,
        }

    rows = [
        row("auto", 200, 900.0),
        row("round-robin", 200, 1000.0),
        row(PEER, 200, "", "failed: no solution in time"),
        row("auto", 1000, 800.0),
        row("round-robin", 1000, 1000.0),
        row(PEER, 1000, 1000.0),
        row(PEER, 10000, 700.0),
    ]
    text = summary_markdown(rows, "classical")
    # same budget: auto better at 200 ms (the peer failed) and at 1 s (800 / 1000)
    assert "auto vs peer at the same budget: better in 2/2 cells, mean ratio 0.800 (peer failed in 1)" in text
    assert "auto at 1000 ms vs peer at 10 s: better in 0/1 cells, mean ratio 1.143" in text
    assert (
        "| limited | clustered | 50 | 2 | 1 | 200 | 900 | 1000 | 0.900 | 200 | failed | - | 200 | 700 |"
        in text
    )
