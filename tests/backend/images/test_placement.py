"""Placement: quad corners at distance d in ENU, WGS-84 and the model frame (paper Figure 17)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from campata.ifc.georef import Georeference, model_to_wgs84
from campata.images.orientation import quaternion_from_hpr
from campata.images.placement import PlacementError, placement, quad_corners_camera
from campata.images.pose import CameraPose, Intrinsics

K = Intrinsics.from_fov(640, 480, 60.0, None, "test")
TAN30 = math.tan(math.radians(30.0))
TAN_V = 240 / (320 / TAN30)


def pose_at(lat, lon, alt, heading, pitch=0.0, roll=0.0):
    return CameraPose(lat, lon, alt, "campata-xmp", "rtk", 0.02, "full",
                      q_cameraToEnu=quaternion_from_hpr(heading, pitch, roll),
                      heading_deg=heading, pitch_deg=pitch, roll_deg=roll)


def test_the_quad_spans_the_field_of_view_at_the_chosen_distance():
    corners = quad_corners_camera(K, 5.0)
    np.testing.assert_allclose(corners[0], [-5 * TAN30, 5 * TAN_V, -5.0], atol=1e-12)  # top-left
    np.testing.assert_allclose(corners[2], [5 * TAN30, -5 * TAN_V, -5.0], atol=1e-12)  # bottom-right
    with pytest.raises(PlacementError):
        quad_corners_camera(K, 0.0)


def test_corners_in_enu_and_wgs84_for_a_camera_looking_east():
    lat, lon = 40.86919, 14.25741
    pl = placement(pose_at(lat, lon, 10.0, 90.0), K, [], 5.0)
    tl, tr, br, bl = (np.array(c) for c in pl["quad"]["corners_enu_m"])
    np.testing.assert_allclose(tl, [5.0, 5 * TAN30, 5 * TAN_V], atol=1e-12)  # left of East is North
    np.testing.assert_allclose(br, [5.0, -5 * TAN30, -5 * TAN_V], atol=1e-12)
    # WGS-84 of the top-left corner against GeographicLib's direct geodesic problem.
    east, north = tl[0], tl[1]
    g = Geodesic.WGS84.Direct(lat, lon, math.degrees(math.atan2(east, north)), math.hypot(east, north))
    c_lat, c_lon, c_alt = pl["quad"]["corners_wgs84"][0]
    assert c_lat == pytest.approx(g["lat2"], abs=1e-8)
    assert c_lon == pytest.approx(g["lon2"], abs=1e-8)
    assert c_alt == pytest.approx(10.0 + 5 * TAN_V, abs=1e-3)


def test_corners_in_a_rotated_model_frame_follow_the_models_azimuth():
    georef = Georeference(40.86919, 14.25741, 60.0, azimuth_deg=332.0)
    lat, lon, alt = model_to_wgs84(georef, (25.0, -20.0, 1.6))
    pl = placement(pose_at(lat, lon, alt, 332.0), K, [("m", georef)], 8.0)
    model = pl["models"][0]
    np.testing.assert_allclose(model["p_cameraInModel_m"], [25.0, -20.0, 1.6], atol=1e-6)
    corners = np.array(model["quad_corners_model_m"])
    # North at the camera differs from North at the model origin 30 m away by the meridian convergence
    # (about 2.5e-4 deg here), 3e-5 m at 8 m: hence 1e-4 m.
    np.testing.assert_allclose(corners[:, 1], -12.0, atol=1e-4)  # 8 m along the model's +Y
    np.testing.assert_allclose(corners[0], [25.0 - 8 * TAN30, -12.0, 1.6 + 8 * TAN_V], atol=1e-4)
    # The frustum edges from the camera reach the quad corners at 8 m depth.
    rays = np.array(model["frustum_corner_rays_model"])
    np.testing.assert_allclose(np.array(model["p_cameraInModel_m"]) + 8.0 * rays, corners, atol=1e-9)


def test_a_photo_without_orientation_has_no_placement():
    pose = CameraPose(40.0, 14.0, 0.0, "exif-gps", "camera-gnss", 15.0, "none")
    with pytest.raises(PlacementError):
        placement(pose, K, [], 5.0)
