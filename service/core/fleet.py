"""Several UAVs sharing the charging pads at the base (PROBLEM.md section 7) and at further
charging sites (section 8: `ChargingSite`, route index -(k+1) for site k).

`FleetInstance` holds the shared points, the UAVs (each with an id, its own `UavParams` and an
optional start) and the number of pads at the base. `evaluate_fleet` is the independent fleet
evaluator: each UAV's route is checked and costed by the single-UAV evaluator on a per-UAV
`Instance` (the base and that UAV's points), then the pad schedule is simulated event by event
(first come, first served by arrival time at the base, ties by the UAV's place in the list; a
UAV that finds every pad busy waits landed, spending no energy), and the schedule is checked:
never more UAVs charging than pads at any instant, nobody waiting while a pad is free, nobody
served before an earlier arrival. It reports waits, finish times, the makespan and the total.

The fleet instance lives in `fleet_instance`, the pad schedule and its checks in `fleet_pads`, the
evaluator in `fleet_evaluate`; this module re-exports them (the names callers import from here).
"""

from __future__ import annotations

from service.core.fleet_evaluate import (
    FleetEvaluation,
    UavFigures,
    evaluate_fleet,
    fleet_route_problems,
)
from service.core.fleet_instance import (
    BASE_SITE_ID,
    OBJECTIVES,
    ChargingSite,
    FleetError,
    FleetInstance,
    FleetUav,
    node_site,
    site_node,
)
from service.core.fleet_pads import TIME_TOL_S, PadUse, schedule_problems, simulate_pads

__all__ = [
    "BASE_SITE_ID",
    "OBJECTIVES",
    "TIME_TOL_S",
    "ChargingSite",
    "FleetError",
    "FleetEvaluation",
    "FleetInstance",
    "FleetUav",
    "PadUse",
    "UavFigures",
    "evaluate_fleet",
    "fleet_route_problems",
    "node_site",
    "schedule_problems",
    "simulate_pads",
    "site_node",
]
