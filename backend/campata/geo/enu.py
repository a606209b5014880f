"""WGS-84 geodesy used across the platform: geodetic <-> ECEF <-> local East-North-Up, geodesic
distance and bearing.

Pure functions, no I/O. Positions are ``(lat_deg, lon_deg, h_m)`` with ``h_m`` the height above the
ellipsoid; the platform stores heights above mean sea level, and over the few hundred metres of a
scene the geoid undulation is a constant offset, so passing MSL heights through these functions
keeps MSL heights out (the relative geometry is unchanged).

Every function accepts one point (a 3-sequence) or many (an ``(N, 3)`` array) and answers in the
same shape: a tuple of floats for one point, an ``(N, 3)`` numpy array for many.

>>> x, y, z = geodetic_to_ecef((0.0, 0.0, 0.0))
>>> round(x, 3), round(y, 3), round(z, 3)
(6378137.0, 0.0, 0.0)
>>> e, n, u = geodetic_to_enu((40.86919, 14.25741, 10.0), (40.86919, 14.25741, 12.5))
>>> abs(e) < 1e-9, abs(n) < 1e-9, round(u, 9)
(True, True, 2.5)
>>> round(bearing_deg((0.0, 0.0), (1.0, 0.0)), 9)
0.0
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pyproj import Geod

# WGS-84 defining parameters (NIMA TR8350.2, 3rd ed., table 3.1).
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""First eccentricity squared."""
WGS84_EP2 = WGS84_E2 / (1.0 - WGS84_E2)
"""Second eccentricity squared."""

# Karney's geodesic algorithms (C. F. F. Karney, "Algorithms for geodesics", J. Geodesy 87, 2013),
# through PROJ's implementation of GeographicLib.
_GEOD = Geod(ellps="WGS84")

ArrayLike3 = Sequence[float] | np.ndarray
ArrayLike = float | Sequence[float] | np.ndarray


class GeodesyInputError(ValueError):
    """A coordinate that is not a finite number, or a latitude outside [-90, 90]."""


def _as_points(values: ArrayLike3) -> tuple[np.ndarray, bool]:
    arr = np.asarray(values, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.shape[-1] != 3:
        raise GeodesyInputError(f"expected 3 coordinates per point, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GeodesyInputError("coordinates must be finite numbers")
    return arr, single


def _check_latitudes(lat_deg: np.ndarray) -> None:
    if np.any(np.abs(lat_deg) > 90.0):
        raise GeodesyInputError("latitude must lie in [-90, 90] degrees")


def _out(arr: np.ndarray, single: bool):
    if single:
        return (float(arr[0, 0]), float(arr[0, 1]), float(arr[0, 2]))
    return arr


def geodetic_to_ecef(geodetic: ArrayLike3):
    """Geodetic ``(lat_deg, lon_deg, h_m)`` to Earth-centred Earth-fixed ``(x_m, y_m, z_m)``."""
    pts, single = _as_points(geodetic)
    _check_latitudes(pts[:, 0])
    lat = np.radians(pts[:, 0])
    lon = np.radians(pts[:, 1])
    h = pts[:, 2]
    sin_lat = np.sin(lat)
    cos_lat = np.cos(lat)
    # Prime-vertical radius of curvature N(phi) = a / sqrt(1 - e^2 sin^2 phi) (TR8350.2 eq. 4-15).
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sin_lat * sin_lat)
    x = (n + h) * cos_lat * np.cos(lon)
    y = (n + h) * cos_lat * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h) * sin_lat
    return _out(np.column_stack((x, y, z)), single)


def ecef_to_geodetic(ecef: ArrayLike3):
    """ECEF ``(x_m, y_m, z_m)`` to geodetic ``(lat_deg, lon_deg, h_m)``.

    Bowring's parametric-latitude start followed by Newton-style refinement; converges below
    1e-12 degrees and 0.1 mm in three iterations anywhere outside the Earth's core.
    """
    pts, single = _as_points(ecef)
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    # Bowring (1976), "Transformation from spatial to geographical coordinates", Survey Review 23.
    beta = np.arctan2(z * WGS84_A_M, p * WGS84_B_M)
    lat = np.arctan2(
        z + WGS84_EP2 * WGS84_B_M * np.sin(beta) ** 3,
        p - WGS84_E2 * WGS84_A_M * np.cos(beta) ** 3,
    )
    for _ in range(3):
        beta = np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat))
        lat = np.arctan2(
            z + WGS84_EP2 * WGS84_B_M * np.sin(beta) ** 3,
            p - WGS84_E2 * WGS84_A_M * np.cos(beta) ** 3,
        )
    sin_lat = np.sin(lat)
    n = WGS84_A_M / np.sqrt(1.0 - WGS84_E2 * sin_lat * sin_lat)
    # Height that stays well conditioned at the poles: h = p cos(phi) + z sin(phi) - a^2 / N.
    h = p * np.cos(lat) + z * sin_lat - WGS84_A_M * WGS84_A_M / n
    return _out(np.column_stack((np.degrees(lat), np.degrees(lon), h)), single)


