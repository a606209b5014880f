"""Geoid undulation: how far mean sea level (the EGM96 geoid) lies above the WGS-84 ellipsoid, so
that a height above the ellipsoid ``h`` is ``H = h - N`` above sea level.

Some cameras write an ellipsoidal height where Exif wants one above sea level (Skydio X10:
"GPSAltitude: WGS84 ellipsoidal"); :mod:`campata.images.reader` turns it into a height above sea
level with :func:`geoid_undulation_m`.

The model is NGA's EGM96 on its 15-minute grid, as the Debian package ``proj-data`` installs it
(``/usr/share/proj/egm96_15.gtx``; ``infra/scripts/install-system-deps.sh``, ``infra/Dockerfile``),
interpolated bilinearly by PROJ's ``vgridshift`` through pyproj (``Z + N``: "+multiplier=1"). Against
NGA's own EGM96 test points (computed from the spherical harmonics) it is within 6 cm
(``tests/backend/geo/test_geoid.py``), far below a drone's GNSS height error.

>>> round(geoid_undulation_m(0.0, 0.0), 2)  # where the Greenwich meridian meets the equator
17.16
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path

GRID_ENV = "CAMPATA_GEOID_GRID"
"""An EGM96 grid file (GTX or GeoTIFF) to use instead of the ones looked for below."""
DEBIAN_GRID = Path("/usr/share/proj/egm96_15.gtx")
"""Where Debian's ``proj-data`` puts the EGM96 15' grid."""
PROJ_GRID_NAME = "us_nga_egm96_15.tif"
"""The same grid's name in the PROJ-data collection (in pyproj's own data folder when installed there)."""


class GeoidUnavailableError(RuntimeError):
    """No EGM96 grid is installed, so an ellipsoidal height cannot be turned into one above sea level."""


def _grid_path() -> Path:
    import pyproj.datadir

    candidates = [Path(p) for p in (os.environ.get(GRID_ENV),) if p]
    candidates += [DEBIAN_GRID, Path(pyproj.datadir.get_data_dir()) / PROJ_GRID_NAME]
    for path in candidates:
        if path.is_file():
            return path
    raise GeoidUnavailableError(
        "no EGM96 geoid grid is installed (looked at " + ", ".join(map(str, candidates))
        + "): install the Debian package proj-data (infra/scripts/install-system-deps.sh)")


@functools.cache
def _vgridshift():
    from pyproj import Transformer
    from pyproj.exceptions import ProjError

    path = _grid_path()
    try:
        return Transformer.from_pipeline(f"+proj=vgridshift +grids={path} +multiplier=1")
    except ProjError as exc:
        raise GeoidUnavailableError(f"the geoid grid {path} cannot be read: {exc}") from None


def geoid_undulation_m(lat_deg: float, lon_deg: float) -> float:
    """EGM96 geoid height N above the WGS-84 ellipsoid at a point, metres (-107 to +85 on Earth).
    Raises GeoidUnavailableError when no grid is installed, ValueError for a point off the globe."""
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and -90.0 <= lat_deg <= 90.0):
        raise ValueError(f"({lat_deg}, {lon_deg}) is not a position on the globe")
    lon = math.remainder(lon_deg, 360.0)
    _, _, n = _vgridshift().transform(lon, lat_deg, 0.0)
    if not math.isfinite(n):
        raise GeoidUnavailableError(f"the geoid grid gives no value at ({lat_deg}, {lon_deg})")
    return float(n)
