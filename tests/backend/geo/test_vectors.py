"""The Python geodesy against the shared vectors (tests/vectors/geodesy.json, made with PROJ and
GeographicLib), the same file the TypeScript client is checked against."""

from __future__ import annotations

import json
import math

import pytest

from campata.geo.enu import (
    bearing_deg,
    distance_m,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)


@pytest.fixture(scope="module")
def vectors(vectors_dir):
    return json.loads((vectors_dir / "geodesy.json").read_text())


def _angle_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_geodetic_to_ecef_matches_every_vector(vectors):
    tol = vectors["tolerances"]
    for case in vectors["geodetic_to_ecef"]:
        got = geodetic_to_ecef((case["lat"], case["lon"], case["h_ellipsoid"]))
        for g, want in zip(got, case["ecef"]):
            assert abs(g - want) <= tol["ecef_m"], case["name"]


def test_ecef_to_geodetic_inverts_every_vector(vectors):
    tol = vectors["tolerances"]
    for case in vectors["geodetic_to_ecef"]:
        lat, lon, h = ecef_to_geodetic(case["ecef"])
        assert abs(lat - case["lat"]) <= tol["geodetic_deg"], case["name"]
        if abs(case["lat"]) < 90.0:
            assert _angle_diff_deg(lon, case["lon"]) <= tol["geodetic_deg"], case["name"]
        assert abs(h - case["h_ellipsoid"]) <= tol["height_m"], case["name"]


def test_geodetic_to_enu_matches_every_vector(vectors):
    tol = vectors["tolerances"]
    for case in vectors["geodetic_to_enu"]:
        o, p = case["origin"], case["point"]
        origin = (o["lat"], o["lon"], o["h_ellipsoid"])
        got = geodetic_to_enu(origin, (p["lat"], p["lon"], p["h_ellipsoid"]))
        for g, want in zip(got, case["enu"]):
            assert abs(g - want) <= tol["enu_m"], case["name"]
        back = enu_to_geodetic(origin, case["enu"])
        assert abs(back[0] - p["lat"]) <= tol["geodetic_deg"], case["name"]
        assert _angle_diff_deg(back[1], p["lon"]) <= tol["geodetic_deg"], case["name"]
        assert abs(back[2] - p["h_ellipsoid"]) <= tol["height_m"], case["name"]


def test_geodesic_distance_and_bearing_match_every_vector(vectors):
    tol = vectors["tolerances"]
    for case in vectors["geodesic"]:
        a = (case["from"]["lat"], case["from"]["lon"])
        b = (case["to"]["lat"], case["to"]["lon"])
        want_d = case["distance_m"]
        allowed = max(tol["geodesic_distance_m"], tol["geodesic_relative_distance"] * want_d)
        assert abs(distance_m(a, b) - want_d) <= allowed, case["name"]
        if want_d > 0 and not math.isnan(case["initial_bearing_deg"]):
            assert _angle_diff_deg(bearing_deg(a, b), case["initial_bearing_deg"]) <= tol["bearing_deg"], case["name"]
