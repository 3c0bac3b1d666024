"""Shared by the fleet tests: a fleet answer's body for given routes, and its request, as the API
builds them (for the exports)."""

from __future__ import annotations

from service.api.fleet import fleet_body
from service.api.schemas import RouteRequest
from service.core.fleet import evaluate_fleet
from service.planning.fleet import FleetPlan
from service.planning.frame import GeoFrame

ORIGIN = {"lat": 48.137, "lon": 11.575}


def given_answer(fleet, routes, points, **request_fields) -> tuple[dict, GeoFrame, RouteRequest]:
    """(body, frame, request) of `fleet` flying `routes`: an x/y request of `points` around ORIGIN
    with UAVs a, b... and `request_fields` (e.g. `chargers`)."""
    evaluation = evaluate_fleet(fleet, routes)
    plan = FleetPlan(routes, (evaluation.makespan_s,), "given", 0.0, 0.0, [], None)
    frame = GeoFrame([None] * len(points), origin_deg=(ORIGIN["lat"], ORIGIN["lon"]))
    request = RouteRequest.model_validate(
        {
            "base": {"x": 0, "y": 0},
            "points": [{"x": x, "y": y} for x, y in points],
            "uavs": [{"id": u.id} for u in fleet.uavs],
            "origin": ORIGIN,
            **request_fields,
        }
    )
    return fleet_body(fleet, frame, evaluation, plan), frame, request
