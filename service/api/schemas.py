"""Request and response schemas of POST /route (../shared/API.md), strict: no silent coercion."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

StrictFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class XYPoint(_Strict):
    """A point in the local metric frame: x east, y north, metres."""

    x: StrictFloat
    y: StrictFloat
    id: str | None = Field(default=None, max_length=200)
    hover_s: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=86400.0)] = Field(
        default=0.0,
        description="task hover time at this point, seconds at hover power P(0) (PROBLEM.md section 6)",
    )


class LatLonPoint(_Strict):
    """A WGS84 point in degrees."""

    lat: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-90.0, le=90.0)]
    lon: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]
    id: str | None = Field(default=None, max_length=200)
    hover_s: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=86400.0)] = Field(
        default=0.0,
        description="task hover time at this point, seconds at hover power P(0) (PROBLEM.md section 6)",
    )


Point = XYPoint | LatLonPoint

Soc = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=1.0)]


class XYStart(_Strict):
    """Where the UAV is now in the local metric frame, and its state of charge in (0, 1]."""

    x: StrictFloat
    y: StrictFloat
    soc: Soc


class LatLonStart(_Strict):
    """Where the UAV is now in WGS84 degrees, and its state of charge in (0, 1]."""

    lat: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-90.0, le=90.0)]
    lon: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]
    soc: Soc


Start = XYStart | LatLonStart


class UavSpec(_Strict):
    """UAV parameters; every field defaults to PROBLEM.md section 2."""

    speed_mps: StrictFloat = 10.0
    battery_wh: StrictFloat = 43.8
    soc_min: StrictFloat = 0.2
    mass_kg: StrictFloat = 1.0
    air_density: StrictFloat = 1.225
    rotor_radius_m: StrictFloat = 0.25
    rotor_solidity: StrictFloat = 0.0998
    profile_drag_coef: StrictFloat = 0.012
    blade_angular_velocity: StrictFloat = 400.0
    induced_power_factor: StrictFloat = 0.05
    fuselage_flat_plate_m2: StrictFloat = 0.0079
    flight_power_w: StrictFloat | None = None
    hover_power_w: StrictFloat | None = None


def committed_with_start(committed: list[int] | None, info: ValidationInfo, start: str) -> list[int] | None:
    """Committed points are only valid with the start they are flown from (`start` names it)."""
    if committed and info.data.get("start") is None:
        raise ValueError(f"committed points need {start} position and charge now")
    return committed


class FleetUavSpec(UavSpec):
    """One UAV of a fleet (PROBLEM.md section 7): a unique id, the `uav` fields, an optional start."""

    id: str = Field(min_length=1, max_length=200)
    start: Start | None = Field(
        default=None,
        description="this UAV's position now (the request's coordinate kind) and soc in (0, 1]; its "
        "route then begins at index -1. Without it the UAV is at the base, full",
    )
    committed: list[Annotated[int, Field(strict=True, ge=1)]] | None = Field(
        default=None,
        max_length=10000,
        description="with `start`: 1-based point indices this UAV flies next, in this order (PROBLEM.md "
        "section 6); a point is committed by one UAV at most",
    )

    _committed_needs_a_start = field_validator("committed")(
        lambda committed, info: committed_with_start(committed, info, "this UAV's `start`: its")
    )


class ChargerSpec(_Strict):
    """Wireless charger at the base; defaults as PROBLEM.md section 3 fixes them."""

    tx_power_dbw: StrictFloat = 58.0
    tx_gain_dbi: StrictFloat = 58.0
    rx_gain_dbi: StrictFloat = 0.0
    frequency_hz: StrictFloat = 915e6
    rf_dc_efficiency: StrictFloat = 0.6
    activation_power_dbw: StrictFloat = 17.0
    hover_height_m: StrictFloat = 10.0
    max_charge_power_w: StrictFloat | None = None


class _ChargingSiteFields(_Strict):
    """A charging site beyond the base (PROBLEM.md section 8): a unique id, pads, and any charger
    field of `charger` (a field left out, or null, is the top-level `charger`'s; an explicit
    `max_charge_power_w: null` means no limit at this site)."""

    id: str = Field(min_length=1, max_length=200, description="unique among the sites; not `base`")
    pads: Annotated[int, Field(strict=True, ge=1, le=1000)] = Field(
        default=1, description="UAVs charged at once at this site"
    )
    tx_power_dbw: StrictFloat | None = None
    tx_gain_dbi: StrictFloat | None = None
    rx_gain_dbi: StrictFloat | None = None
    frequency_hz: StrictFloat | None = None
    rf_dc_efficiency: StrictFloat | None = None
    activation_power_dbw: StrictFloat | None = None
    hover_height_m: StrictFloat | None = None
    max_charge_power_w: StrictFloat | None = None


class XYChargingSite(_ChargingSiteFields):
    """A charging site in the local metric frame (x east, y north, metres)."""

    x: StrictFloat
    y: StrictFloat


class LatLonChargingSite(_ChargingSiteFields):
    """A charging site in WGS84 degrees."""

    lat: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-90.0, le=90.0)]
    lon: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]


ChargingSiteSpec = XYChargingSite | LatLonChargingSite


DecodingName = Literal["auto", "greedy", "sample", "beam", "multistart"]
OutputFormat = Literal["json", "geojson", "plan", "wpl"]


class Origin(_Strict):
    """WGS84 position of the base station of an x/y request (geographic exports only)."""

    lat: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-90.0, le=90.0)]
    lon: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-180.0, le=180.0)]


class RouteRequest(_Strict):
    base: Point
    points: list[Point] = Field(min_length=1)
    uav: UavSpec = Field(default_factory=UavSpec)
    charger: ChargerSpec = Field(default_factory=ChargerSpec)
    latency_budget_ms: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=60000)] | None = None
    decoding: DecodingName = "auto"
    samples: Annotated[int, Field(strict=True, ge=1, le=10000)] | None = None
    beam_width: Annotated[int, Field(strict=True, ge=1, le=5000)] | None = None
    augment: bool = True
    refine: bool | None = None
    recharge_after_last_trip: bool = False
    seed: Annotated[int, Field(strict=True, ge=0, le=2**32 - 1)] | None = None
    include_geojson: bool = False
    origin: Origin | None = Field(
        default=None,
        description="x/y requests only: the base station's WGS84 {lat, lon}, needed for the "
        "geojson, plan and wpl exports (x east, y north around it); routing ignores it",
    )
    altitude_m: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=10000)] = Field(
        default=30.0, description="flight altitude of the exported missions, metres above the base"
    )
    start: Start | None = Field(
        default=None,
        description="the UAV's position now (the request's coordinate kind) and soc in (0, 1]; routes "
        "then begin at index -1 (PROBLEM.md section 6). Without it the UAV waits at the base, full",
    )
    incumbent: list[Annotated[int, Field(strict=True, ge=-1)]] | None = Field(
        default=None,
        max_length=20001,
        description="re-planning: the route the UAV flies now over this request's indices (from -1 "
        "with a `start`); points it misses are inserted, and the answer is never longer than it",
    )
    committed: list[Annotated[int, Field(strict=True, ge=1)]] | None = Field(
        default=None,
        max_length=10000,
        description="with `start`: 1-based point indices the UAV flies next, in this order",
    )

    uavs: list[FleetUavSpec] | None = Field(
        default=None,
        min_length=1,
        max_length=100,
        description="a fleet (PROBLEM.md section 7) in place of `uav`: the response then has `fleet`, "
        "`makespan_s` and `timeline` (docs/API.md); not with `uav`, `start` or `committed`",
    )
    pads: Annotated[int, Field(strict=True, ge=1, le=1000)] = Field(
        default=1, description="charging pads at the base: UAVs charged at once (fleets)"
    )
    chargers: list[ChargingSiteSpec] | None = Field(
        default=None,
        min_length=1,
        max_length=50,
        description="fleets: charging sites beyond the base (PROBLEM.md section 8), each with a unique "
        "id, a position (the request's coordinate kind), pads and charger fields; site k (1-based) is "
        "route index -(k+1)",
    )
    objective: Literal["makespan", "total_time"] = Field(
        default="makespan",
        description="fleets: minimise the last UAV's finish (ties: total flight time), or the sum of "
        "every UAV's finish time",
    )

    @field_validator("origin")
    @classmethod
    def _origin_for_xy_only(cls, origin: Origin | None, info: ValidationInfo) -> Origin | None:
        if origin is not None and isinstance(info.data.get("base"), LatLonPoint):
            raise ValueError("origin is only for x/y requests: a lat/lon request is already geographic")
        return origin

    _committed_needs_a_start = field_validator("committed")(
        lambda committed, info: committed_with_start(committed, info, "a `start`: the UAV's")
    )


class TripOut(BaseModel):
    points: list[int]
    distance_m: float
    flight_s: float
    soc_at_return: float
    hover_charge_s: float


class LegOut(BaseModel):
    model_config = ConfigDict(populate_by_name=True)

    from_: int = Field(alias="from", serialization_alias="from")
    to: int
    distance_m: float
    flight_s: float
    soc_depart: float
    soc_arrive: float
    harvested_j: float


class DecodingOut(BaseModel):
    strategy: str
    width: int | None = None
    compute_ms: float = Field(description="the planner's time: decoding and refinement, milliseconds")
    wall_ms: float | None = Field(
        default=None,
        description="the server's time from the request's arrival to this body being ready "
        "(reading and parsing the body, checking, planning, re-checking, serialising), milliseconds; "
        "the latency budget is counted on it",
    )
    budget_ms: float | None = None
    refined: bool = False
    fallback: bool = False
    fallback_reason: str | None = None


class ModelOut(BaseModel):
    name: str
    version: str
    sha256: str | None = None


class RouteResponse(BaseModel):
    route: list[int]
    trips: list[TripOut]
    legs: list[LegOut]
    mission_time_s: float
    flight_time_s: float
    hover_charge_time_s: float
    final_recharge_s: float
    task_hover_time_s: float = 0.0
    distance_m: float
    max_trip_distance_m: float
    decoding: DecodingOut
    model: ModelOut
    point_ids: list[str | None] | None = None
    coordinates: list[dict[str, float]] | None = None
    geojson: dict[str, Any] | None = None


class ErrorBody(BaseModel):
    error: str
    field: str | None = None
    point_indices: list[int] = Field(default_factory=list)
    details: list[dict[str, Any]] | None = None


class QgcPlan(BaseModel):
    """A QGroundControl `.plan` file: the 200 body of `POST /route?format=plan`."""

    model_config = ConfigDict(extra="allow")

    fileType: Literal["Plan"]  # QGroundControl's field names
    version: int
    groundStation: str
    mission: dict[str, Any]
    geoFence: dict[str, Any]
    rallyPoints: dict[str, Any]


class Readiness(BaseModel):
    """GET /readyz: 200 with the learned model loaded and warmed up, else 503 and the reason."""

    status: Literal["ready", "not_ready", "starting"]
    planner: Literal["learned", "classical"] | None
    model: dict[str, Any] | None
    reason: str | None
