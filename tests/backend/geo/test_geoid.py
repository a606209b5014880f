"""The EGM96 geoid undulation against NGA's own EGM96 test points (the check values NGA ships with
its EGM96 program, computed from the spherical-harmonic model, not from the grid the platform
interpolates): within 0.1 m, well under a drone's GNSS height error."""

from __future__ import annotations

import math

import pytest

from campata.geo import geoid

NGA_EGM96_TEST_POINTS = [  # latitude, longitude (degrees east, 0-360), N in metres
    (38.6281550, 269.7791550, -31.628),
    (-14.6212170, 305.0211140, -2.969),
    (46.8743190, 102.4487290, -43.575),
    (-23.6174460, 133.8747120, 15.871),
    (38.6254730, 359.9995000, 50.066),
    (-0.4667440, 0.0023000, 17.329),
]
GRID_TOLERANCE_M = 0.1
"""The 15-minute grid interpolated bilinearly against the spherical harmonics it samples."""


@pytest.mark.parametrize(("lat", "lon", "n_m"), NGA_EGM96_TEST_POINTS)
def test_the_undulation_matches_ngas_egm96_test_values(lat: float, lon: float, n_m: float) -> None:
    assert geoid.geoid_undulation_m(lat, lon) == pytest.approx(n_m, abs=GRID_TOLERANCE_M)
    # east longitudes past 180 and their negative equivalents are the same place
    assert geoid.geoid_undulation_m(lat, lon - 360.0) == pytest.approx(geoid.geoid_undulation_m(lat, lon), abs=1e-9)


def test_the_undulation_is_continuous_across_the_antimeridian_and_defined_at_the_poles() -> None:
    east, west = geoid.geoid_undulation_m(10.0, 179.999), geoid.geoid_undulation_m(10.0, -179.999)
    assert abs(east - west) < 0.05
    for lat in (90.0, -90.0):
        assert math.isfinite(geoid.geoid_undulation_m(lat, 0.0))


def test_a_point_off_the_globe_is_refused() -> None:
    for lat, lon in ((91.0, 0.0), (float("nan"), 0.0), (0.0, float("inf"))):
        with pytest.raises(ValueError):
            geoid.geoid_undulation_m(lat, lon)


def test_without_a_grid_the_error_says_what_to_install(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    monkeypatch.setattr(geoid, "DEBIAN_GRID", tmp_path / "none.gtx")
    monkeypatch.setattr(geoid, "PROJ_GRID_NAME", "none.tif")
    monkeypatch.delenv(geoid.GRID_ENV, raising=False)
    geoid._vgridshift.cache_clear()
    try:
        with pytest.raises(geoid.GeoidUnavailableError, match="install the Debian package proj-data"):
            geoid.geoid_undulation_m(40.0, 14.0)
    finally:
        geoid._vgridshift.cache_clear()
