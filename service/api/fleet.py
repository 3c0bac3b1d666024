"""POST /route with `uavs`: the request as a FleetInstance, planned, re-checked, as a FleetResponse.

PROBLEM.md sections 7 and 8 and docs/API.md ("Fleets"). `service.api.routes` hands a request with
`uavs` here; a request with `uav` alone never comes here (its response is unchanged). With
`chargers` (several charging sites) the body adds `sites`, each trip's `from_site` / `to_site` and
each timeline entry's `site`; without it the body is exactly section 7's.
"""

from __future__ import annotations

import json
import logging
import math
import re
from dataclasses import replace
from typing import Any

import numpy as np

from service.api.convert import (
    build_response,
    check_points,
    local_positions_m,
    plan_options,
    uav_params,
    unusable_field,
)
from service.api.errors import ApiError, from_instance_error, unusable_parameters
from service.api.planning import PlannerState, request_budget, requested_budget_ms
from service.api.schemas import LatLonChargingSite, LatLonPoint, LatLonStart, RouteRequest
from service.api.settings import Settings
from service.core.charging import ChargerParams
from service.core.evaluate import InfeasibleRouteError
from service.core.fleet import (
    ChargingSite,
    FleetError,
    FleetEvaluation,
    FleetInstance,
    FleetUav,
    UavFigures,
    evaluate_fleet,
    site_node,
)
from service.core.geo import local_m_to_wgs84, wgs84_to_local_m
from service.core.instance import DEFAULT_MAX_POINTS, InstanceError
from service.core.physics import ParameterError
from service.core.start import StartState
from service.formats.fleet import fleet_geojson
from service.planning import GeoFrame
from service.planning.fleet import FleetPlan, plan_fleet
from service.timing import TIMING, Budget

log = logging.getLogger("uav_route.fleet")


def request_to_fleet(request: RouteRequest, max_points: int) -> tuple[FleetInstance, GeoFrame]:
    """Validate beyond the schema and build the fleet; raises InstanceError (FleetError) naming the field."""
    _check_fleet_fields(request)
    check_points(request, max_points)
    geographic = isinstance(request.base, LatLonPoint)
    xy, lat_lon, _ = local_positions_m(request)
    uavs = [_fleet_uav(i, spec, geographic, lat_lon) for i, spec in enumerate(request.uavs or [])]
    try:
        charger = ChargerParams(**request.charger.model_dump())
    except ParameterError as err:
        raise InstanceError(err.field, err.message) from None
    hover_s = [p.hover_s for p in request.points]
    sites = [_site(k, spec, request, geographic, lat_lon) for k, spec in enumerate(request.chargers or [])]
    fleet = FleetInstance.build(
        xy[0],
        xy[1:],
        uavs,
        charger=charger,
        pads=request.pads,
        hover_s=hover_s if any(hover_s) else None,
        recharge_after_last_trip=request.recharge_after_last_trip,
        objective=request.objective,
        max_points=max_points,
        sites=sites,
    )
    origin = None if request.origin is None else (request.origin.lat, request.origin.lon)
    frame = GeoFrame(
        point_ids=[p.id for p in request.points],
        lat_lon_deg=lat_lon,
        origin_deg=origin,
        altitude_m=request.altitude_m,
    )
    return fleet, frame


def _check_fleet_fields(request: RouteRequest) -> None:
    """The single-UAV fields a fleet request must not give."""
    if "uav" in request.model_fields_set:
        raise FleetError("uav", "give either `uav` (one UAV) or `uavs` (a fleet), not both")
    for name in ("start", "committed"):
        if getattr(request, name) is not None:
            raise FleetError(
                name, f"with `uavs`, each UAV's start is `uavs[i].start`; top-level `{name}` is for `uav`"
            )


def _site(k: int, spec, request: RouteRequest, geographic: bool, lat_lon) -> ChargingSite:
    """`chargers[k]` of the request as a ChargingSite: its position in the request's local frame, its
    charger (the top-level `charger` with the fields the site gives)."""
    where = f"chargers[{k}]"
    if isinstance(spec, LatLonChargingSite) != geographic:
        raise FleetError(
            where, "a site must use the request's coordinate kind (x/y or lat/lon)", site_indices=[k]
        )
    if geographic:
        lat0, lon0 = lat_lon[0]
        position = wgs84_to_local_m(np.array([spec.lat]), np.array([spec.lon]), lat0, lon0)[0]
    else:
        position = np.array([spec.x, spec.y], dtype=np.float64)
    fields = request.charger.model_dump()
    for name in fields:
        value = getattr(spec, name)
        if name in spec.model_fields_set and (value is not None or name == "max_charge_power_w"):
            fields[name] = value
    try:
        charger = ChargerParams(**fields)
    except ParameterError as err:
        raise FleetError(f"{where}.{err.field.split('.')[-1]}", err.message, site_indices=[k]) from None
    return ChargingSite(spec.id, position, spec.pads, charger)


