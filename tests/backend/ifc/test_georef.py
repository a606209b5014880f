"""Georeferencing of IFC models: the Georeference value, map conversions, site references.

Expected values are worked out by hand from the numbers written in each file (comments show the
arithmetic) or computed with pyproj / GeographicLib independently of campata.
"""

from __future__ import annotations

import math

import ifcopenshell
import numpy as np
import pyproj
import pytest
from geographiclib.geodesic import Geodesic

from campata.ifc.errors import GeoreferenceError
from campata.ifc.georef import (
    Georeference,
    auto_georeference,
    georeference_from_map_conversion,
    georeference_from_site,
    map_conversion_from_file,
    model_to_enu_matrix,
    model_to_map,
    model_to_wgs84,
    true_north_azimuth_deg,
    wgs84_to_model,
)

GEOD = Geodesic.WGS84
WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563
UTM = "ifc43-sample-models/placements-and-gis-referencing/geographic-referencing-utm/geographic-referencing-utm.ifc"
GK = "ifc43-sample-models/placements-and-gis-referencing/geographic-referencing-gk/geographic-referencing-gk.ifc"


def _open(ifc_dir, rel):
    return ifcopenshell.open(str(ifc_dir / rel))


# ---- the Georeference value ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"latitude_deg": 91.0, "longitude_deg": 0.0},
        {"latitude_deg": -90.5, "longitude_deg": 0.0},
        {"latitude_deg": math.nan, "longitude_deg": 0.0},
        {"latitude_deg": 0.0, "longitude_deg": 181.0},
        {"latitude_deg": 0.0, "longitude_deg": 0.0, "altitude_m": math.inf},
        {"latitude_deg": 0.0, "longitude_deg": 0.0, "azimuth_deg": math.nan},
        {"latitude_deg": 0.0, "longitude_deg": 0.0, "scale": 0.0},
        {"latitude_deg": 0.0, "longitude_deg": 0.0, "source": "guess"},
        {"latitude_deg": "north", "longitude_deg": 0.0},
    ],
)
def test_georeference_refuses_impossible_values(kwargs):
    with pytest.raises(GeoreferenceError):
        Georeference(**kwargs)


def test_georeference_normalises_azimuth_into_0_360():
    assert Georeference(0.0, 0.0, azimuth_deg=-30.0).azimuth_deg == pytest.approx(330.0)
    assert Georeference(0.0, 0.0, azimuth_deg=725.0).azimuth_deg == pytest.approx(5.0)


def test_model_y_axis_points_along_the_azimuth():
    # Azimuth 90: model +Y is east, +X is south. 100 m along +Y is 100 m due east (geodesic).
    g = Georeference(40.86919, 14.25741, 50.0, azimuth_deg=90.0)
    lat, lon, _ = model_to_wgs84(g, (0.0, 100.0, 0.0))
    inv = GEOD.Inverse(40.86919, 14.25741, lat, lon)
    assert inv["s12"] == pytest.approx(100.0, abs=1e-3)
    assert inv["azi1"] == pytest.approx(90.0, abs=1e-3)
    lat, lon, _ = model_to_wgs84(g, (100.0, 0.0, 0.0))
    assert GEOD.Inverse(40.86919, 14.25741, lat, lon)["azi1"] % 360 == pytest.approx(180.0, abs=1e-3)


def test_scale_stretches_model_lengths():
    g = Georeference(10.0, 20.0, 0.0, azimuth_deg=0.0, scale=2.0)
    lat, lon, alt = model_to_wgs84(g, (0.0, 50.0, 3.0))
    assert GEOD.Inverse(10.0, 20.0, lat, lon)["s12"] == pytest.approx(100.0, abs=1e-3)
    assert alt == pytest.approx(6.0, abs=1e-3)


def test_model_to_enu_matrix_is_a_scaled_rotation_about_up():
    g = Georeference(0.0, 0.0, azimuth_deg=30.0, scale=1.5)
    m = model_to_enu_matrix(g)
    # +Y at 30 deg east of north: ENU (1.5 sin 30, 1.5 cos 30, 0).
    assert np.allclose(m @ [0, 1, 0, 1], [0.75, 1.5 * math.cos(math.radians(30)), 0, 1])
    assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3) * 2.25)


