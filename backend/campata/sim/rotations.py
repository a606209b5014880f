"""Rotation helpers for the simulator and the benchmark: 3x3 matrices (stacked as (N, 3, 3)) and
unit quaternions ``(x, y, z, w)`` (Hamilton convention, as WebXR's ``DOMPointReadOnly`` orientation
and three.js), vectorised over N.

>>> import numpy as np
>>> q = quat_from_matrix(rot_z(np.array([90.0])))
>>> np.round(q, 6).tolist()
[[0.0, 0.0, 0.707107, 0.707107]]
>>> np.allclose(matrix_from_quat(q), rot_z(np.array([90.0])))
True
"""

from __future__ import annotations

import numpy as np


def rot_x(angle_deg: np.ndarray) -> np.ndarray:
    """Right-handed rotations by ``angle_deg`` about +x, shape (N, 3, 3)."""
    a = np.radians(np.asarray(angle_deg, dtype=float))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(angle_deg: np.ndarray) -> np.ndarray:
    """Right-handed rotations by ``angle_deg`` about +y, shape (N, 3, 3)."""
    a = np.radians(np.asarray(angle_deg, dtype=float))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(angle_deg: np.ndarray) -> np.ndarray:
    """Right-handed rotations by ``angle_deg`` about +z, shape (N, 3, 3)."""
    a = np.radians(np.asarray(angle_deg, dtype=float))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def small_rotation(rotvec_rad: np.ndarray) -> np.ndarray:
    """Rotations from rotation vectors (axis * angle, radians), shape (N, 3) -> (N, 3, 3) (Rodrigues)."""
    v = np.atleast_2d(np.asarray(rotvec_rad, dtype=float))
    theta = np.linalg.norm(v, axis=1)
    k = np.zeros_like(v)
    nz = theta > 0
    k[nz] = v[nz] / theta[nz, None]
    kx = np.zeros((len(v), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2] = -k[:, 2], k[:, 1]
    kx[:, 1, 0], kx[:, 1, 2] = k[:, 2], -k[:, 0]
    kx[:, 2, 0], kx[:, 2, 1] = -k[:, 1], k[:, 0]
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) with w >= 0 from rotation matrices (N, 3, 3).

    Shepperd's method (J. Guidance and Control 1(3), 1978): branch on the largest diagonal term.
    """
    m = np.asarray(m, dtype=float).reshape(-1, 3, 3)
    n = len(m)
    q = np.empty((n, 4))
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cases = np.argmax(np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], 1), axis=1)
    for case in range(4):
        i = cases == case
        if not np.any(i):
            continue
        r = m[i]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[i])
            q[i] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                             (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s], 1)
        elif case == 1:
            s = 2.0 * np.sqrt(1.0 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2])
            q[i] = np.stack([0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                             (r[:, 2, 1] - r[:, 1, 2]) / s], 1)
        elif case == 2:
            s = 2.0 * np.sqrt(1.0 + r[:, 1, 1] - r[:, 0, 0] - r[:, 2, 2])
            q[i] = np.stack([(r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s, (r[:, 1, 2] + r[:, 2, 1]) / s,
                             (r[:, 0, 2] - r[:, 2, 0]) / s], 1)
        else:
            s = 2.0 * np.sqrt(1.0 + r[:, 2, 2] - r[:, 0, 0] - r[:, 1, 1])
            q[i] = np.stack([(r[:, 0, 2] + r[:, 2, 0]) / s, (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s,
                             (r[:, 1, 0] - r[:, 0, 1]) / s], 1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) from quaternions (x, y, z, w) (normalised first)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def rotation_angle_deg(m: np.ndarray) -> np.ndarray:
    """Angle of each rotation (N, 3, 3), degrees in [0, 180]."""
    tr = np.trace(np.asarray(m), axis1=-2, axis2=-1)
    return np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))
