"""A validated routing instance in the local metric frame (PROBLEM.md sections 1, 4, 6)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from service.core.charging import ChargerParams
from service.core.energy import EnergyModel
from service.core.physics import ParameterError
from service.core.start import StartState
from service.core.uav import UavParams

FEASIBILITY_RTOL = 1e-9
DEFAULT_MAX_POINTS = 1000


class InstanceError(ValueError):
    """The request cannot be routed; names the field and the point indices (1-based route indices)."""

    def __init__(self, field: str, message: str, point_indices: list[int] | None = None):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
        self.point_indices = list(point_indices or [])


def pairwise_distance_m(coords_m: np.ndarray) -> np.ndarray:
    """(m, m) Euclidean distances of points `coords_m` (m, 2): sqrt(dx^2 + dy^2) in place over
    the coordinate columns, about 4 ms at m = 1001 (one 8 MB matrix and one scratch)."""
    x, y = coords_m[:, 0], coords_m[:, 1]
    d = np.subtract.outer(x, x)
    d *= d
    dy = np.subtract.outer(y, y)
    dy *= dy
    d += dy
    return np.sqrt(d, out=d)


def _describe_points(indices: list[int], limit: int = 20) -> str:
    shown = ", ".join(f"{i} (points[{i - 1}])" for i in indices[:limit])
    more = f" and {len(indices) - limit} more" if len(indices) > limit else ""
    return shown + more


@dataclass(frozen=True, eq=False)
class Instance:
    """Base station (row 0) and task points (rows 1..n) in metres, plus UAV and charger.

    The base is the one charging site (`charger_node`). `hover_s` (n+1,) is each point's task
    hover time (0 at the base; None: no hovers). `start` is where the UAV is now (None: at the
    base with a full battery); a route then begins at `START_NODE` (-1).
    """

    coords_m: np.ndarray
    uav: UavParams = field(default_factory=UavParams)
    charger: ChargerParams = field(default_factory=ChargerParams)
    recharge_after_last_trip: bool = False
    hover_s: np.ndarray | None = None
    start: StartState | None = None

    charger_node = 0

    @classmethod
    def build(
        cls,
        base_xy_m,
        points_xy_m,
        uav: UavParams | None = None,
        charger: ChargerParams | None = None,
        recharge_after_last_trip: bool = False,
        max_points: int = DEFAULT_MAX_POINTS,
        hover_s=None,
        start: StartState | None = None,
    ) -> Instance:
        """Validate and build; raises InstanceError naming the field and points."""
        points = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
        base = np.asarray(base_xy_m, dtype=np.float64).reshape(2)
        if len(points) == 0:
            raise InstanceError("points", "at least one task point is required")
        if len(points) > max_points:
            raise InstanceError(
                "points", f"{len(points)} task points exceed the limit of {max_points} per request"
            )
        if not np.all(np.isfinite(base)):
            raise InstanceError("base", "coordinates must be finite numbers")
        bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1)) + 1
        if len(bad):
            raise InstanceError(
                "points", f"non-finite coordinates at {_describe_points(bad.tolist())}", bad.tolist()
            )
        hover = None
        if hover_s is not None:
            hover = np.concatenate([[0.0], np.asarray(hover_s, dtype=np.float64).reshape(-1)])
            if len(hover) != len(points) + 1:
                raise InstanceError("points", f"{len(hover) - 1} hover times for {len(points)} points")
            bad = np.flatnonzero(~np.isfinite(hover) | (hover < 0.0))
            if len(bad):
                raise InstanceError(
                    "points.hover_s",
                    f"hover times must be finite and >= 0 s: {_describe_points(bad.tolist())}",
                    bad.tolist(),
                )
            if not hover.any():
                hover = None
        instance = cls(
            coords_m=np.vstack([base[None, :], points]),
            uav=uav or UavParams(),
            charger=charger or ChargerParams(),
            recharge_after_last_trip=recharge_after_last_trip,
            hover_s=hover,
            start=start,
        )
        instance.validate()
        return instance

    def validate(self) -> None:
        try:
            self.hover_charge_rate_w  # noqa: B018 - raises when the charger cannot recharge
        except ParameterError as err:
            raise InstanceError(err.field, err.message) from None
        limit = self.max_trip_distance_m * (1.0 + FEASIBILITY_RTOL)
        unreachable = np.flatnonzero(2.0 * self.depot_distance_m + self.hover_m > limit)
        if len(unreachable):
            idx = unreachable.tolist()
            worst = float((2.0 * self.depot_distance_m + self.hover_m)[unreachable].max())
            hover_note = " plus its hover time's energy as distance" if self.hover_s is not None else ""
            raise InstanceError(
                "points",
                f"task points {_describe_points(idx)} are out of range: a round trip from the base"
                f"{hover_note} must be at most {self.max_trip_distance_m:.1f} m (farthest is {worst:.1f} m)",
                idx,
            )
        if self.start is not None:
            self._validate_start()

    def _validate_start(self) -> None:
        start = self.start
        if not start.finite:
            raise InstanceError("start", "the position and soc must be finite numbers")
        if not 0.0 < start.soc <= 1.0:
            raise InstanceError("start.soc", f"must be in (0, 1], got {start.soc!r}")
        n = self.n_points
        committed = list(start.committed)
        outside = [c for c in committed if not 1 <= c <= n]
        if outside:
            raise InstanceError("committed", f"indices outside 1..{n}: {outside[:20]}", outside)
        twice = sorted({c for c in committed if committed.count(c) > 1})
        if twice:
            raise InstanceError("committed", f"points listed more than once: {twice[:20]}", twice)
        home_m = float(np.hypot(*(self.start_position_m - self.coords_m[0])))
        if home_m > self.first_trip_range_m * (1.0 + FEASIBILITY_RTOL) + 1e-9:
            raise InstanceError(
                "start",
                f"the UAV cannot reach the base: {home_m:.1f} m away with energy for "
                f"{max(0.0, self.first_trip_range_m):.1f} m above soc_min (soc {start.soc:g})",
            )
        if committed:
            committed_m = self.committed_path_m + self.depot_distance_m[committed[-1]]
            if committed_m > self.first_trip_range_m * (1.0 + FEASIBILITY_RTOL):
                raise InstanceError(
                    "committed",
                    f"flying the committed points {committed[:20]} and home needs {committed_m:.1f} m "
                    f"of range with their hovers; the start's charge gives {self.first_trip_range_m:.1f} m",
                    committed,
                )

    @property
    def n_points(self) -> int:
        return len(self.coords_m) - 1

    @cached_property
    def depot_distance_m(self) -> np.ndarray:
        """Distance from the base to every node (0 for the base itself), shape (n+1,)."""
        return np.hypot(*(self.coords_m - self.coords_m[0]).T)

    @cached_property
    def distance_matrix_m(self) -> np.ndarray:
        """Full (n+1, n+1) Euclidean distance matrix; O(n^2) memory, built on first use."""
        return pairwise_distance_m(self.coords_m)

    @cached_property
    def energy(self) -> EnergyModel:
        """The energy and mission-time model of this instance's UAV and charger."""
        return EnergyModel(self.uav, self.charger, self.recharge_after_last_trip)

    @cached_property
    def hover_m(self) -> np.ndarray:
        """(n+1,) each node's task hover energy as flight distance, P(0) hover_s / (P(V) / V)."""
        if self.hover_s is None:
            return np.zeros(self.n_points + 1)
        return self.energy.hover_equivalent_m(self.hover_s)

    @property
    def task_hover_time_s(self) -> float:
        return 0.0 if self.hover_s is None else float(self.hover_s.sum())

    @property
    def start_position_m(self) -> np.ndarray:
        """Where the first trip begins: the start's position, else the base."""
        return self.coords_m[0] if self.start is None else self.start.position_m

    @cached_property
    def first_trip_range_m(self) -> float:
        """The range of the first trip: R, or (soc - soc_min) E_full V / P(V) from a start."""
        if self.start is None:
            return self.max_trip_distance_m
        return self.energy.trip_range_m(self.start.soc)

    @cached_property
    def start_distance_m(self) -> np.ndarray:
        """(n+1,) distance from the start position to every node."""
        return np.hypot(*(self.coords_m - self.start_position_m).T)

    @cached_property
    def committed_path_m(self) -> float:
        """Range the committed points use from the start (their legs and hovers), 0 without any."""
        if self.start is None or not self.start.committed:
            return 0.0
        path = list(self.start.committed)
        legs = self.start_distance_m[path[0]] + sum(
            float(np.hypot(*(self.coords_m[b] - self.coords_m[a]))) for a, b in zip(path[:-1], path[1:])
        )
        return float(legs + self.hover_m[path].sum())

    @property
    def flight_power_w(self) -> float:
        return self.energy.flight_power_w

    @property
    def hover_power_w(self) -> float:
        return self.energy.hover_power_w

    @cached_property
    def max_trip_distance_m(self) -> float:
        return self.energy.max_trip_distance_m

    @cached_property
    def hover_charge_rate_w(self) -> float:
        return self.energy.hover_charge_rate_w

    @property
    def battery_j(self) -> float:
        return self.energy.battery_j

    @property
    def speed_mps(self) -> float:
        return self.energy.speed_mps