def test_wgs84_to_model_inverts_model_to_wgs84_for_arrays():
    g = Georeference(-33.86, 151.2, 20.0, azimuth_deg=217.0, scale=0.9996)
    pts = np.array([[0.0, 0.0, 0.0], [120.0, -35.0, 4.0], [-800.0, 410.0, -12.0]])
    geo = model_to_wgs84(g, pts)
    back = wgs84_to_model(g, geo[:, 0], geo[:, 1], geo[:, 2])
    assert np.allclose(back, pts, atol=1e-6)


# ---- map conversions: hand-made fixtures --------------------------------------------------------


def test_rotated_map_conversion_follows_the_ifc_formula(ifc_dir):
    # geolocation-mapconversion-angle.ifc: millimetre project, IfcMapConversion E=15000 N=0 H=0,
    # XAxisAbscissa=0.866025 XAxisOrdinate=-0.5 (t = -30 deg), Scale omitted -> 0.001 map m per mm.
    f = _open(ifc_dir, "ifcopenshell-geolocation/geolocation-mapconversion-angle.ifc")
    conv = map_conversion_from_file(f)
    assert conv.scale_to_map == pytest.approx(0.001)
    assert conv.rotation_deg == pytest.approx(-30.0)
    # 1 m along model X: E = 15000 + cos(-30) = 15000.866, N = sin(-30) = -0.5.
    assert model_to_map(conv, (1.0, 0.0, 0.0)) == pytest.approx((15000.8660254, -0.5, 0.0))
    # 1 m along model Y: E = 15000 - sin(-30) = 15000.5, N = cos(-30) = 0.866.
    assert model_to_map(conv, (0.0, 1.0, 0.0)) == pytest.approx((15000.5, 0.8660254, 0.0))
    assert model_to_map(conv, (0.0, 0.0, 2.0)) == pytest.approx((15000.0, 0.0, 2.0))


def test_map_conversion_onto_an_unnamed_crs_gives_no_georeference(ifc_dir):
    # The same file's IfcProjectedCRS has an empty Name: no CRS to project with, no site lat/lon.
    f = _open(ifc_dir, "ifcopenshell-geolocation/geolocation-mapconversion-angle.ifc")
    assert georeference_from_map_conversion(f) is None
    assert auto_georeference(f) is None


@pytest.mark.parametrize("name", ["geolocation-unit1.ifc", "geolocation-unit2.ifc", "geolocation-unit3.ifc"])
def test_unit_and_scale_variants_put_the_model_in_the_same_place(ifc_dir, name):
    # unit1: metre project, MapUnit millimetre, E=10000, Scale=1000 (m -> mm).
    # unit2: metre project, MapUnit metre,      E=10,    Scale=1.
    # unit3: centimetre project, MapUnit metre, E=10,    Scale=0.01 (cm -> m).
    # All three: the model origin is 10 m east of (0, 0) on EPSG:3857 and a model metre is a map metre.
    f = _open(ifc_dir, f"ifcopenshell-geolocation/{name}")
    g = georeference_from_map_conversion(f)
    assert g.source == "map_conversion" and g.crs == "EPSG:3857"
    # Web Mercator on the equator: x = a * lon, so lon = 10 / a radians.
    assert g.latitude_deg == pytest.approx(0.0, abs=1e-12)
    assert g.longitude_deg == pytest.approx(math.degrees(10.0 / WGS84_A), abs=1e-12)
    assert g.azimuth_deg == pytest.approx(0.0, abs=1e-9)
    # EPSG:3857 is not conformal on the ellipsoid: at the equator one map metre is one true metre
    # east but (1 - e^2) true metres north; the local similarity takes the mean of the two.
    e2 = WGS84_F * (2 - WGS84_F)
    assert g.scale == pytest.approx((1.0 + (1.0 - e2)) / 2, rel=1e-9)
    # 1 model metre east: x = 11 m -> lon = 11 / a; the mean scale costs (1 - scale) * 1 m = 3.3 mm.
    lat, lon, _ = model_to_wgs84(g, (1.0, 0.0, 0.0))
    err_m = abs(math.radians(lon) - 11.0 / WGS84_A) * WGS84_A
    assert err_m == pytest.approx(1.0 - g.scale, abs=1e-5)


