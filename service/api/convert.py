"""Request schema -> core Instance, frame and plan options; core evaluation -> response body (one builder)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from service.api.schemas import LatLonPoint, LatLonStart, RouteRequest
from service.core.charging import ChargerParams
from service.core.evaluate import RouteEvaluation
from service.core.geo import wgs84_to_local_m
from service.core.instance import DEFAULT_MAX_POINTS, Instance, InstanceError
from service.core.physics import ParameterError, RotorParams
from service.core.start import StartState
from service.core.uav import UavParams
from service.planning import GeoFrame, PlanOptions

ROTOR_FIELDS = (
    "mass_kg",
    "air_density",
    "rotor_radius_m",
    "rotor_solidity",
    "profile_drag_coef",
    "blade_angular_velocity",
    "induced_power_factor",
    "fuselage_flat_plate_m2",
)


@dataclass(frozen=True)
class ParsedRequest:
    """A validated request: the instance to plan, how its points are named and placed, what to plan."""

    instance: Instance
    frame: GeoFrame
    options: PlanOptions


def unusable_field(request: RouteRequest) -> str:
    """Which parameters of a request that builds no usable model to name in its 422: `charger`
    when the default UAV cannot fly one metre out and back with it, else the UAV (`uav`, or
    `uavs` for a fleet)."""
    try:
        charger = ChargerParams(**request.charger.model_dump())
        Instance.build([0.0, 0.0], [[1.0, 0.0]], charger=charger)
    except Exception:
        return "charger"
    return "uavs" if request.uavs is not None else "uav"


def request_to_instance(request: RouteRequest, max_points: int = DEFAULT_MAX_POINTS) -> ParsedRequest:
    """Validate beyond the schema and build the Instance; raises InstanceError naming the field."""
    if request.uavs is not None:  # never routed as one default UAV: service.api.fleet plans fleets
        raise InstanceError(
            "uavs", "a fleet request (`uavs`) is planned by service.api.fleet, not as one UAV"
        )
    if request.chargers is not None:  # several charging sites are a fleet's (PROBLEM.md section 8)
        raise InstanceError(
            "chargers",
            "several charging sites need a fleet request: give `uavs` (a fleet of one: one entry) "
            "in place of `uav`",
        )
    check_points(request, max_points)
    geographic = isinstance(request.base, LatLonPoint)
    if request.start is not None and isinstance(request.start, LatLonStart) != geographic:
        raise InstanceError("start", "the start must use the request's coordinate kind (x/y or lat/lon)")
    xy, lat_lon, start_xy = local_positions_m(request)
    start = None
    if request.start is not None:
        start = StartState(start_xy, request.start.soc, tuple(request.committed or ()))
    hover_s = [p.hover_s for p in request.points]
    try:
        uav = uav_params(request.uav)
        charger = ChargerParams(**request.charger.model_dump())
    except ParameterError as err:
        raise InstanceError(err.field, err.message) from None
    instance = Instance.build(
        xy[0],
        xy[1:],
        uav=uav,
        charger=charger,
        recharge_after_last_trip=request.recharge_after_last_trip,
        max_points=max_points,
        hover_s=hover_s if any(hover_s) else None,
        start=start,
    )
    start_deg = None
    if geographic and request.start is not None:
        start_deg = (request.start.lat, request.start.lon)  # type: ignore[union-attr]
    frame = GeoFrame(
        point_ids=[p.id for p in request.points],
        lat_lon_deg=lat_lon,
        start_lat_lon_deg=start_deg,
        origin_deg=None if request.origin is None else (request.origin.lat, request.origin.lon),
        altitude_m=request.altitude_m,
    )
    _check_incumbent(request, instance)
    return ParsedRequest(instance, frame, plan_options(request))


def _check_incumbent(request: RouteRequest, instance: Instance) -> None:
    """An incumbent route names points of this request, each at most once, from -1 with a start."""
    route = request.incumbent
    if route is None:
        return
    n = instance.n_points
    if len(route) < 2 or route[-1] != 0 or route[0] != (-1 if request.start is not None else 0):
        first = "-1 (the start)" if request.start is not None else "0"
        raise InstanceError("incumbent", f"a route must begin at {first} and end at 0")
    body = route[1:]
    outside = sorted({i for i in body if not 0 <= i <= n})
    if outside:
        raise InstanceError(
            "incumbent", f"indices outside 0..{n}: {outside[:20]}", [i for i in outside if i > 0]
        )
    counts = Counter(i for i in body if i > 0)
    twice = sorted(i for i, c in counts.items() if c > 1)
    if twice:
        raise InstanceError("incumbent", f"points listed more than once: {twice[:20]}", twice)


def check_points(request: RouteRequest, max_points: int) -> None:
    """One coordinate kind, the point limit, unique ids; raises InstanceError naming the indices."""
    nodes = [request.base, *request.points]
    geographic = isinstance(request.base, LatLonPoint)
    mixed = [i for i, p in enumerate(nodes) if isinstance(p, LatLonPoint) != geographic]
    if mixed:
        raise InstanceError(
            "points",
            "one request uses one coordinate kind: the base and every point must all be x/y or all lat/lon; "
            f"these differ from the base: {mixed[:20]}",
            mixed,
        )
    if len(request.points) > max_points:
        raise InstanceError(
            "points", f"{len(request.points)} task points exceed the limit of {max_points} per request"
        )
    seen: dict[str, int] = {}
    duplicates: list[int] = []
    for index, point in enumerate(request.points, start=1):
        if point.id is None:
            continue
        if point.id in seen:
            duplicates += [seen[point.id], index]
        seen.setdefault(point.id, index)
    if duplicates:
        dup = sorted(set(duplicates))
        raise InstanceError("points", f"duplicate point ids at indices {dup[:20]}", dup)


def local_positions_m(request: RouteRequest):
    """(n+1, 2) metres of the base and points, their (n+1, 2) lat/lon for a WGS84 request (else
    None), and the start's position in metres (None without a start)."""
    nodes = [request.base, *request.points]
    start = request.start
    if not isinstance(request.base, LatLonPoint):
        xy = np.array([[p.x, p.y] for p in nodes])  # type: ignore[union-attr]
        start_xy = None if start is None else np.array([start.x, start.y], dtype=np.float64)  # type: ignore[union-attr]
        return xy, None, start_xy
    lat_lon = np.array([[p.lat, p.lon] for p in nodes])  # type: ignore[union-attr]
    lat0, lon0 = lat_lon[0]
    xy = wgs84_to_local_m(lat_lon[:, 0], lat_lon[:, 1], lat0, lon0)
    start_xy = None
    if start is not None:
        start_xy = wgs84_to_local_m(np.array([start.lat]), np.array([start.lon]), lat0, lon0)[0]  # type: ignore[union-attr]
    return xy, lat_lon, start_xy