def ecef_to_enu_rotations(lat_deg: ArrayLike, lon_deg: ArrayLike) -> np.ndarray:
    """The rotations (N, 3, 3) taking ECEF vectors to East-North-Up at each (lat, lon).

    Rows are the unit vectors east, north, up expressed in ECEF (standard local-tangent-plane
    rotation, e.g. Hofmann-Wellenhof et al., GNSS, 2008, eq. 10.21).
    """
    lat = np.radians(np.atleast_1d(np.asarray(lat_deg, dtype=float)))
    lon = np.radians(np.atleast_1d(np.asarray(lon_deg, dtype=float)))
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    zero = np.zeros_like(lat)
    return np.stack(
        [
            np.stack([-so, co, zero], -1),
            np.stack([-sl * co, -sl * so, cl], -1),
            np.stack([cl * co, cl * so, sl], -1),
        ],
        -2,
    )


def ecef_to_enu_rotation(lat_deg: float, lon_deg: float) -> np.ndarray:
    """The 3x3 rotation taking ECEF vectors to East-North-Up at one (lat, lon).

    >>> ecef_to_enu_rotation(0.0, 0.0).tolist()  # east = +y, north = +z, up = +x at (0, 0)
    [[-0.0, 1.0, 0.0], [-0.0, -0.0, 1.0], [1.0, 0.0, 0.0]]
    """
    return ecef_to_enu_rotations(lat_deg, lon_deg)[0]


def _origin(origin: ArrayLike3) -> tuple[float, float, float]:
    o, single = _as_points(origin)
    if not single:
        raise GeodesyInputError("the ENU origin must be one point")
    _check_latitudes(o[:, 0])
    return float(o[0, 0]), float(o[0, 1]), float(o[0, 2])


def geodetic_to_enu(origin: ArrayLike3, point: ArrayLike3):
    """East-North-Up metres of ``point`` in the tangent frame at ``origin`` (both geodetic)."""
    lat0, lon0, h0 = _origin(origin)
    pts, single = _as_points(point)
    ecef = np.asarray(geodetic_to_ecef(pts))
    ecef0 = np.asarray(geodetic_to_ecef((lat0, lon0, h0)))
    enu = (ecef - ecef0) @ ecef_to_enu_rotation(lat0, lon0).T
    return _out(enu, single)


def enu_to_geodetic(origin: ArrayLike3, enu: ArrayLike3):
    """Geodetic position of East-North-Up metres ``enu`` in the tangent frame at ``origin``."""
    lat0, lon0, h0 = _origin(origin)
    pts, single = _as_points(enu)
    ecef0 = np.asarray(geodetic_to_ecef((lat0, lon0, h0)))
    ecef = pts @ ecef_to_enu_rotation(lat0, lon0) + ecef0
    return _out(np.asarray(ecef_to_geodetic(ecef)), single)


def _latlon(p: Sequence[float]) -> tuple[float, float]:
    lat, lon = float(p[0]), float(p[1])
    if not (math.isfinite(lat) and math.isfinite(lon)):
        raise GeodesyInputError("coordinates must be finite numbers")
    if abs(lat) > 90.0:
        raise GeodesyInputError("latitude must lie in [-90, 90] degrees")
    return lat, lon


def bearing_deg(origin: Sequence[float], target: Sequence[float]) -> float:
    """Initial geodesic azimuth from ``origin`` to ``target`` (lat, lon in degrees), in [0, 360).

    Degrees clockwise from true North on the WGS-84 ellipsoid (Karney 2013); 0 for coincident points.
    """
    lat1, lon1 = _latlon(origin)
    lat2, lon2 = _latlon(target)
    az12, _az21, dist = _GEOD.inv(lon1, lat1, lon2, lat2)
    if dist == 0.0:
        return 0.0
    return float(az12) % 360.0


def distance_m(origin: Sequence[float], target: Sequence[float]) -> float:
    """Geodesic distance in metres on the WGS-84 ellipsoid between two (lat, lon) points (Karney 2013)."""
    lat1, lon1 = _latlon(origin)
    lat2, lon2 = _latlon(target)
    _az12, _az21, dist = _GEOD.inv(lon1, lat1, lon2, lat2)
    return float(dist)