# ---- map conversions: buildingSMART's two CRSs for one building -------------------------------


def test_utm_and_gauss_krueger_files_place_the_building_alike(ifc_dir):
    utm = georeference_from_map_conversion(_open(ifc_dir, UTM))
    gk = georeference_from_map_conversion(_open(ifc_dir, GK))
    assert (utm.crs, gk.crs) == ("EPSG:25832", "EPSG:31467")
    # Tolerance: PROJ's stated accuracy of the DHDN -> WGS 84 operation it uses for EPSG:31467
    # (the BeTA2007 grid that would give ~0.1 m is not installed): typically 2-3 m.
    from pyproj.transformer import TransformerGroup

    group = TransformerGroup("EPSG:31467", "EPSG:4326", always_xy=True)
    accuracy_m = max(t.accuracy for t in group.transformers)
    assert 0 < accuracy_m <= 3.0
    distance = GEOD.Inverse(utm.latitude_deg, utm.longitude_deg, gk.latitude_deg, gk.longitude_deg)["s12"]
    assert distance <= accuracy_m
    assert utm.altitude_m == pytest.approx(113.7) and gk.altitude_m == pytest.approx(113.7)
    # Both grids have their central meridian at 9 E, so convergence and azimuth agree closely.
    assert abs(utm.azimuth_deg - gk.azimuth_deg) < 0.01
    assert utm.scale == pytest.approx(1 / 0.9996, rel=2e-4)  # UTM point scale factor ~0.9996
    assert gk.scale == pytest.approx(1.0, rel=2e-5)  # Gauss-Krueger scale 1 on the meridian


def test_utm_file_azimuth_is_grid_rotation_plus_convergence(ifc_dir):
    g = georeference_from_map_conversion(_open(ifc_dir, UTM))
    # XAxis (0.270600445976, 0.962691746426): model +X at t = atan2(0.9627, 0.2706) = 74.30 deg
    # counter-clockwise from grid east, so +Y has grid bearing -t. Meridian convergence at
    # longitude L, latitude P, central meridian 9 E (first-order, error < 1e-5 deg here):
    # gamma = (L - 9) sin P, and the true azimuth is grid bearing + gamma.
    t = math.degrees(math.atan2(0.962691746426, 0.270600445976))
    gamma = (g.longitude_deg - 9.0) * math.sin(math.radians(g.latitude_deg))
    assert g.azimuth_deg == pytest.approx((-t + gamma) % 360.0, abs=1e-3)
    # PROJ's meridian convergence has the same sign: true bearing = grid bearing + convergence.
    assert g.details["grid_convergence_deg"] == pytest.approx(gamma, abs=1e-3)


def test_utm_file_origin_matches_its_own_site_reference(ifc_dir):
    # IfcSite RefLatitude (49,5,43,983700) = 49 + 5/60 + 43.9837/3600 = 49.0955510 deg,
    # RefLongitude (8,26,1,247300) = 8 + 26/60 + 1.2473/3600 = 8.4336798 deg.
    g = georeference_from_map_conversion(_open(ifc_dir, UTM))
    lat = 49 + 5 / 60 + 43.9837 / 3600
    lon = 8 + 26 / 60 + 1.2473 / 3600
    assert GEOD.Inverse(g.latitude_deg, g.longitude_deg, lat, lon)["s12"] < 0.05


def test_utm_file_scale_1000_on_a_millimetre_project_is_read_as_unit_conversion(ifc_dir):
    conv = map_conversion_from_file(_open(ifc_dir, UTM))
    assert conv.file_scale == 1000.0 and conv.project_unit_m == 0.001
    assert conv.scale_to_map == pytest.approx(0.001)
    assert any("inverse" in n for n in conv.notes)