def _fleet_uav(i: int, spec, geographic: bool, lat_lon) -> FleetUav:
    """`uavs[i]` of the request as a FleetUav (its start in the request's local frame)."""
    try:
        params = uav_params(spec)
    except ParameterError as err:
        raise FleetError(f"uavs[{i}].{err.field.split('.')[-1]}", err.message, uav_indices=[i]) from None
    start = None
    if spec.start is not None:
        if isinstance(spec.start, LatLonStart) != geographic:
            raise FleetError(
                f"uavs[{i}].start", "the start must use the request's coordinate kind (x/y or lat/lon)"
            )
        if geographic:
            lat0, lon0 = lat_lon[0]
            position = wgs84_to_local_m(np.array([spec.start.lat]), np.array([spec.start.lon]), lat0, lon0)[0]
        else:
            position = np.array([spec.start.x, spec.start.y], dtype=np.float64)
        start = StartState(position, spec.start.soc, tuple(spec.committed or ()))
    return FleetUav(spec.id, params, start)


def fleet_error(err: InstanceError) -> ApiError:
    error = from_instance_error(err)
    uav_indices = getattr(err, "uav_indices", None)
    site_indices = getattr(err, "site_indices", None)
    if uav_indices or site_indices:
        detail: dict[str, Any] = {"field": err.field, "message": err.message}
        if uav_indices:
            detail["uav_indices"] = uav_indices
        if site_indices:
            detail["site_indices"] = site_indices
        error.details = [detail]
        if error.reason == "invalid_instance":
            error.reason = "fleet"
    return error


def route_fleet(
    request: RouteRequest,
    fmt: str,
    state: PlannerState,
    settings: Settings,
    started: float,
    uav_id: str | None = None,
):
    """The fleet answer as bytes (JSON, or the mission of UAV `uav_id` for plan and wpl) and the
    strategy label; raises ApiError for bad input."""
    geographic_export = _check_export(request, fmt)
    if fmt in MISSION_FORMATS:
        uav_id = mission_uav(request, uav_id)
    elif uav_id is not None:
        raise ApiError(
            422,
            f"uav_id: picks the UAV of a plan or wpl export, not of format={fmt}",
            "format_input",
            "uav_id",
        )
    fleet, frame = _request_fleet(request, settings.max_points)
    budget = _fleet_budget(request, settings, started, fleet)
    plan, evaluation, fallback_reason = _plan_checked(fleet, state, plan_options(request), budget)
    body = fleet_body(fleet, frame, evaluation, plan, fallback_reason)
    body["decoding"]["wall_ms"] = round(budget.elapsed_ms(), 3)
    if not _finite(body):
        raise ApiError(
            422,
            "the uav/charger parameters overflow the reported figures (non-finite times or energies)",
            "invalid_instance",
            "uavs",
        )
    if fmt in MISSION_FORMATS:
        return _mission_bytes(fmt, fleet, frame, body, request, uav_id), plan.strategy
    if geographic_export:
        collection = _geojson(fleet, frame, body, request)
        if fmt == "geojson":
            return json.dumps(collection, allow_nan=False).encode("utf-8"), plan.strategy
        body["geojson"] = collection
    return json.dumps(body, allow_nan=False).encode("utf-8"), plan.strategy


def _check_export(request: RouteRequest, fmt: str) -> bool:
    """Refuse the exports a fleet answer lacks; whether the answer carries a geographic export."""
    geographic_export = fmt in ("geojson", *MISSION_FORMATS) or request.include_geojson
    if geographic_export and not isinstance(request.base, LatLonPoint) and request.origin is None:
        raise ApiError(
            422,
            f"origin: a {'geojson' if fmt == 'json' else fmt} export of an x/y request needs `origin`, "
            "the base station's WGS84 position",
            "missing_origin",
            "origin",
        )
    return geographic_export


MISSION_FORMATS = ("plan", "wpl")


