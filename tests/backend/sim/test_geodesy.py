"""The simulator's and benchmark's geodesy passes the shared geodesy vectors (PROJ/GeographicLib),
as the platform's and the client's implementations do."""

from __future__ import annotations

import json

import numpy as np
import pytest

from campata.sim.geodesy import EnuFrame, ecef_to_geodetic, geodetic_to_ecef


@pytest.fixture(scope="module")
def vectors(vectors_dir):
    return json.loads((vectors_dir / "geodesy.json").read_text())


def test_geodetic_to_ecef_and_back_match_the_shared_vectors(vectors):
    tol = vectors["tolerances"]
    for v in vectors["geodetic_to_ecef"]:
        ecef = geodetic_to_ecef([v["lat"]], [v["lon"]], [v["h_ellipsoid"]])[0]
        assert np.allclose(ecef, v["ecef"], atol=tol["ecef_m"]), v["name"]
        lat, lon, h = ecef_to_geodetic(np.array([v["ecef"]]))
        assert abs(lat[0] - v["lat"]) <= tol["geodetic_deg"] and abs(h[0] - v["h_ellipsoid"]) <= tol["height_m"], v["name"]
        if abs(v["lat"]) < 90:
            dlon = (lon[0] - v["lon"] + 180) % 360 - 180
            assert abs(dlon) <= tol["geodetic_deg"], v["name"]


def test_enu_frames_match_the_shared_vectors_both_ways(vectors):
    tol = vectors["tolerances"]
    for v in vectors["geodetic_to_enu"]:
        o, p = v["origin"], v["point"]
        frame = EnuFrame(o["lat"], o["lon"], o["h_ellipsoid"])
        enu = frame.to_enu([p["lat"]], [p["lon"]], [p["h_ellipsoid"]])[0]
        assert np.allclose(enu, v["enu"], atol=tol["enu_m"]), v["name"]
        lat, lon, h = frame.to_geodetic(np.array([v["enu"]]))
        assert abs(lat[0] - p["lat"]) <= tol["geodetic_deg"] and abs(h[0] - p["h_ellipsoid"]) <= tol["height_m"], v["name"]
        assert abs((lon[0] - p["lon"] + 180) % 360 - 180) <= tol["geodetic_deg"] or abs(p["lat"]) > 89.999, v["name"]
