"""Camera orientation in the pose-in-image-metadata format: the camera frame, the camera-to-ENU
quaternion, and heading/pitch/roll derived from it.

Pure functions, no I/O; the TypeScript writer (``frontend/src/imagepose/orientation.ts``) implements
the same convention and the shared vectors in ``tests/vectors/image-pose/`` keep both identical.

Frames
------
- **Camera frame C** (the WebXR viewer axes): x to the right of the image, y to its top, -z along the
  optical axis (the camera looks down -z). Right-handed.
- **ENU frame E**: x East, y North, z Up at the camera position.
- ``q_cameraToEnu`` is the Hamilton unit quaternion of the active rotation taking a vector's camera
  coordinates to its ENU coordinates: ``v_enu = R(q_cameraToEnu) @ v_camera``.

Heading, pitch, roll (as GPano PoseHeadingDegrees/PosePitchDegrees/PoseRollDegrees, DJI gimbal
yaw/pitch/roll, EXIF GPSImgDirection):
- heading: azimuth of the optical axis, degrees clockwise from true North, in [0, 360);
- pitch: elevation of the optical axis above the horizontal plane, degrees in [-90, 90] (up positive);
- roll: rotation of the camera about its optical axis, degrees in (-180, 180], positive when the camera
  turns clockwise as seen from behind it (so the horizon turns counter-clockwise in the image, as the
  GPano specification states for PoseRollDegrees).

With R0 the level, North-looking camera (a +90 deg rotation about East: x_C -> East, y_C -> Up,
-z_C -> North), the composition is

    R(q_cameraToEnu) = Rz(-heading) . Rx(pitch) . R0 . Rz(-roll)

(rotations about the ENU Up axis, the ENU East axis and the camera z axis). Because
``R0 . Rz(-roll) . R0^T = Ry(roll)``, ``M = R . R0^T = Rz(-heading) . Rx(pitch) . Ry(roll)`` is a
z-x-y Euler sequence, and the angles come out of M in closed form (:func:`hpr_from_matrix`). When the
optical axis is vertical (|pitch| = 90 deg, a nadir drone photo) heading and roll are not separable:
roll is then 0 by convention and heading is the azimuth of the image's top edge direction for a
nadir view (pitch -90) and of its bottom edge direction for a zenith view (pitch +90).

>>> q = quaternion_from_hpr(0.0, 0.0, 0.0)
>>> [round(c, 12) for c in (q["x"], q["y"], q["z"], q["w"])]
[0.707106781187, 0.0, 0.0, 0.707106781187]
>>> h, p, r = hpr_from_quaternion(quaternion_from_hpr(212.5, -30.0, 4.0))
>>> round(h, 9), round(p, 9), round(r, 9)
(212.5, -30.0, 4.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

GIMBAL_LOCK_COS = 1e-9
"""Below this cos(pitch) the optical axis counts as vertical (see the module docstring)."""


class OrientationError(ValueError):
    """A quaternion that is not finite or has (almost) zero norm, or a non-finite angle."""


Quaternion = dict[str, float]
"""``{"x", "y", "z", "w"}`` (DESIGN.md), Hamilton convention, scalar ``w``."""


def _rx(a_rad: float) -> np.ndarray:
    c, s = math.cos(a_rad), math.sin(a_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a_rad: float) -> np.ndarray:
    c, s = math.cos(a_rad), math.sin(a_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


R0_CAMERA_TO_ENU = _rx(math.pi / 2.0)
"""The level camera looking North: x_C -> East, y_C -> Up, z_C -> South."""


def matrix_from_hpr(heading_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """R_cameraToEnu = Rz(-heading) . Rx(pitch) . R0 . Rz(-roll) (module docstring)."""
    for v in (heading_deg, pitch_deg, roll_deg):
        if not math.isfinite(v):
            raise OrientationError("heading, pitch and roll must be finite numbers")
    return (
        _rz(-math.radians(heading_deg))
        @ _rx(math.radians(pitch_deg))
        @ R0_CAMERA_TO_ENU
        @ _rz(-math.radians(roll_deg))
    )


def hpr_from_matrix(r_cameraToEnu: np.ndarray) -> tuple[float, float, float]:
    """(heading_deg in [0, 360), pitch_deg in [-90, 90], roll_deg in (-180, 180]) of a rotation matrix."""
    m = np.asarray(r_cameraToEnu, dtype=float) @ R0_CAMERA_TO_ENU.T
    # M = Rz(a) Rx(b) Ry(c) with a = -heading, b = pitch, c = roll:
    # M[2,1] = sin b; M[0,1] = -sin a cos b; M[1,1] = cos a cos b; M[2,0] = -cos b sin c; M[2,2] = cos b cos c.
    sin_b = max(-1.0, min(1.0, float(m[2, 1])))
    pitch = math.asin(sin_b)
    cos_b = math.hypot(float(m[0, 1]), float(m[1, 1]))
    if cos_b > GIMBAL_LOCK_COS:
        a = math.atan2(-float(m[0, 1]), float(m[1, 1]))
        roll = math.atan2(-float(m[2, 0]), float(m[2, 2]))
    else:
        # Vertical optical axis: M = Rz(a) Rx(+-90) with roll 0, so M[0,0] = cos a, M[1,0] = sin a.
        a = math.atan2(float(m[1, 0]), float(m[0, 0]))
        roll = 0.0
    heading = (-math.degrees(a)) % 360.0
    if heading >= 360.0:
        heading = 0.0
    roll_deg = math.degrees(roll)
    if roll_deg <= -180.0:
        roll_deg += 360.0
    return heading, math.degrees(pitch), roll_deg


def quaternion_from_matrix(r: np.ndarray) -> Quaternion:
    """Unit quaternion of a rotation matrix (Shepperd's method, J. Guidance 1(3), 1978), with w >= 0."""
    m = np.asarray(r, dtype=float).tolist()
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        w, x, y, z = 0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2.0
        w, x, y, z = (m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2.0
        w, x, y, z = (m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2.0
        w, x, y, z = (m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return {"x": float(x / n), "y": float(y / n), "z": float(z / n), "w": float(w / n)}


def normalize_quaternion(q: Mapping[str, float]) -> Quaternion:
    """The unit quaternion of ``q``; raises OrientationError for non-finite or near-zero input."""
    try:
        x, y, z, w = (float(q[k]) for k in ("x", "y", "z", "w"))
    except (KeyError, TypeError, ValueError) as exc:
        raise OrientationError("a quaternion needs numeric x, y, z and w") from exc
    if not all(math.isfinite(v) for v in (x, y, z, w)):
        raise OrientationError("quaternion components must be finite numbers")
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-6:
        raise OrientationError("quaternion has zero norm")
    return {"x": x / n, "y": y / n, "z": z / n, "w": w / n}


def matrix_from_quaternion(q: Mapping[str, float]) -> np.ndarray:
    """Rotation matrix of a quaternion (normalised first)."""
    u = normalize_quaternion(q)
    x, y, z, w = u["x"], u["y"], u["z"], u["w"]
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_hpr(heading_deg: float, pitch_deg: float, roll_deg: float) -> Quaternion:
    return quaternion_from_matrix(matrix_from_hpr(heading_deg, pitch_deg, roll_deg))


def hpr_from_quaternion(q: Mapping[str, float]) -> tuple[float, float, float]:
    return hpr_from_matrix(matrix_from_quaternion(q))


def optical_axis_enu(r_cameraToEnu: np.ndarray) -> np.ndarray:
    """Unit vector of the optical axis (-z_C) in ENU."""
    return -np.asarray(r_cameraToEnu)[:, 2]


def quaternion_angle_deg(a: Mapping[str, float], b: Mapping[str, float]) -> float:
    """Angle of the rotation between two orientations, degrees in [0, 180]."""
    qa, qb = normalize_quaternion(a), normalize_quaternion(b)
    dot = abs(sum(qa[k] * qb[k] for k in ("x", "y", "z", "w")))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))