def mission_uav(request: RouteRequest, uav_id: str | None) -> str:
    """The UAV whose mission a plan or wpl export of a fleet request is: `uav_id`, or the fleet's
    only UAV; a 422 naming `uav_id` when it is missing with several UAVs or names none of them."""
    ids = [spec.id for spec in request.uavs or []]
    if uav_id is None and len(ids) == 1:
        return ids[0]
    if uav_id is None or uav_id not in ids:
        said = "is needed" if uav_id is None else f"{uav_id!r} is not a UAV of this request"
        raise ApiError(
            422,
            f"uav_id: a plan or wpl export is one UAV's mission; uav_id {said} (one of {', '.join(ids)})",
            "format_input",
            "uav_id",
        )
    return uav_id


def uav_mission(
    fmt: str, fleet: FleetInstance, frame: GeoFrame, body: dict[str, Any], request: RouteRequest, uav_id: str
):
    """UAV `uav_id`'s mission of a fleet answer in `fmt` (plan: a dict, wpl: text): its entry of the
    body rendered as a single-UAV route on its own instance over all the fleet's points (route
    indices are the fleet's), with its waits for a pad and its landings at other charging sites
    (service.formats.qgc)."""
    from service.formats import SitePlace, render

    i = next(k for k, u in enumerate(fleet.uavs) if u.id == uav_id)
    instance = fleet.uav_instance(i, range(1, fleet.n_points + 1))
    nodes, starts, sites = _lat_lon(fleet, frame, request)
    own = replace(frame, lat_lon_deg=np.asarray(nodes), start_lat_lon_deg=starts.get(uav_id))
    places = {
        site_node(k): SitePlace(*sites[fleet.site_id(k)], fleet.site_charger(k).hover_height_m)
        for k in range(1, fleet.n_sites)
    }
    content, _ = render(fmt, body["fleet"][i], instance, own, places)
    return content


def export_given_routes(
    fmt: str, request: RouteRequest, routes, uav_id: str | None, max_points: int
) -> tuple[bytes, str]:
    """The map page's export of a fleet answer it shows (POST /web/export): `routes`, one per UAV
    of `request.uavs` in order, checked by the core fleet evaluator as given (no new plan, so the
    file matches the map), rendered as the fleet's GeoJSON or UAV `uav_id`'s plan / wpl; the bytes
    and the file name. ApiError (422) for routes that break a rule, a bad `uav_id` or a missing
    `origin`."""
    _check_export(request, fmt)
    if fmt in MISSION_FORMATS:
        uav_id = mission_uav(request, uav_id)
    fleet, frame = _request_fleet(request, max_points)
    if not (
        isinstance(routes, list)
        and len(routes) == fleet.n_uavs
        and all(isinstance(r, list) and r and all(type(i) is int for i in r) for r in routes)
    ):
        raise ApiError(
            422,
            f"`routes` must be {fleet.n_uavs} non-empty lists of integer indices, one per UAV",
            "validation",
            "routes",
        )
    try:
        evaluation = evaluate_fleet(fleet, routes)
    except InfeasibleRouteError as err:
        raise ApiError(422, f"routes: {err}", "invalid_route", "routes") from None
    plan = FleetPlan(routes, (evaluation.makespan_s,), "given", 0.0, 0.0, [], None)
    body = fleet_body(fleet, frame, evaluation, plan)
    if fmt in MISSION_FORMATS:
        name = re.sub(r"[^A-Za-z0-9._-]", "_", uav_id) + (".plan" if fmt == "plan" else ".waypoints")
        return _mission_bytes(fmt, fleet, frame, body, request, uav_id), name
    collection = _geojson(fleet, frame, body, request)
    return json.dumps(collection, allow_nan=False, indent=2).encode("utf-8"), "fleet.geojson"


def _mission_bytes(fmt, fleet, frame, body, request, uav_id) -> bytes:
    content = uav_mission(fmt, fleet, frame, body, request, uav_id)
    return (content if isinstance(content, str) else json.dumps(content, allow_nan=False)).encode("utf-8")


def _request_fleet(request: RouteRequest, max_points: int) -> tuple[FleetInstance, GeoFrame]:
    """`request_to_fleet`, its errors as ApiError."""
    try:
        return request_to_fleet(request, max_points)
    except InstanceError as err:
        raise fleet_error(err) from None
    except (ValueError, ArithmeticError) as err:
        log.info("fleet parameters rejected: %s", err)
        raise unusable_parameters(unusable_field(request)) from None


def _fleet_budget(request: RouteRequest, settings: Settings, started: float, fleet: FleetInstance) -> Budget:
    """The planner's budget: the request's (within the server's limit) less the fleet's reserve."""
    budget_ms = requested_budget_ms(request.latency_budget_ms, settings)
    reserve_ms = TIMING.fleet_response_reserve.ms(fleet.n_points)  # beyond a route's response reserve
    return request_budget(budget_ms, started, fleet.n_points).less_ms(reserve_ms)


