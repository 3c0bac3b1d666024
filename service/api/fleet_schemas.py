"""The fleet response of POST /route (a request with `uavs`; PROBLEM.md sections 7-8, docs/API.md)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from service.api.schemas import LegOut, ModelOut, TripOut


class FleetTripOut(TripOut):
    wait_s: float = Field(description="time landed at the base after this trip, waiting for a free pad")
    charge_start_s: float | None = Field(
        description="when its recharge starts on a pad (null: no recharge needed or counted)"
    )
    from_site: str | None = Field(
        default=None,
        description="with `chargers`: the id of the site the trip departs from (null: the UAV's start)",
    )
    to_site: str | None = Field(default=None, description="with `chargers`: the id of the site it lands at")


class FleetUavOut(BaseModel):
    uav: str = Field(description="the UAV's id")
    route: list[int]
    trips: list[FleetTripOut]
    legs: list[LegOut]
    mission_time_s: float = Field(description="flight + task hovers + counted recharges (no waits)")
    wait_s: float = Field(description="total time waiting for a pad")
    finish_s: float = Field(description="mission_time_s + wait_s: when it lands after its last trip")
    flight_time_s: float
    hover_charge_time_s: float
    final_recharge_s: float
    task_hover_time_s: float
    distance_m: float
    max_trip_distance_m: float


class TimelineOut(BaseModel):
    uav: str
    kind: Literal["flight", "wait", "charge"]
    trip: int = Field(description="index into the UAV's `trips`")
    start_s: float
    end_s: float
    pad: int | None = Field(default=None, description="charge: the pad used (0-based, within its site)")
    site: str | None = Field(
        default=None,
        description="with `chargers`: the site a flight lands at, a wait or a charge happens at",
    )


class SiteOut(BaseModel):
    id: str = Field(description="`base` for the base, else the request's `chargers[k-1].id`")
    index: int = Field(description="its route index: 0 for the base, -(k+1) for site k >= 1")
    pads: int
    x: float = Field(description="metres east of the base")
    y: float = Field(description="metres north of the base")
    lat: float | None = None
    lon: float | None = None


class FleetDecodingOut(BaseModel):
    strategy: str
    compute_ms: float
    wall_ms: float | None = None
    budget_ms: float | None = None
    stages: list[dict[str, Any]] = Field(default_factory=list)
    fallback: bool = False
    fallback_reason: str | None = None


class FleetResponse(BaseModel):
    """The 200 body for a request with `uavs`."""

    objective: Literal["makespan", "total_time"]
    makespan_s: float
    total_time_s: float = Field(description="the sum of every UAV's finish_s")
    flight_time_s: float = Field(description="the sum of every UAV's flight time")
    pads: int
    fleet: list[FleetUavOut]
    timeline: list[TimelineOut]
    decoding: FleetDecodingOut
    model: ModelOut | None = None
    point_ids: list[str | None] | None = None
    coordinates: list[dict[str, float]] | None = None
    sites: list[SiteOut] | None = Field(
        default=None,
        description="with `chargers`: every charging site, the base first (PROBLEM.md section 8)",
    )
    geojson: dict[str, Any] | None = Field(
        default=None, description="with `include_geojson`: the fleet as a GeoJSON FeatureCollection"
    )
