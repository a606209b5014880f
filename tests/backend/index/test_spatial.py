"""Candidate boxes and point-to-extent distances, checked against GeographicLib (an independent
implementation of Karney's geodesics) by sampling."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from campata.index.spatial import candidate_boxes, distances_to_extents, extent_boxes

GEOD = Geodesic.WGS84


def _in_boxes(lat: float, lon: float, boxes) -> bool:
    return any(b[0] <= lat <= b[1] and b[2] <= lon <= b[3] for b in boxes)


@pytest.mark.parametrize(
    "lat, lon, radius_m",
    [
        (40.86919, 14.25741, 200.0),  # Volto Santo, the paper's S_max
        (0.0, 179.9995, 200.0),  # across the antimeridian, east side
        (-33.0, -179.9999, 5000.0),  # across the antimeridian, west side
        (89.9995, 10.0, 200.0),  # the circle reaches the North Pole
        (-89.99, 0.0, 2000.0),  # near the South Pole
        (78.22, 15.65, 200.0),  # Svalbard: high latitude, wide in longitude
        (65.0, 179.99, 3000.0),  # high latitude and the antimeridian together
    ],
)
def test_candidate_boxes_contain_every_point_at_the_radius(lat: float, lon: float, radius_m: float) -> None:
    boxes = candidate_boxes(lat, lon, radius_m)
    for azimuth in np.linspace(0.0, 360.0, 361):
        for fraction in (1.0, 0.5):
            p = GEOD.Direct(lat, lon, float(azimuth), radius_m * fraction)
            plon = (p["lon2"] + 180.0) % 360.0 - 180.0
            assert _in_boxes(p["lat2"], plon, boxes), (azimuth, p["lat2"], plon, boxes)


def test_candidate_boxes_are_not_much_larger_than_the_circle() -> None:
    (box,) = candidate_boxes(40.86919, 14.25741, 200.0)
    north = GEOD.Direct(40.86919, 14.25741, 0.0, 200.0)["lat2"] - 40.86919
    east = GEOD.Direct(40.86919, 14.25741, 90.0, 200.0)["lon2"] - 14.25741
    assert (box[1] - box[0]) / 2 == pytest.approx(north, rel=0.03)
    assert (box[3] - box[2]) / 2 == pytest.approx(east, rel=0.03)


def test_a_circle_over_the_antimeridian_gives_two_boxes_one_on_each_side() -> None:
    boxes = candidate_boxes(0.0, 179.9995, 200.0)
    assert len(boxes) == 2
    assert boxes[0][3] == 180.0 and boxes[1][2] == -180.0


def test_an_extent_over_the_antimeridian_is_stored_as_two_boxes() -> None:
    assert extent_boxes(-17.0, 179.9, -16.9, -179.9) == [(-17.0, -16.9, 179.9, 180.0), (-17.0, -16.9, -180.0, -179.9)]


def _sampled_distance(lat: float, lon: float, extent: tuple[float, float, float, float], n: int = 1001) -> float:
    """Minimum GeographicLib distance to densely sampled points of the extent's boundary."""
    min_lat, min_lon, max_lat, max_lon = extent
    span = (max_lon - min_lon) % 360.0
    lons = [min_lon + span * t for t in np.linspace(0, 1, n)]
    lats = list(np.linspace(min_lat, max_lat, n))
    points = [(min_lat, x) for x in lons] + [(max_lat, x) for x in lons]
    points += [(y, min_lon) for y in lats] + [(y, max_lon) for y in lats]
    return min(GEOD.Inverse(lat, lon, y, (x + 180) % 360 - 180)["s12"] for y, x in points)


@pytest.mark.parametrize(
    "point, extent",
    [
        ((40.8700, 14.2560), (40.8690, 14.2570, 40.8695, 14.2590)),  # south-west of a small viaduct
        ((40.8692, 14.2550), (40.8690, 14.2570, 40.8695, 14.2590)),  # due west: nearest on the meridian
        ((40.8710, 14.2580), (40.8690, 14.2570, 40.8695, 14.2590)),  # due north
        ((70.0010, 25.0000), (70.0000, 25.0050, 70.0020, 25.0100)),  # high latitude, west
        ((0.0005, 179.9990), (0.0000, -179.9995, 0.0010, -179.9980)),  # across the antimeridian
        ((-45.0, 170.0), (-45.02, 170.02, -45.01, 170.05)),  # kilometres away, southern hemisphere
    ],
)
def test_distance_to_an_extent_matches_geographiclib_sampling(point, extent) -> None:
    (d,) = distances_to_extents(point[0], point[1], [extent])
    expected = _sampled_distance(point[0], point[1], extent)
    # sampling overestimates by at most half a sample step squared over the distance: centimetres here
    assert d == pytest.approx(expected, abs=0.05, rel=1e-5)


def test_distance_is_zero_inside_an_extent_even_across_the_antimeridian() -> None:
    d = distances_to_extents(10.0, 179.99, [(9.0, 179.5, 11.0, -179.5), (9.0, -179.5, 11.0, -179.0)])
    assert d[0] == 0.0
    assert d[1] > 0.0


def test_random_extents_agree_with_geographiclib_sampling() -> None:
    rng = random.Random(20261214)
    for _ in range(15):
        lat = rng.uniform(-80, 80)
        lon = rng.uniform(-180, 180)
        e_lat = lat + rng.uniform(-0.01, 0.01)
        e_lon = lon + rng.uniform(-0.01, 0.01)
        extent = (e_lat, e_lon, e_lat + rng.uniform(0, 0.005), e_lon + rng.uniform(0, 0.005))
        extent = (extent[0], (extent[1] + 180) % 360 - 180, extent[2], (extent[3] + 180) % 360 - 180)
        (d,) = distances_to_extents(lat, lon, [extent])
        assert math.isfinite(d)
        assert d == pytest.approx(_sampled_distance(lat, lon, extent, n=801), abs=0.1, rel=1e-4)
