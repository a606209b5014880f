"""Write geodesy.json: reference values for WGS-84 <-> ECEF <-> ENU and geodesics.

The expected values come from independent implementations, not from Campata's code: PROJ through
pyproj (``cart`` and ``topocentric`` operations) and GeographicLib (Karney's geodesic, the inverse
problem). Both the Python platform (tests/backend/geo) and the TypeScript client
(frontend/src/geo) must reproduce them within the stated tolerances.

Run: .venv/bin/python tests/vectors/generate_geodesy.py  (deterministic output)
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

from geographiclib.geodesic import Geodesic
from pyproj import Transformer

OUT = Path(__file__).with_name("geodesy.json")

to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

SITES = [
    ("Volto Santo viaduct, Naples", 40.86919, 14.25741, 35.0),
    ("equator, prime meridian", 0.0, 0.0, 0.0),
    ("east of the antimeridian, Chukotka", 65.7, 179.9999, 12.0),
    ("west of the antimeridian, Alaska", 65.7, -179.9999, 12.0),
    ("high latitude, Svalbard", 78.22, 15.65, 40.0),
    ("near the north pole", 89.99, 45.0, 0.0),
    ("southern hemisphere, Wellington", -41.2865, 174.7762, 5.0),
    ("below the ellipsoid, Dead Sea", 31.5, 35.5, -430.0),
    ("high altitude, La Paz", -16.5, -68.15, 3640.0),
]


def topocentric(lat0: float, lon0: float, h0: float) -> Transformer:
    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        "+step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}"
    )


def main() -> None:
    rng = random.Random(20261214)
    ecef_cases = []
    for name, lat, lon, h in SITES:
        x, y, z = to_ecef.transform(lon, lat, h)
        ecef_cases.append({"name": name, "lat": lat, "lon": lon, "h_ellipsoid": h, "ecef": [x, y, z]})

    enu_cases = []
    for name, lat0, lon0, h0 in SITES:
        topo = topocentric(lat0, lon0, h0)
        for dist in (0.01, 10.0, 200.0, 5000.0, 50000.0):
            az = rng.uniform(0.0, 2 * math.pi)
            # A point at roughly `dist` metres: offset in degrees, then let PROJ give the exact ENU.
            dlat = dist * math.cos(az) / 111_320.0
            dlon = dist * math.sin(az) / (111_320.0 * max(math.cos(math.radians(lat0)), 1e-3))
            lat = max(min(lat0 + dlat, 89.999999), -89.999999)
            lon = lon0 + dlon
            lon = (lon + 180.0) % 360.0 - 180.0
            h = h0 + rng.uniform(-20.0, 20.0)
            e, n, u = topo.transform(lat, lon, h)
            enu_cases.append(
                {
                    "name": f"{name}, ~{dist:g} m",
                    "origin": {"lat": lat0, "lon": lon0, "h_ellipsoid": h0},
                    "point": {"lat": lat, "lon": lon, "h_ellipsoid": h},
                    "enu": [e, n, u],
                }
            )

    geodesic_cases = []
    for name, lat0, lon0, _ in SITES:
        for dist in (1.0, 100.0, 10_000.0, 1_000_000.0):
            az = rng.uniform(-180.0, 180.0)
            direct = Geodesic.WGS84.Direct(lat0, lon0, az, dist)
            lat2, lon2 = direct["lat2"], (direct["lon2"] + 180.0) % 360.0 - 180.0
            inv = Geodesic.WGS84.Inverse(lat0, lon0, lat2, lon2)
            geodesic_cases.append(
                {
                    "name": f"{name}, {dist:g} m",
                    "from": {"lat": lat0, "lon": lon0},
                    "to": {"lat": lat2, "lon": lon2},
                    "distance_m": inv["s12"],
                    "initial_bearing_deg": inv["azi1"] % 360.0,
                }
            )

    doc = {
        "description": (
            "WGS-84 geodesy reference values from PROJ (pyproj: cart, topocentric) and GeographicLib "
            "(geodesic inverse). Angles in degrees, lengths in metres, heights above the ellipsoid, "
            "bearings clockwise from true North in [0, 360)."
        ),
        "generator": "tests/vectors/generate_geodesy.py",
        "ellipsoid": {"name": "WGS84", "a": 6378137.0, "inverse_flattening": 298.257223563},
        "tolerances": {
            "ecef_m": 1e-6,
            "geodetic_deg": 1e-10,
            "height_m": 1e-6,
            "enu_m": 1e-6,
            "geodesic_distance_m": 1e-6,
            "geodesic_relative_distance": 1e-9,
            "bearing_deg": 1e-7,
        },
        "geodetic_to_ecef": ecef_cases,
        "geodetic_to_enu": enu_cases,
        "geodesic": geodesic_cases,
    }
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {OUT} ({len(ecef_cases)} ECEF, {len(enu_cases)} ENU, {len(geodesic_cases)} geodesic cases)")


if __name__ == "__main__":
    main()