def test_local_equivalent_error_at_one_kilometre_is_as_documented(ifc_dir):
    """The docstring of georeference_from_map_conversion: < 1 mm horizontally, d^2/2R vertically."""
    f = _open(ifc_dir, UTM)
    g = georeference_from_map_conversion(f)
    conv = map_conversion_from_file(f)
    to_wgs84 = pyproj.Transformer.from_crs("EPSG:25832", "EPSG:4326", always_xy=True)
    for v in [(1000.0, 0.0, 0.0), (0.0, 1000.0, 0.0), (-707.1, 707.1, 0.0)]:
        e, n, h = model_to_map(conv, v)
        lon_full, lat_full = to_wgs84.transform(e, n)
        lat, lon, alt = model_to_wgs84(g, v)
        assert GEOD.Inverse(lat_full, lon_full, lat, lon)["s12"] < 1e-3
        # Earth curvature over 1 km: 1000^2 / (2 * 6.37e6) = 7.8 cm.
        assert alt - h == pytest.approx(1000.0**2 / (2 * 6.37e6), abs=0.005)


# ---- site references ----------------------------------------------------------------------------


def test_site_reference_with_true_north_of_the_fzk_house(ifc_dir):
    # IfcSite (49,6,1,566000) (8,26,11,540400) 110.; TrueNorth (0.766044, 0.642788): north lies
    # 50 deg clockwise of model +Y, so +Y points 50 deg west of north: azimuth 310.
    f = _open(ifc_dir, "web-ifc-buildings/AC20-FZK-Haus.ifc")
    assert true_north_azimuth_deg(f) == pytest.approx(310.0, abs=1e-6)
    g = auto_georeference(f)
    assert g.source == "site_reference"
    assert g.latitude_deg == pytest.approx(49 + 6 / 60 + 1.566 / 3600, abs=1e-9)
    assert g.longitude_deg == pytest.approx(8 + 26 / 60 + 11.5404 / 3600, abs=1e-9)
    assert g.altitude_m == pytest.approx(110.0)
    assert g.azimuth_deg == pytest.approx(310.0, abs=1e-6)


def test_site_reference_of_an_ifc2x3_model_with_negative_longitude(ifc_dir):
    # duplex.ifc: (41,52,27,840000) (-87,-38,-21,-839999): every component carries the sign.
    g = georeference_from_site(_open(ifc_dir, "web-ifc-buildings/duplex.ifc"))
    assert g.latitude_deg == pytest.approx(41 + 52 / 60 + 27.84 / 3600, abs=1e-9)
    assert g.longitude_deg == pytest.approx(-(87 + 38 / 60 + 21.839999 / 3600), abs=1e-9)


def test_site_at_zero_zero_is_a_placeholder_not_a_position(ifc_dir):
    f = _open(ifc_dir, "ifcopenshell-geolocation/manual-geolocation-coords.ifc")
    assert georeference_from_site(f) is None


def test_model_without_any_georeference_is_not_georeferenced(ifc_dir):
    assert auto_georeference(_open(ifc_dir, "web-ifc-buildings/IfcOpenHouse_IFC4.ifc")) is None


def test_explicit_metadata_wins_over_the_file(ifc_dir):
    meta = Georeference(40.86919, 14.25741, 30.0, azimuth_deg=12.0)
    assert auto_georeference(_open(ifc_dir, UTM), meta) is meta


def test_map_conversion_wins_over_the_site_reference(ifc_dir):
    # The UTM file has both; DESIGN.md's order puts the map conversion first.
    assert auto_georeference(_open(ifc_dir, UTM)).source == "map_conversion"


# ---- other georeferencing forms ----------------------------------------------------------------


def test_rigid_operation_onto_a_geographic_crs(ifc_dir):
    # The file's comment: the site lies at the bell tower on the island of Lake Bled, Slovenia.
    # IfcRigidOperation(IfcPlaneAngleMeasure(14.0902217), IfcPlaneAngleMeasure(46.3623297), 475.)
    # in degrees onto EPSG:4258 (ETRS89): first coordinate longitude, second latitude.
    f = _open(ifc_dir, "ifc43-sample-models/placements-and-gis-referencing/"
                       "geographic-referencing-rigid-operation/geographic-referencing-rigid-operation.ifc")
    g = auto_georeference(f)
    assert g.source == "map_conversion" and g.crs == "EPSG:4258"
    assert g.latitude_deg == pytest.approx(46.3623297, abs=1e-5)  # ETRS89 ~ WGS 84 within 1 m
    assert g.longitude_deg == pytest.approx(14.0902217, abs=1e-5)
    assert g.altitude_m == pytest.approx(475.0)
    assert g.azimuth_deg == pytest.approx(0.0) and g.scale == 1.0


