"""Georeferencing of real models against tests/vectors/model-georef.json (PROJ-made, shared with the
TypeScript client): the georeference found in each file, and model points taken to WGS-84."""

from __future__ import annotations

import json

import ifcopenshell
import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from campata.demo.viaduct import write_viaduct
from campata.ifc.georef import Georeference, auto_georeference, model_to_wgs84

GEOD = Geodesic.WGS84


@pytest.fixture(scope="module")
def vectors(vectors_dir):
    return json.loads((vectors_dir / "model-georef.json").read_text())


def _model_file(case, ifc_dir, tmp_path_factory):
    if case["file"] == "demo:volto-santo":
        return write_viaduct(tmp_path_factory.mktemp("demo") / "volto-santo.ifc")
    return ifc_dir / case["file"]


def _cases(vectors, with_file: bool):
    return [c for c in vectors["models"] if (c["file"] is not None) == with_file]


def test_vectors_cover_map_conversions_site_references_metadata_and_the_demo(vectors):
    sources = {c["source"] for c in vectors["models"]}
    assert sources == {"map_conversion", "site_reference", "metadata"}
    assert any(c["file"] == "demo:volto-santo" for c in vectors["models"])


def test_georeference_of_each_file_matches_the_vectors(vectors, ifc_dir, tmp_path_factory):
    tol = vectors["tolerances"]
    for case in _cases(vectors, with_file=True):
        path = _model_file(case, ifc_dir, tmp_path_factory)
        g = auto_georeference(ifcopenshell.open(str(path)))
        want = case["georeference"]
        assert g.source == case["source"], case["name"]
        if case["crs"]:
            assert g.crs == case["crs"], case["name"]
        d = GEOD.Inverse(g.latitude_deg, g.longitude_deg, want["latitude_deg"], want["longitude_deg"])["s12"]
        assert d <= tol["origin_m"], case["name"]
        assert g.altitude_m == pytest.approx(want["altitude_m"], abs=tol["origin_m"]), case["name"]
        assert abs((g.azimuth_deg - want["azimuth_deg"] + 180) % 360 - 180) <= tol["azimuth_deg"], case["name"]
        assert g.scale == pytest.approx(want["scale"], rel=tol["scale_relative"]), case["name"]


def test_similarity_points_are_reproduced_to_the_micrometre(vectors):
    tol = vectors["tolerances"]["similarity_point_m"]
    for case in vectors["models"]:
        g = Georeference(**case["georeference"], source=case["source"])
        pts = np.array([p["model_m"] for p in case["similarity_points"]])
        got = model_to_wgs84(g, pts)
        for row, p in zip(got, case["similarity_points"]):
            lat, lon, h = p["wgs84"]
            assert GEOD.Inverse(row[0], row[1], lat, lon)["s12"] <= tol, case["name"]
            assert row[2] == pytest.approx(h, abs=tol), case["name"]


def test_local_similarity_agrees_with_the_full_map_conversion(vectors, ifc_dir, tmp_path_factory):
    tol = vectors["tolerances"]
    for case in _cases(vectors, with_file=True):
        if "map_points" not in case:
            continue
        path = _model_file(case, ifc_dir, tmp_path_factory)
        g = auto_georeference(ifcopenshell.open(str(path)))
        for p in case["map_points"]:
            lat, lon, h = p["wgs84"]
            got = model_to_wgs84(g, p["model_m"])
            x, y, z = p["model_m"]
            d = float(np.hypot(x, y))
            # The stated tolerance: 1 mm, plus |z| d / R for the tilt of the vertical, plus for the
            # non-conformal EPSG:3857 the mean-scale error e^2/2 per metre (0.00336 d).
            allowed = tol["map_point_horizontal_m"] + abs(z) * d / 6.37e6
            if case["crs"] == "EPSG:3857":
                allowed += 0.00336 * d
            assert GEOD.Inverse(got[0], got[1], lat, lon)["s12"] <= allowed, (case["name"], p)
            # Vertically: 1 mm, the Earth curvature d^2 / 2R, and the uniform scale applied to z,
            # which the map conversion does not grid-scale: |scale - 1| |z|.
            curvature_m = d * d / (2 * 6.37e6)
            scale_m = abs(g.scale - 1.0) * abs(z)
            assert got[2] == pytest.approx(h, abs=tol["map_point_vertical_m"] + curvature_m + scale_m), (case["name"], p)