def _plan_checked(
    fleet: FleetInstance, state: PlannerState, options, budget: Budget
) -> tuple[FleetPlan, FleetEvaluation, str | None]:
    """The plan, its evaluation and the fallback's reason (None: the planner answered)."""
    fallback_reason = None
    try:
        plan = plan_fleet(fleet, state.planner, options, budget)
        evaluation = evaluate_fleet(fleet, plan.routes)
    except InstanceError as err:
        raise fleet_error(err) from None
    except Exception as err:
        if state.planner is state.fallback:
            raise
        log.exception("the fleet planner failed with the learned planner; classical trips instead")
        fallback_reason = f"the planner failed: {type(err).__name__}"
        plan = plan_fleet(fleet, state.fallback, options, budget)
        evaluation = evaluate_fleet(fleet, plan.routes)
    return plan, evaluation, fallback_reason


def _lat_lon(fleet: FleetInstance, frame: GeoFrame, request: RouteRequest):
    """(n+1, 2) lat/lon of the base and points, each started UAV's (lat, lon) and each charging
    site's id -> (lat, lon) (the base's included): a lat/lon request's own, or an x/y request's
    placed around `origin` (x east, y north of the base)."""
    starts: dict[str, tuple[float, float]] = {}
    sites: dict[str, tuple[float, float]] = {}
    if frame.lat_lon_deg is not None:
        for spec in request.uavs or []:
            if spec.start is not None:
                starts[spec.id] = (spec.start.lat, spec.start.lon)  # type: ignore[union-attr]
        sites["base"] = (float(frame.lat_lon_deg[0][0]), float(frame.lat_lon_deg[0][1]))
        for spec in request.chargers or []:
            sites[spec.id] = (spec.lat, spec.lon)  # type: ignore[union-attr]
        return frame.lat_lon_deg, starts, sites
    lat0, lon0 = frame.origin_deg  # type: ignore[misc]
    rel = fleet.coords_m - fleet.coords_m[0]
    nodes = local_m_to_wgs84(rel[:, 0], rel[:, 1], lat0, lon0)
    nodes[0] = (lat0, lon0)  # the base is the origin, exactly
    for u in fleet.uavs:
        if u.start is not None:
            east, north = u.start.position_m - fleet.coords_m[0]
            lat, lon = local_m_to_wgs84(np.array([east]), np.array([north]), lat0, lon0)[0]
            starts[u.id] = (float(lat), float(lon))
    site_rel = fleet.site_xy_m - fleet.coords_m[0]
    placed = local_m_to_wgs84(site_rel[:, 0], site_rel[:, 1], lat0, lon0)
    for k in range(fleet.n_sites):
        sites[fleet.site_id(k)] = (lat0, lon0) if k == 0 else (float(placed[k][0]), float(placed[k][1]))
    return nodes, starts, sites


def _geojson(fleet: FleetInstance, frame: GeoFrame, body: dict[str, Any], request: RouteRequest) -> dict:
    """The fleet answer `body` as one GeoJSON FeatureCollection (service.formats.fleet)."""
    return fleet_geojson(body, *_lat_lon(fleet, frame, request))


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


def fleet_body(
    fleet: FleetInstance,
    frame: GeoFrame,
    evaluation: FleetEvaluation,
    plan: FleetPlan,
    fallback_reason: str | None = None,
) -> dict[str, Any]:
    """The FleetResponse body; every figure from the core fleet evaluator."""
    no_names = replace(frame, point_ids=[None] * fleet.n_points, lat_lon_deg=None)
    entries = [_uav_entry(fleet, no_names, figures) for figures in evaluation.uavs]
    ids = [u.id for u in fleet.uavs]
    timeline = [
        {
            "uav": ids[e.uav],
            "kind": e.kind,
            "trip": e.trip,
            "start_s": e.start_s,
            "end_s": e.end_s,
            "pad": e.pad,
        }
        for e in evaluation.timeline
    ]
    if fleet.sites:  # section 8: where each stretch ends, each trip's sites, the sites
        for row, e in zip(timeline, evaluation.timeline):
            row["site"] = fleet.site_id(e.site)
    model = plan.model.to_dict() if plan.model is not None and hasattr(plan.model, "to_dict") else None
    body: dict[str, Any] = {
        "objective": fleet.objective,
        "makespan_s": evaluation.makespan_s,
        "total_time_s": evaluation.total_time_s,
        "flight_time_s": evaluation.flight_time_s,
        "pads": fleet.pads,
        "fleet": entries,
        "timeline": timeline,
        "decoding": {
            **plan.report(),
            "fallback": fallback_reason is not None,
            "fallback_reason": fallback_reason,
        },
        "model": model,
        "point_ids": frame.point_ids if any(i is not None for i in frame.point_ids) else None,
    }
    if frame.lat_lon_deg is not None:
        body["coordinates"] = [{"lat": float(a), "lon": float(b)} for a, b in frame.lat_lon_deg]
    if fleet.sites:
        body["sites"] = _sites(fleet, frame)
    return body


