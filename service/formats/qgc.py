"""The route as a flyable mission: QGroundControl `.plan` JSON and the `QGC WPL 110` text format.

Mission items (MAVLink MAV_CMD numbers), altitudes relative to the base (MAV_FRAME_GLOBAL_RELATIVE_ALT):
  NAV_TAKEOFF (22) over the base to `altitude_m`;
  DO_CHANGE_SPEED (178) to the planned ground speed (every figure assumes it);
  per trip: NAV_WAYPOINT (16) per task point, in visiting order, at `altitude_m`; then, between
  trips, NAV_WAYPOINT (16) back over the base and NAV_LOITER_TIME (19) over the base at the charger's
  hover height (`charger.hover_height_m`) for the trip's `hover_charge_s` (param 1, seconds);
  after the last trip NAV_RETURN_TO_LAUNCH (20), or, when the request sets
  `recharge_after_last_trip`, the base waypoint, the final hover charge and NAV_LAND (21) on the base.
A fleet UAV's trip that lands at another charging site (PROBLEM.md section 8) ends over that site
and charges there at its charger's hover height (a last trip there: its waypoint and NAV_LAND, not
RTL, which flies home to the base). One UAV of a fleet (section 7) that waits for a pad after a
trip lands first: the base
waypoint, NAV_LAND (21), NAV_DELAY (93) for the trip's `wait_s` (param 1, seconds), NAV_TAKEOFF (22)
to the hover height, then the loiter. Whether a mission goes on after its NAV_LAND is the
autopilot's: ArduPilot Copter does with the MIS_OPTIONS option "continue after land"; check yours.
The loiter time is exact; ArduPilot stores it in whole seconds (it truncates the fraction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from service.core.instance import Instance
from service.formats.mission import node_lat_lon, trip_views
from service.planning.frame import GeoFrame

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_DELAY = 93
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_AUTOPILOT_GENERIC = 0
MAV_TYPE_QUADROTOR = 2
QGC_ALTITUDE_MODE_RELATIVE = 1

POSITIONAL = {
    MAV_CMD_NAV_WAYPOINT,
    MAV_CMD_NAV_LOITER_TIME,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
}
YAW_PARAM = {MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF}  # param 4: yaw, NaN = keep


@dataclass(frozen=True)
class MissionItem:
    command: int
    frame: int
    params: tuple[float, float, float, float]
    lat: float = 0.0
    lon: float = 0.0
    alt: float = 0.0


@dataclass(frozen=True)
class SitePlace:
    """A fleet's further charging site for the mission: its WGS84 position and hover height."""

    lat: float
    lon: float
    hover_height_m: float


