"""WGS-84 geodesy for the simulator and the benchmark, on arrays of points: geodetic <-> ECEF by the
platform's conversions (:mod:`campata.geo.enu`, checked against PROJ and GeographicLib by the
shared vectors), and East-North-Up tangent frames at a stated origin.

Heights here are ellipsoidal; callers add the geoid undulation to MSL heights first.

>>> import numpy as np
>>> frame = EnuFrame(40.86919, 14.25741, 150.0)
>>> enu = frame.to_enu(np.array([40.86919]), np.array([14.25741]), np.array([152.0]))
>>> np.round(enu, 6).tolist()
[[0.0, 0.0, 2.0]]
>>> lat, lon, h = frame.to_geodetic(np.array([[100.0, -50.0, 1.0]]))
>>> np.allclose(frame.to_enu(lat, lon, h), [[100.0, -50.0, 1.0]], atol=1e-6)
True
"""

from __future__ import annotations

import numpy as np

from campata.geo import enu


def geodetic_to_ecef(lat_deg, lon_deg, h_ellipsoid_m) -> np.ndarray:
    """(N, 3) ECEF metres of WGS-84 geodetic points."""
    points = np.column_stack([np.atleast_1d(np.asarray(v, dtype=float)) for v in (lat_deg, lon_deg, h_ellipsoid_m)])
    return np.asarray(enu.geodetic_to_ecef(points))


def ecef_to_geodetic(ecef: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lat_deg, lon_deg, h_ellipsoid_m) of ECEF points (N, 3); longitudes in [-180, 180]."""
    geodetic = np.asarray(enu.ecef_to_geodetic(np.atleast_2d(np.asarray(ecef, dtype=float))))
    return geodetic[:, 0], geodetic[:, 1], geodetic[:, 2]


class EnuFrame:
    """The East-North-Up tangent frame at a geodetic origin (ellipsoidal height)."""

    def __init__(self, lat0_deg: float, lon0_deg: float, h0_ellipsoid_m: float) -> None:
        self.lat0_deg, self.lon0_deg, self.h0_ellipsoid_m = lat0_deg, lon0_deg, h0_ellipsoid_m
        self.origin_ecef = geodetic_to_ecef([lat0_deg], [lon0_deg], [h0_ellipsoid_m])[0]
        self.r_ecef_to_enu = enu.ecef_to_enu_rotations(lat0_deg, lon0_deg)[0]

    def to_enu(self, lat_deg, lon_deg, h_ellipsoid_m) -> np.ndarray:
        """(N, 3) ENU metres of geodetic points."""
        return (geodetic_to_ecef(lat_deg, lon_deg, h_ellipsoid_m) - self.origin_ecef) @ self.r_ecef_to_enu.T

    def to_geodetic(self, enu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lat_deg, lon_deg, h_ellipsoid_m) of ENU points (N, 3)."""
        ecef = np.atleast_2d(enu) @ self.r_ecef_to_enu + self.origin_ecef
        return ecef_to_geodetic(ecef)

    def rotation_to_local_enu(self, lat_deg, lon_deg) -> np.ndarray:
        """Rotations (N, 3, 3) from this frame's axes to the ENU axes at each (lat, lon)."""
        return enu.ecef_to_enu_rotations(lat_deg, lon_deg) @ self.r_ecef_to_enu.T