def _sites(fleet: FleetInstance, frame: GeoFrame) -> list[dict[str, Any]]:
    """Every charging site, the base first: id, route index, pads, position (metres from the base;
    and lat/lon for a WGS84 request)."""
    rel = fleet.site_xy_m - fleet.coords_m[0]
    out = []
    for k in range(fleet.n_sites):
        row: dict[str, Any] = {
            "id": fleet.site_id(k),
            "index": site_node(k),
            "pads": fleet.site_pads[k],
            "x": float(rel[k, 0]),
            "y": float(rel[k, 1]),
        }
        if frame.lat_lon_deg is not None:
            lat0, lon0 = frame.lat_lon_deg[0]
            lat, lon = local_m_to_wgs84(rel[k : k + 1, 0], rel[k : k + 1, 1], lat0, lon0)[0]
            row["lat"], row["lon"] = float(lat), float(lon)
        out.append(row)
    return out


def _uav_entry(fleet: FleetInstance, no_names: GeoFrame, figures: UavFigures) -> dict[str, Any]:
    """One UAV's entry of the body: its single-UAV response, with its waits and charge starts."""
    points = [p for p in figures.evaluation.route if p > 0]
    single = build_response(fleet.uav_instance(figures.index, points), no_names, figures.evaluation, {}, {})
    for k, trip in enumerate(single["trips"]):
        trip["wait_s"] = figures.wait_s[k]
        start = figures.charge_start_s[k]
        trip["charge_start_s"] = None if math.isnan(start) else start
        if fleet.sites:
            origin, land = figures.trip_sites[k]
            trip["from_site"] = None if origin < 0 else fleet.site_id(origin)
            trip["to_site"] = fleet.site_id(land)
    return {
        "uav": figures.id,
        "route": single["route"],
        "trips": single["trips"],
        "legs": single["legs"],
        "mission_time_s": single["mission_time_s"],
        "wait_s": figures.total_wait_s,
        "finish_s": figures.finish_s,
        "flight_time_s": single["flight_time_s"],
        "hover_charge_time_s": single["hover_charge_time_s"],
        "final_recharge_s": single["final_recharge_s"],
        "task_hover_time_s": single["task_hover_time_s"],
        "distance_m": single["distance_m"],
        "max_trip_distance_m": single["max_trip_distance_m"],
    }


def solve_fleet(request: RouteRequest, planner, budget_ms: float) -> dict[str, Any]:
    """`uav-route solve` for a fleet request: planned in this process with `planner` (the learned
    one, or classical), re-checked, as the API's fleet body."""
    started_budget = Budget.start(budget_ms)
    fleet, frame = request_to_fleet(request, DEFAULT_MAX_POINTS)
    plan = plan_fleet(fleet, planner, plan_options(request), started_budget)
    body = fleet_body(fleet, frame, evaluate_fleet(fleet, plan.routes), plan)
    body["decoding"]["wall_ms"] = round(started_budget.elapsed_ms(), 3)
    return body


def fleet_export(fmt: str, request: RouteRequest, body: dict[str, Any], uav_id: str | None = None):
    """A fleet body in `fmt` for `uav-route solve --format`: geojson, or UAV `uav_id`'s plan or wpl
    mission; ValueError naming what is missing."""
    if fmt not in ("geojson", *MISSION_FORMATS):
        raise ValueError(f"a fleet answer has no {fmt} export (json, geojson, plan or wpl)")
    try:
        _check_export(request, fmt)
        if fmt in MISSION_FORMATS:
            uav_id = mission_uav(request, uav_id)
    except ApiError as err:  # with the command line's name for the UAV's field
        raise ValueError(err.error.replace("uav_id", "--uav-id")) from None
    fleet, frame = request_to_fleet(request, DEFAULT_MAX_POINTS)
    if fmt in MISSION_FORMATS:
        return uav_mission(fmt, fleet, frame, body, request, uav_id)
    return _geojson(fleet, frame, body, request)
