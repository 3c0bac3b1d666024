"""WGS84 -> local metres within 0.1 % of the geodesic inside 50 km (PROBLEM.md section 1)."""

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from service.core.geo import local_m_to_wgs84, wgs84_to_local_m


@pytest.mark.parametrize("base_lat, base_lon", [(0.0, 0.0), (48.1, 11.6), (-33.9, 151.2), (64.1, -21.9)])
def test_distances_match_geodesic(base_lat, base_lon):
    rng = np.random.default_rng(1)
    geod = Geodesic.WGS84
    pts = []
    for az, dist in zip(rng.uniform(0, 360, 40), rng.uniform(100, 50_000, 40)):
        g = geod.Direct(base_lat, base_lon, az, dist)
        pts.append((g["lat2"], g["lon2"]))
    pts = np.array(pts)
    xy = wgs84_to_local_m(pts[:, 0], pts[:, 1], base_lat, base_lon)
    for i in range(len(pts)):
        for j in (0, (i + 7) % len(pts)):
            a = (base_lat, base_lon) if j == 0 else pts[j]
            xa = np.zeros(2) if j == 0 else xy[j]
            truth = geod.Inverse(a[0], a[1], pts[i, 0], pts[i, 1])["s12"]
            if truth < 1.0:
                continue
            assert abs(np.hypot(*(xy[i] - xa)) - truth) / truth < 1e-3


def test_east_and_north_axes():
    xy = wgs84_to_local_m([0.0, 0.01], [0.01, 0.0], 0.0, 0.0)
    assert xy[0, 0] > 1100 and abs(xy[0, 1]) < 1e-6  # east
    assert xy[1, 1] > 1100 and abs(xy[1, 0]) < 1e-6  # north


def test_inverse_round_trip():
    lat_lon = local_m_to_wgs84(np.array([1234.0, -30000.0]), np.array([-4321.0, 25000.0]), 48.1, 11.6)
    back = wgs84_to_local_m(lat_lon[:, 0], lat_lon[:, 1], 48.1, 11.6)
    np.testing.assert_allclose(back, [[1234.0, -4321.0], [-30000.0, 25000.0]], atol=1e-3)
