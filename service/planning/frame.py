"""How a mission's points are named and placed on the Earth: what exports need beside the instance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GeoFrame:
    """Point ids (None where a point has none), the request's lat/lon when it used them (base first),
    or the base's `origin_deg` (lat, lon) for an x/y request, and the exported flight altitude."""

    point_ids: list[str | None]
    lat_lon_deg: np.ndarray | None = None  # (n+1, 2) for WGS84 requests
    origin_deg: tuple[float, float] | None = None
    altitude_m: float = 30.0
    start_lat_lon_deg: tuple[float, float] | None = None  # a lat/lon request's start position

    @property
    def geographic(self) -> bool:
        return self.lat_lon_deg is not None

    @classmethod
    def unnamed(cls, n_points: int) -> GeoFrame:
        return cls([None] * n_points)