def mission_items(
    body: dict[str, Any],
    instance: Instance,
    frame: GeoFrame,
    fmt: str,
    sites: dict[int, SitePlace] | None = None,
) -> tuple[list[MissionItem], tuple]:
    """The mission items (home excluded) and the home position (lat, lon). `sites`: a fleet UAV's
    further charging sites by route index (-(k+1), PROBLEM.md section 8), where its trips may land."""
    lat_lon = node_lat_lon(instance, frame, fmt)
    altitude = float(frame.altitude_m)
    sites = sites or {}
    hover_height = {0: float(instance.charger.hover_height_m)}
    hover_height.update({index: site.hover_height_m for index, site in sites.items()})
    base_lat, base_lon = (float(v) for v in lat_lon[0])
    rel = MAV_FRAME_GLOBAL_RELATIVE_ALT

    def over(index: int, command: int = MAV_CMD_NAV_WAYPOINT, params=(0.0, 0.0, 0.0, 0.0), alt=altitude):
        lat, lon = (sites[index].lat, sites[index].lon) if index <= -2 else lat_lon[index]
        return MissionItem(command, rel, tuple(float(p) for p in params), float(lat), float(lon), alt)

    # from a start the UAV is in the air: the mission begins at its current position
    first = over(-1) if instance.start is not None else over(0, MAV_CMD_NAV_TAKEOFF)
    items = [
        first,
        MissionItem(MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION, (1.0, float(instance.speed_mps), -1.0, 0.0)),
    ]
    task_hover_s = instance.hover_s
    views = trip_views(body, instance)
    for view in views:
        # a task hover is the waypoint's hold time (param 1, seconds)
        items += [
            over(point, params=(0.0 if task_hover_s is None else float(task_hover_s[point]), 0.0, 0.0, 0.0))
            for point in view.points
        ]
        last = view.index == len(views) - 1
        site = view.landing
        if last and not instance.recharge_after_last_trip:
            if site == 0:
                items.append(
                    MissionItem(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION, (0.0, 0.0, 0.0, 0.0))
                )
            else:  # home is the base: land where the last trip ends
                items += [over(site), over(site, MAV_CMD_NAV_LAND, alt=0.0)]
            continue
        hover_s = float(view.summary["hover_charge_s"])
        items.append(over(site))
        wait_s = float(view.summary.get("wait_s") or 0.0)  # a fleet's wait for a pad, landed
        if wait_s > 0.0:
            items.append(over(site, MAV_CMD_NAV_LAND, alt=0.0))
            items.append(MissionItem(MAV_CMD_NAV_DELAY, MAV_FRAME_MISSION, (wait_s, -1.0, -1.0, -1.0)))
            items.append(over(site, MAV_CMD_NAV_TAKEOFF, alt=hover_height[site]))
        items.append(over(site, MAV_CMD_NAV_LOITER_TIME, (hover_s, 0.0, 0.0, 0.0), alt=hover_height[site]))
        if last:
            items.append(over(site, MAV_CMD_NAV_LAND, alt=0.0))
    return items, (base_lat, base_lon)


def to_plan(
    body: dict[str, Any], instance: Instance, frame: GeoFrame, sites: dict[int, SitePlace] | None = None
) -> dict[str, Any]:
    """A QGroundControl plan file (fileType Plan, version 1; mission version 2)."""
    items, (home_lat, home_lon) = mission_items(body, instance, frame, "plan", sites)
    speed = float(instance.speed_mps)
    plan_items = []
    for seq, item in enumerate(items, start=1):
        params: list[float | None] = [*item.params, item.lat, item.lon, item.alt]
        if item.command in YAW_PARAM:
            params[3] = None  # QGC writes NaN as null: keep the current heading
        entry: dict[str, Any] = {
            "autoContinue": True,
            "command": item.command,
            "doJumpId": seq,
            "frame": item.frame,
            "params": params,
            "type": "SimpleItem",
        }
        if item.command in POSITIONAL:
            entry.update(AMSLAltAboveTerrain=None, Altitude=item.alt, AltitudeMode=QGC_ALTITUDE_MODE_RELATIVE)
        plan_items.append(entry)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uav-route",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_GENERIC,
            "vehicleType": MAV_TYPE_QUADROTOR,
            "cruiseSpeed": speed,
            "hoverSpeed": speed,
            "globalPlanAltitudeMode": QGC_ALTITUDE_MODE_RELATIVE,
            "plannedHomePosition": [home_lat, home_lon, 0.0],
            "items": plan_items,
        },
        "geoFence": {"version": 2, "circles": [], "polygons": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def _row(seq: int, current: int, frame: int, command: int, values) -> str:
    p1, p2, p3, p4, lat, lon, alt = values
    cells = [str(seq), str(current), str(frame), str(command)]
    cells += [f"{v:.6f}" for v in (p1, p2, p3, p4)]
    cells += [f"{lat:.8f}", f"{lon:.8f}", f"{alt:.6f}", "1"]
    return "\t".join(cells)


def to_wpl(
    body: dict[str, Any], instance: Instance, frame: GeoFrame, sites: dict[int, SitePlace] | None = None
) -> str:
    """`QGC WPL 110`: row 0 is home (the base), then the mission items, tab-separated."""
    items, (home_lat, home_lon) = mission_items(body, instance, frame, "wpl", sites)
    rows = [
        "QGC WPL 110",
        _row(0, 1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0, home_lat, home_lon, 0)),
    ]
    for seq, item in enumerate(items, start=1):
        rows.append(_row(seq, 0, item.frame, item.command, (*item.params, item.lat, item.lon, item.alt)))
    return "\n".join(rows) + "\n"
