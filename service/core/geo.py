"""WGS84 latitude/longitude to the local metric frame around the base station.

East-north coordinates on the local tangent plane of the WGS84 ellipsoid at the base
(ECEF -> ENU, dropping "up"). Horizontal distances agree with the geodesic to
O((d / 6371 km)^2): about 1e-5 relative at 50 km, well inside the 0.1 % contract.
"""

from __future__ import annotations

import numpy as np

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def geodetic_to_ecef_m(lat_deg, lon_deg, height_m=0.0) -> np.ndarray:
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64))
    prime_vertical_m = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * np.sin(lat) ** 2)
    x = (prime_vertical_m + height_m) * np.cos(lat) * np.cos(lon)
    y = (prime_vertical_m + height_m) * np.cos(lat) * np.sin(lon)
    z = (prime_vertical_m * (1.0 - WGS84_E2) + height_m) * np.sin(lat)
    return np.stack([x, y, z], axis=-1)


def wgs84_to_local_m(lat_deg, lon_deg, base_lat_deg: float, base_lon_deg: float) -> np.ndarray:
    """(east, north) metres of each point on the tangent plane at the base, shape (k, 2)."""
    origin = geodetic_to_ecef_m(base_lat_deg, base_lon_deg)
    delta = geodetic_to_ecef_m(lat_deg, lon_deg) - origin
    lat0, lon0 = np.radians(base_lat_deg), np.radians(base_lon_deg)
    east_axis = np.array([-np.sin(lon0), np.cos(lon0), 0.0])
    north_axis = np.array([-np.sin(lat0) * np.cos(lon0), -np.sin(lat0) * np.sin(lon0), np.cos(lat0)])
    return np.stack([delta @ east_axis, delta @ north_axis], axis=-1).reshape(-1, 2)


def local_m_to_wgs84(east_m, north_m, base_lat_deg: float, base_lon_deg: float) -> np.ndarray:
    """Inverse of wgs84_to_local_m: (lat, lon) degrees of points on the ellipsoid, shape (k, 2).

    Newton iteration on the forward map; converges to < 1 mm in a few steps within 50 km.
    """
    target = np.stack([np.atleast_1d(east_m), np.atleast_1d(north_m)], axis=-1).astype(np.float64)
    metres_per_deg_lat = np.pi / 180.0 * WGS84_A_M
    metres_per_deg_lon = metres_per_deg_lat * max(np.cos(np.radians(base_lat_deg)), 1e-6)
    lat = base_lat_deg + target[:, 1] / metres_per_deg_lat
    lon = base_lon_deg + target[:, 0] / metres_per_deg_lon
    step = 1e-6
    for _ in range(8):
        here = wgs84_to_local_m(lat, lon, base_lat_deg, base_lon_deg)
        d_lat = (wgs84_to_local_m(lat + step, lon, base_lat_deg, base_lon_deg) - here) / step
        d_lon = (wgs84_to_local_m(lat, lon + step, base_lat_deg, base_lon_deg) - here) / step
        jac = np.stack([d_lat, d_lon], axis=-1)
        delta = np.linalg.solve(jac, (target - here)[..., None])[..., 0]
        lat, lon = lat + delta[:, 0], lon + delta[:, 1]
        if np.max(np.abs(target - here)) < 1e-4:
            break
    return np.stack([lat, ((lon + 180.0) % 360.0) - 180.0], axis=-1)
