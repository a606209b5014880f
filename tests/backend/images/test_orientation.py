"""The camera-frame convention: hand-worked rotations and the heading/pitch/roll round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from campata.images.orientation import (
    OrientationError,
    hpr_from_quaternion,
    matrix_from_hpr,
    matrix_from_quaternion,
    normalize_quaternion,
    optical_axis_enu,
    quaternion_angle_deg,
    quaternion_from_hpr,
)

S45 = math.sqrt(0.5)


def test_a_level_camera_looking_north_is_a_quarter_turn_about_east():
    q = quaternion_from_hpr(0.0, 0.0, 0.0)
    assert q == pytest.approx({"x": S45, "y": 0.0, "z": 0.0, "w": S45}, abs=1e-15)
    r = matrix_from_quaternion(q)
    # Camera x -> East, camera y -> Up, optical axis -z -> North.
    np.testing.assert_allclose(r[:, 0], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(r[:, 1], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(optical_axis_enu(r), [0, 1, 0], atol=1e-15)


def test_heading_is_clockwise_from_north():
    # Looking East: q = Rz(-90 deg) * Rx(90 deg) = (cos45 * (x) ...), worked by hand:
    # Rz(-90) = (0, 0, -S45, S45), Rx(90) = (S45, 0, 0, S45); product (Hamilton) = (0.5, -0.5, -0.5, 0.5).
    q = quaternion_from_hpr(90.0, 0.0, 0.0)
    assert q == pytest.approx({"x": 0.5, "y": -0.5, "z": -0.5, "w": 0.5}, abs=1e-15)
    np.testing.assert_allclose(optical_axis_enu(matrix_from_quaternion(q)), [1, 0, 0], atol=1e-15)


def test_pitch_raises_the_optical_axis_and_roll_turns_the_camera_clockwise():
    axis = optical_axis_enu(matrix_from_hpr(0.0, 30.0, 0.0))
    np.testing.assert_allclose(axis, [0, math.cos(math.radians(30)), 0.5], atol=1e-15)
    r = matrix_from_hpr(0.0, 0.0, 10.0)
    # The right edge of the image dips: camera x gets a downward component -sin(roll).
    assert r[2, 0] == pytest.approx(-math.sin(math.radians(10.0)), abs=1e-15)


@pytest.mark.parametrize(
    ("h", "p", "r"),
    [(0.0, 0.0, 0.0), (37.25, 25.0, -3.5), (212.5, -30.0, 4.0), (359.9, 89.0, 179.0), (180.0, -45.0, -120.0)],
)
def test_heading_pitch_and_roll_survive_the_quaternion(h, p, r):
    assert hpr_from_quaternion(quaternion_from_hpr(h, p, r)) == pytest.approx((h, p, r), abs=1e-9)


def test_a_nadir_view_reports_roll_zero_and_the_heading_of_the_image_top():
    h, p, r = hpr_from_quaternion(quaternion_from_hpr(45.0, -90.0, 0.0))
    assert (h, p, r) == pytest.approx((45.0, -90.0, 0.0), abs=1e-9)
    top = matrix_from_hpr(45.0, -90.0, 0.0)[:, 1]
    assert math.degrees(math.atan2(top[0], top[1])) == pytest.approx(45.0, abs=1e-9)


def test_degenerate_quaternions_are_refused():
    with pytest.raises(OrientationError):
        normalize_quaternion({"x": 0.0, "y": 0.0, "z": 0.0, "w": 0.0})
    with pytest.raises(OrientationError):
        normalize_quaternion({"x": float("nan"), "y": 0.0, "z": 0.0, "w": 1.0})


def test_quaternion_angle_measures_the_rotation_between_orientations():
    assert quaternion_angle_deg(quaternion_from_hpr(10, 0, 0), quaternion_from_hpr(40, 0, 0)) == pytest.approx(30.0)
