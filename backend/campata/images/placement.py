"""Placement of a photo in the DT scene: its camera in ENU and in each nearby model's frame, its
frustum, and the textured quad a viewer draws at a chosen distance along the optical axis (the
paper's Figure 17).

Pure functions. Frames: camera (x right, y up, -z optical axis; :mod:`campata.images.orientation`),
ENU at the camera (``enu``), ENU at a model's georeference origin, and the model frame
(:mod:`campata.ifc.georef`: model -> ENU is ``model_to_enu_matrix``, rotation about Up and a scale).

Quad corners: the image corners (0, 0), (W, 0), (W, H), (0, H) in pixels (top-left, top-right,
bottom-right, bottom-left) cast along the pinhole rays ``((u - cx)/fx, -(v - cy)/fy, -1)`` to depth
``d`` in front of the camera (depth measured along the optical axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from campata.geo.enu import ecef_to_enu_rotation, enu_to_geodetic, geodetic_to_enu
from campata.ifc.georef import Georeference, model_to_enu_matrix
from campata.images.orientation import matrix_from_quaternion, quaternion_from_matrix
from campata.images.pose import CameraPose, Intrinsics

DEFAULT_QUAD_DISTANCE_M = 5.0
"""Distance of the drawn image plane in front of the camera (the paper's alignment distance d*)."""
HAND_HELD_HEIGHT_M = 1.5
"""Assumed camera height above a model's origin when a photo states no altitude."""


class PlacementError(ValueError):
    """A placement that cannot be computed (no orientation, bad distance)."""


def image_corner_rays(intrinsics: Intrinsics) -> np.ndarray:
    """(4, 3) camera-frame rays through the image corners TL, TR, BR, BL, with unit depth (z = -1)."""
    w, h = intrinsics.width_px, intrinsics.height_px
    uv = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
    x = (uv[:, 0] - intrinsics.cx_px) / intrinsics.fx_px
    y = -(uv[:, 1] - intrinsics.cy_px) / intrinsics.fy_px
    return np.column_stack((x, y, -np.ones(4)))


def quad_corners_camera(intrinsics: Intrinsics, distance_m: float) -> np.ndarray:
    if not (math.isfinite(distance_m) and distance_m > 0):
        raise PlacementError("the quad distance must be a positive number of metres")
    return image_corner_rays(intrinsics) * distance_m


@dataclass(frozen=True)
class CameraInFrame:
    """The camera in some frame F: ``p_cameraInF`` (metres of F) and ``r_cameraToF``."""

    p_cameraInF: np.ndarray
    r_cameraToF: np.ndarray


def camera_altitude_m(pose: CameraPose, fallback_origin_alt_m: float) -> float:
    return pose.altitude_m if pose.altitude_m is not None else fallback_origin_alt_m + HAND_HELD_HEIGHT_M


def camera_in_model_enu(pose: CameraPose, georef: Georeference) -> CameraInFrame:
    """The camera in the ENU frame at the model's georeference origin.

    The rotation between the two tangent frames (camera position vs. model origin) is applied
    exactly through ECEF: R_enuCam->enuModel = R_ecef->enuModel . R_ecef->enuCam^T.
    """
    if pose.q_cameraToEnu is None:
        raise PlacementError("the photo has a position but no orientation")
    alt = camera_altitude_m(pose, georef.altitude_m)
    p = np.asarray(geodetic_to_enu(georef.origin, (pose.latitude_deg, pose.longitude_deg, alt)), dtype=float)
    r_enuCamToEnuModel = ecef_to_enu_rotation(georef.latitude_deg, georef.longitude_deg) @ ecef_to_enu_rotation(
        pose.latitude_deg, pose.longitude_deg
    ).T
    return CameraInFrame(p, r_enuCamToEnuModel @ matrix_from_quaternion(pose.q_cameraToEnu))


def model_to_camera(pose: CameraPose, georef: Georeference) -> tuple[np.ndarray, np.ndarray, CameraInFrame]:
    """``(A, b, camera_in_model)`` with ``p_camera = A @ p_model + b`` (metres in the camera frame)."""
    cam = camera_in_model_enu(pose, georef)
    m = model_to_enu_matrix(georef)[:3, :3]
    r_t = cam.r_cameraToF.T
    a = r_t @ m
    b = -r_t @ cam.p_cameraInF
    m_inv = np.linalg.inv(m)
    p_model = m_inv @ cam.p_cameraInF
    # Rotation part of the model frame (M / scale is orthonormal).
    r_cameraToModel = (m / georef.scale).T @ cam.r_cameraToF
    return a, b, CameraInFrame(p_model, r_cameraToModel)


def _q_json(r: np.ndarray) -> dict[str, float]:
    return quaternion_from_matrix(r)


def placement(
    pose: CameraPose,
    intrinsics: Intrinsics,
    models: list[tuple[str, Georeference]],
    distance_m: float = DEFAULT_QUAD_DISTANCE_M,
) -> dict:
    """The placement record stored with a photo and served to viewers (JSON-able).

    ``quad.corners_enu_m`` are relative to the camera (ENU at the camera), ``corners_wgs84`` absolute;
    each model entry gives the camera and the quad corners in that model's frame (model metres).
    """
    if pose.q_cameraToEnu is None:
        raise PlacementError("the photo has a position but no orientation")
    r = matrix_from_quaternion(pose.q_cameraToEnu)
    corners_cam = quad_corners_camera(intrinsics, distance_m)
    corners_enu = corners_cam @ r.T
    alt = pose.altitude_m if pose.altitude_m is not None else 0.0
    origin = (pose.latitude_deg, pose.longitude_deg, alt)
    corners_wgs84 = np.asarray(enu_to_geodetic(origin, corners_enu))
    out: dict = {
        "distance_m": distance_m,
        "camera": {"latitude_deg": pose.latitude_deg, "longitude_deg": pose.longitude_deg, "altitude_m": pose.altitude_m},
        "q_cameraToEnu": pose.q_cameraToEnu,
        "intrinsics": intrinsics.to_json(),
        "quad": {
            "corner_order": ["top-left", "top-right", "bottom-right", "bottom-left"],
            "corners_enu_m": corners_enu.tolist(),
            "corners_wgs84": corners_wgs84.tolist(),
        },
        "frustum": {
            # Apex at the camera; edges through the image corners (TL, TR, BR, BL), unit depth.
            "corner_rays_camera": image_corner_rays(intrinsics).tolist(),
            "corner_rays_enu": (image_corner_rays(intrinsics) @ r.T).tolist(),
        },
        "models": [],
    }
    for model_id, georef in models:
        a, b, cam_model = model_to_camera(pose, georef)
        a_inv = np.linalg.inv(a)
        corners_model = (corners_cam - b) @ a_inv.T
        out["models"].append(
            {
                "model_id": model_id,
                "p_cameraInModel_m": cam_model.p_cameraInF.tolist(),
                "q_cameraToModel": _q_json(cam_model.r_cameraToF),
                "quad_corners_model_m": corners_model.tolist(),
                # Frustum edges from the camera (apex p_cameraInModel_m), model units, unit depth.
                "frustum_corner_rays_model": (image_corner_rays(intrinsics) @ a_inv.T).tolist(),
            }
        )
    return out
