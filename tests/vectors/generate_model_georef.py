"""Write model-georef.json: model-frame points -> WGS-84 for georeferenced IFC models.

For each model the expected georeference (origin, azimuth of model +Y, scale) and the WGS-84
positions of model points are computed here from the numbers written in the IFC file with PROJ
(pyproj), independently of Campata's georeferencing code:

- the origin is PROJ's inverse projection of the map conversion's (Eastings, Northings);
- the azimuth and the scale come from geodesics (GeographicLib) between the WGS-84 images (the
  full IfcMapConversion formula, then PROJ's inverse projection and datum transformation) of the
  origin and of points 1 m along model X and Y: the azimuth of +Y, and the mean length of the two
  axes times the elevation factor (R + h) / R for the origin's height h (R the Gaussian mean
  radius), since the tangent-frame similarity keeps ENU metres at height h;
- ``similarity_points``: the model point taken to ENU with that similarity
  (east = s (x cos a + y sin a), north = s (-x sin a + y cos a), up = s z) and to WGS-84 with
  PROJ's inverse topocentric + cartesian conversions: what every implementation of
  ``model_to_wgs84`` must reproduce to the micrometre;
- ``map_points``: the model point through the full IfcMapConversion formula and PROJ's inverse
  projection (height = map height): the local similarity must agree within the stated tolerance
  (horizontally 1 mm plus |z| d / R, because the tangent frame keeps the origin's vertical;
  vertically 1 mm plus the Earth-curvature drop d^2 / 2R, 1.4 cm at 424 m, plus |scale - 1| |z|
  since the similarity scales heights too).

The demo viaduct is generated with campata.demo (the file under test); its expected values again
come from its IfcMapConversion numbers and PROJ.

Run: .venv/bin/python tests/vectors/generate_model_georef.py  (deterministic output)
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import ifcopenshell
import pyproj
from geographiclib.geodesic import Geodesic

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).with_name("model-georef.json")
DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ifc"

WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563
WGS84_E2 = WGS84_F * (2 - WGS84_F)

MODEL_POINTS = [
    (0.0, 0.0, 0.0),
    (10.0, 0.0, 0.0),
    (0.0, 10.0, 0.0),
    (0.0, 0.0, 10.0),
    (-35.5, 120.25, 4.0),
    (225.0, -6.0, 7.25),
    (300.0, 300.0, -17.0),
]

# Map metres per model metre, by hand from each file's units and Scale.
MAP_CONVERSION_FILES = [
    {
        "name": "buildingSMART geographic referencing, UTM (EPSG:25832)",
        "file": "ifc43-sample-models/placements-and-gis-referencing/geographic-referencing-utm/geographic-referencing-utm.ifc",
        # millimetre project, metre map, Scale 1000 written map-to-project: one model metre is one map metre.
        "map_m_per_model_m": 1.0,
    },
    {
        "name": "buildingSMART geographic referencing, Gauss-Krueger (EPSG:31467)",
        "file": "ifc43-sample-models/placements-and-gis-referencing/geographic-referencing-gk/geographic-referencing-gk.ifc",
        "map_m_per_model_m": 1.0,
    },
    {
        "name": "IfcOpenShell unit fixture 1: metre project, millimetre map, Scale 1000 (EPSG:3857)",
        "file": "ifcopenshell-geolocation/geolocation-unit1.ifc",
        # 1 model m * Scale 1000 = 1000 map mm = 1 map m.
        "map_m_per_model_m": 1.0,
    },
    {
        "name": "IfcOpenShell unit fixture 3: centimetre project, metre map, Scale 0.01 (EPSG:3857)",
        "file": "ifcopenshell-geolocation/geolocation-unit3.ifc",
        # 1 model m = 100 cm * Scale 0.01 = 1 map m.
        "map_m_per_model_m": 1.0,
    },
]

SITE_FILES = [
    {
        "name": "KIT FZK-Haus (IfcSite reference, TrueNorth 50 deg)",
        "file": "web-ifc-buildings/AC20-FZK-Haus.ifc",
    },
    {
        "name": "Duplex (IFC2X3 IfcSite reference)",
        "file": "web-ifc-buildings/duplex.ifc",
    },
]

METADATA = {
    "name": "explicit metadata in the paper's style (Volto Santo)",
    "georeference": {
        "latitude_deg": 40.86919,
        "longitude_deg": 14.25741,
        "altitude_m": 62.0,
        "azimuth_deg": 23.5,
        "scale": 1.0,
    },
}


def gaussian_radius_m(lat_deg: float) -> float:
    s2 = math.sin(math.radians(lat_deg)) ** 2
    return WGS84_A * math.sqrt(1 - WGS84_E2) / (1 - WGS84_E2 * s2)


def similarity_to_wgs84(georef: dict, xyz) -> list[float]:
    a = math.radians(georef["azimuth_deg"])
    s = georef["scale"]
    x, y, z = xyz
    e = s * (x * math.cos(a) + y * math.sin(a))
    n = s * (-x * math.sin(a) + y * math.cos(a))
    u = s * z
    pipeline = pyproj.Transformer.from_pipeline(
        "+proj=pipeline "
        f"+step +inv +proj=topocentric +ellps=WGS84 +lat_0={georef['latitude_deg']!r} "
        f"+lon_0={georef['longitude_deg']!r} +h_0={georef['altitude_m']!r} "
        "+step +inv +proj=cart +ellps=WGS84 "
        "+step +proj=unitconvert +xy_in=rad +xy_out=deg"
    )
    lon, lat, h = pipeline.transform(e, n, u)
    return [lat, lon, h]


def _map_conversion_case(spec: dict, path: Path) -> dict:
    f = ifcopenshell.open(str(path))
    op = f.by_type("IfcMapConversion")[0]
    crs_name = op.TargetCRS.Name
    crs = pyproj.CRS.from_user_input(crs_name)
    to_wgs84 = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    map_unit_m = 0.001 if "unit1" in spec["file"] else 1.0  # unit1's MapUnit is millimetre
    e0, n0, h0 = op.Eastings * map_unit_m, op.Northings * map_unit_m, op.OrthogonalHeight * map_unit_m
    lon0, lat0 = to_wgs84.transform(e0, n0)
    xaa = op.XAxisAbscissa if op.XAxisAbscissa is not None else 1.0
    xao = op.XAxisOrdinate if op.XAxisOrdinate is not None else 0.0
    theta = math.atan2(xao, xaa)
    factor_x = op.FactorX if op.is_a("IfcMapConversionScaled") else 1.0
    factor_y = op.FactorY if op.is_a("IfcMapConversionScaled") else 1.0
    def full_chain(xyz):
        x, y, z = (v * spec["map_m_per_model_m"] for v in xyz)
        x, y = x * factor_x, y * factor_y
        e = e0 + x * math.cos(theta) - y * math.sin(theta)
        n = n0 + x * math.sin(theta) + y * math.cos(theta)
        lon, lat = to_wgs84.transform(e, n)
        return [lat, lon, h0 + z]

    # Azimuth and scale from geodesics (GeographicLib) between the WGS-84 images of the origin and
    # of points 1 m along model X and Y: the direction and length of the model axes on the
    # ellipsoid, datum rotations and grid convergence included.
    geod = Geodesic.WGS84
    along_x = geod.Inverse(lat0, lon0, *full_chain((1.0, 0.0, 0.0))[:2])
    along_y = geod.Inverse(lat0, lon0, *full_chain((0.0, 1.0, 0.0))[:2])
    azimuth = along_y["azi1"] % 360.0
    elevation = (gaussian_radius_m(lat0) + h0) / gaussian_radius_m(lat0)
    scale = 0.5 * (along_x["s12"] + along_y["s12"]) * elevation
    georef = {"latitude_deg": lat0, "longitude_deg": lon0, "altitude_m": h0, "azimuth_deg": azimuth, "scale": scale}


    return {
        "name": spec["name"],
        "file": spec["file"],
        "source": "map_conversion",
        "crs": crs_name,
        "georeference": georef,
        "similarity_points": [{"model_m": list(p), "wgs84": similarity_to_wgs84(georef, p)} for p in MODEL_POINTS],
        "map_points": [{"model_m": list(p), "wgs84": full_chain(p)} for p in MODEL_POINTS],
    }


def _dms(value) -> float:
    parts = list(value) + [0] * (4 - len(value))
    d, m, s, us = parts[:4]
    return d + m / 60 + s / 3600 + us / 3.6e9


def _site_case(spec: dict) -> dict:
    f = ifcopenshell.open(str(DATA / spec["file"]))
    site = f.by_type("IfcSite")[0]
    context = [c for c in f.by_type("IfcGeometricRepresentationContext") if c.ContextType == "Model"][0]
    azimuth = 0.0
    if context.TrueNorth is not None:
        tx, ty = context.TrueNorth.DirectionRatios[:2]
        azimuth = math.degrees(math.atan2(-tx, ty)) % 360.0
    georef = {
        "latitude_deg": _dms(site.RefLatitude),
        "longitude_deg": _dms(site.RefLongitude),
        "altitude_m": float(site.RefElevation or 0.0),  # both files are in metres
        "azimuth_deg": azimuth,
        "scale": 1.0,
    }
    return {
        "name": spec["name"],
        "file": spec["file"],
        "source": "site_reference",
        "crs": None,
        "georeference": georef,
        "similarity_points": [{"model_m": list(p), "wgs84": similarity_to_wgs84(georef, p)} for p in MODEL_POINTS],
    }


def main() -> None:
    models = []
    for spec in MAP_CONVERSION_FILES:
        models.append(_map_conversion_case(spec, DATA / spec["file"]))
    sys.path.insert(0, str(ROOT / "backend"))
    from campata.demo.viaduct import write_viaduct

    with tempfile.TemporaryDirectory() as tmp:
        demo = write_viaduct(Path(tmp) / "volto-santo.ifc")
        models.append(
            _map_conversion_case(
                {"name": "demo Volto Santo viaduct (EPSG:32633, IfcMapConversionScaled)",
                 "file": "demo:volto-santo", "map_m_per_model_m": 1.0},
                demo,
            )
        )
    for spec in SITE_FILES:
        models.append(_site_case(spec))
    models.append(
        {
            "name": METADATA["name"],
            "file": None,
            "source": "metadata",
            "crs": None,
            "georeference": METADATA["georeference"],
            "similarity_points": [
                {"model_m": list(p), "wgs84": similarity_to_wgs84(METADATA["georeference"], p)} for p in MODEL_POINTS
            ],
        }
    )
    doc = {
        "description": (
            "Model-frame points (metres, z up) to WGS-84 (lat, lon degrees; height in the model's "
            "vertical datum, metres) for georeferenced IFC models, from each file's numbers and PROJ. "
            "georeference: origin, azimuth of model +Y clockwise from true North, true metres per "
            "model metre. similarity_points: the tangent-frame similarity of that georeference "
            "(model_to_wgs84). map_points: the full IfcMapConversion + inverse projection."
        ),
        "generator": "tests/vectors/generate_model_georef.py",
        "files_relative_to": "shared data folder ifc/ (../shared/data/ifc); 'demo:volto-santo' is "
                             "campata.demo.viaduct.write_viaduct(path) with the default 9 spans",
        "tolerances": {
            "origin_m": 0.001,
            "azimuth_deg": 1e-5,
            "scale_relative": 2e-7,
            "similarity_point_m": 1e-6,
            "map_point_horizontal_m": 0.001,
            "map_point_horizontal_note": "plus |z| d / 6.37e6 m (the tangent frame keeps the origin's "
                                         "vertical; d = horizontal distance from the origin); for "
                                         "EPSG:3857 plus e^2/2 d = 0.00336 d (not conformal)",
            "map_point_vertical_m": 0.001,
            "map_point_vertical_note": "plus d^2 / (2 * 6.37e6) m (Earth curvature) plus "
                                       "|scale - 1| |z| (the similarity scales z, the map "
                                       "conversion does not grid-scale heights)",
        },
        "models": models,
    }
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {OUT} ({len(models)} models)")


if __name__ == "__main__":
    main()
