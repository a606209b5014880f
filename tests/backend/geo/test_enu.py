"""WGS-84 geodetic / ECEF / ENU conversions and geodesics, checked against PROJ and GeographicLib."""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
from geographiclib.geodesic import Geodesic

from campata.geo.enu import (
    GeodesyInputError,
    bearing_deg,
    distance_m,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)

POINTS = [
    (40.86919, 14.25741, 62.0),
    (0.0, 0.0, 0.0),
    (-33.8688, 151.2093, 58.0),
    (89.9999, 45.0, 1000.0),
    (-89.5, -120.0, -50.0),
    (65.7, 179.9999, 12.0),
    (10.0, -75.0, 8848.0),
]

_TO_ECEF = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)


def test_geodetic_to_ecef_agrees_with_proj_to_a_micrometre():
    for lat, lon, h in POINTS:
        want = _TO_ECEF.transform(lon, lat, h)
        got = geodetic_to_ecef((lat, lon, h))
        assert np.allclose(got, want, atol=1e-6, rtol=0), (lat, lon, h)


def test_ecef_to_geodetic_round_trips_below_a_tenth_of_a_millimetre():
    for lat, lon, h in POINTS:
        back = ecef_to_geodetic(geodetic_to_ecef((lat, lon, h)))
        assert abs(back[0] - lat) < 1e-10
        assert abs((back[1] - lon + 180) % 360 - 180) < 1e-10
        assert abs(back[2] - h) < 1e-4


def test_batch_input_gives_the_same_answer_as_one_point_at_a_time():
    batch = np.asarray(geodetic_to_ecef(np.array(POINTS)))
    for row, point in zip(batch, POINTS):
        assert np.allclose(row, geodetic_to_ecef(point), atol=1e-9, rtol=0)


def test_geodetic_to_enu_agrees_with_proj_topocentric_conversion():
    lat0, lon0, h0 = 40.86919, 14.25741, 62.0
    topocentric = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0} +lon_0={lon0} +h_0={h0}"
    )
    geod = Geodesic.WGS84
    for azi, dist, dh in ((0, 10, 0), (90, 250, 3), (215, 1200, -20), (333, 5000, 40)):
        pt = geod.Direct(lat0, lon0, azi, dist)
        point = (pt["lat2"], pt["lon2"], h0 + dh)
        want = topocentric.transform(point[1], point[0], point[2])
        got = geodetic_to_enu((lat0, lon0, h0), point)
        assert np.allclose(got, want, atol=1e-6, rtol=0)
        back = enu_to_geodetic((lat0, lon0, h0), got)
        assert np.allclose(back, point, atol=1e-9, rtol=0)


def test_a_point_due_north_lies_on_the_north_axis_and_drops_with_the_earth_curvature():
    geod = Geodesic.WGS84
    pt = geod.Direct(40.0, 14.0, 0.0, 1000.0)
    e, n, u = geodetic_to_enu((40.0, 14.0, 0.0), (pt["lat2"], pt["lon2"], 0.0))
    assert abs(e) < 1e-6
    assert n == pytest.approx(1000.0, abs=1e-3)
    # Curvature drop d^2 / (2 R) with R the meridional radius (6.363e6 m at 40 deg): 7.86 cm.
    assert u == pytest.approx(-(1000.0**2) / (2 * 6.3628e6), abs=2e-4)


def test_distance_and_bearing_agree_with_geographiclib():
    geod = Geodesic.WGS84
    pairs = [
        ((40.86919, 14.25741), (40.87, 14.26)),
        ((0.0, 0.0), (0.0, 90.0)),
        ((51.5, -0.12), (-33.86, 151.2)),
        ((65.7, 179.9999), (65.7, -179.9999)),
    ]
    for a, b in pairs:
        want = geod.Inverse(a[0], a[1], b[0], b[1])
        assert distance_m(a, b) == pytest.approx(want["s12"], abs=1e-6)
        assert abs((bearing_deg(a, b) - want["azi1"] % 360.0 + 180) % 360 - 180) < 1e-8


def test_bearing_of_coincident_points_is_zero_not_nan():
    assert bearing_deg((40.0, 14.0), (40.0, 14.0)) == 0.0


@pytest.mark.parametrize("bad", [(91.0, 0.0, 0.0), (math.nan, 0.0, 0.0), (0.0, math.inf, 0.0)])
def test_invalid_positions_are_refused(bad):
    with pytest.raises(GeodesyInputError):
        geodetic_to_ecef(bad)
    with pytest.raises(GeodesyInputError):
        geodetic_to_enu(bad, (0.0, 0.0, 0.0))


def test_distance_refuses_latitude_beyond_the_pole():
    with pytest.raises(GeodesyInputError):
        distance_m((91.0, 0.0), (0.0, 0.0))