def plan_options(request: RouteRequest) -> PlanOptions:
    return PlanOptions(
        decoding=request.decoding,
        samples=request.samples,
        beam_width=request.beam_width,
        augment=request.augment,
        seed=request.seed or 0,
        refine=request.refine,
        incumbent=None if request.incumbent is None else tuple(request.incumbent),
    )


def uav_params(spec) -> UavParams:
    """The UavParams of a request's `uav` (or a fleet's `uavs[i]`) fields; raises ParameterError."""
    rotor = RotorParams(**{name: getattr(spec, name) for name in ROTOR_FIELDS})
    return UavParams(
        speed_mps=spec.speed_mps,
        battery_wh=spec.battery_wh,
        soc_min=spec.soc_min,
        rotor=rotor,
        flight_power_override_w=spec.flight_power_w,
        hover_power_override_w=spec.hover_power_w,
    )


def build_response(
    instance: Instance,
    frame: GeoFrame,
    evaluation: RouteEvaluation,
    decoding: dict[str, Any],
    model: dict[str, Any],
) -> dict[str, Any]:
    """The API.md response body; every figure comes from the core evaluator, `decoding` and `model`
    are the plan's report and model as JSON objects."""
    legs = evaluation.legs
    leg_rows = [
        {
            "from": int(a),
            "to": int(b),
            "distance_m": float(d),
            "flight_s": float(f),
            "soc_depart": float(sd),
            "soc_arrive": float(sa),
            "harvested_j": float(h),
        }
        for a, b, d, f, sd, sa, h in zip(
            legs.from_node.tolist(),
            legs.to_node.tolist(),
            legs.distance_m.tolist(),
            legs.flight_s.tolist(),
            legs.soc_depart.tolist(),
            legs.soc_arrive.tolist(),
            legs.harvested_j.tolist(),
        )
    ]
    body: dict[str, Any] = {
        "route": evaluation.route,
        "trips": [
            {
                "points": t.points,
                "distance_m": t.distance_m,
                "flight_s": t.flight_s,
                "soc_at_return": t.soc_at_return,
                "hover_charge_s": t.hover_charge_s,
            }
            for t in evaluation.trips
        ],
        "legs": leg_rows,
        "mission_time_s": evaluation.mission_time_s,
        "flight_time_s": evaluation.flight_time_s,
        "hover_charge_time_s": evaluation.hover_charge_time_s,
        "final_recharge_s": evaluation.final_recharge_s,
        "task_hover_time_s": evaluation.task_hover_time_s,
        "distance_m": evaluation.distance_m,
        "max_trip_distance_m": instance.max_trip_distance_m,
        "decoding": decoding,
        "model": model,
        "point_ids": frame.point_ids if any(i is not None for i in frame.point_ids) else None,
    }
    if frame.lat_lon_deg is not None:
        body["coordinates"] = [{"lat": float(a), "lon": float(b)} for a, b in frame.lat_lon_deg]
    if frame.start_lat_lon_deg is not None:
        lat, lon = frame.start_lat_lon_deg
        body["start_coordinates"] = {"lat": float(lat), "lon": float(lon)}
    return body