def test_ifc2x3_map_conversion_property_sets(tmp_path):
    """IFC2X3 has no IfcMapConversion: the buildingSMART guide's ePSet_MapConversion on the project."""
    import ifcopenshell.guid

    model = ifcopenshell.file(schema="IFC2X3")
    mm = model.createIfcSIUnit(None, "LENGTHUNIT", "MILLI", "METRE")
    project = model.createIfcProject(ifcopenshell.guid.new(), None, "p", None, None, None, None, None,
                                     model.createIfcUnitAssignment([mm]))

    def pset(name, values):
        props = [model.create_entity("IfcPropertySingleValue", Name=k, NominalValue=v) for k, v in values]
        ps = model.createIfcPropertySet(ifcopenshell.guid.new(), None, name, None, props)
        model.createIfcRelDefinesByProperties(ifcopenshell.guid.new(), None, None, None, [project], ps)

    pset("ePSet_ProjectedCRS", [("Name", model.createIfcLabel("EPSG:32633")),
                                ("MapUnit", model.createIfcLabel("METRE"))])
    pset("ePSet_MapConversion", [
        ("Eastings", model.createIfcLengthMeasure(437423.48)),
        ("Northings", model.createIfcLengthMeasure(4524501.43)),
        ("OrthogonalHeight", model.createIfcLengthMeasure(62.0)),
        ("XAxisAbscissa", model.createIfcReal(1.0)),
        ("XAxisOrdinate", model.createIfcReal(0.0)),
        ("Scale", model.createIfcReal(0.001)),
    ])
    path = tmp_path / "epset.ifc"
    model.write(str(path))
    g = auto_georeference(ifcopenshell.open(str(path)))
    lon, lat = pyproj.Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True).transform(
        437423.48, 4524501.43
    )
    assert g.source == "map_conversion" and g.crs == "EPSG:32633"
    assert GEOD.Inverse(g.latitude_deg, g.longitude_deg, lat, lon)["s12"] < 1e-3
    assert g.altitude_m == pytest.approx(62.0)
    # Model +Y along grid north: the azimuth is the meridian convergence alone.
    factors = pyproj.Proj("EPSG:32633").get_factors(lon, lat)
    assert g.azimuth_deg == pytest.approx(factors.meridian_convergence % 360.0, abs=1e-6)


@pytest.mark.parametrize(
    "name, code",
    [("EPSG:25832", "25832"), ("EPSG: 25832", "25832"), ("epsg 3857", "3857"),
     ("WGS 84 / UTM zone 33N", "32633"), ("urn:ogc:def:crs:EPSG::31467", "31467")],
)
def test_crs_names_as_exporters_write_them(name, code):
    from campata.ifc.georef import _pyproj_crs

    assert _pyproj_crs(name).to_authority() == ("EPSG", code)


def test_unknown_crs_names_resolve_to_nothing():
    from campata.ifc.georef import _pyproj_crs

    assert _pyproj_crs("") is None and _pyproj_crs("my local grid") is None


def test_contradicting_true_north_and_site_reference_are_reported(tmp_path):
    import ifcopenshell.util.geolocation

    from campata.demo.viaduct import write_viaduct

    path = write_viaduct(tmp_path / "v.ifc", spans=1)
    f = ifcopenshell.open(str(path))
    assert auto_georeference(f).details["notes"] == []  # the demo is consistent
    context = [c for c in f.by_type("IfcGeometricRepresentationContext") if c.ContextType == "Model"][0]
    context.TrueNorth = f.createIfcDirection((0.0, 1.0))  # north along +Y: azimuth 0, not 332
    site = f.by_type("IfcSite")[0]
    site.RefLatitude = ifcopenshell.util.geolocation.dd2dms(40.87019, use_us=True)  # ~111 m north
    f.write(str(path))
    g = auto_georeference(ifcopenshell.open(str(path)))
    assert g.source == "map_conversion" and g.azimuth_deg == pytest.approx(332.0, abs=1e-3)
    notes = " ".join(g.details["notes"])
    assert "TrueNorth" in notes and "28.0 deg apart" in notes
    assert "IfcSite reference lies 111 m" in notes
