/**
 * Helpers for the AR page's capture: the camera intrinsics of a WebXR view and the camera-to-ENU
 * orientation from the viewer pose and the registration's XR-to-ENU rotation. Pure functions.
 *
 * WebXR gives each view a column-major projection matrix P (WebGL clip space) and the viewer's
 * orientation q_viewerInXr (viewer axes = the camera frame of the pose format: x right, y up,
 * -z forward). With q_xrToEnu from the registration engine, q_cameraToEnu = q_xrToEnu * q_viewerInXr.
 */
import type { Quaternion } from './orientation.ts';

export interface PinholeIntrinsics {
  widthPx: number;
  heightPx: number;
  fxPx: number;
  fyPx: number;
  cxPx: number;
  cyPx: number;
}

/**
 * Pinhole intrinsics (u right, v down, pixels) of a perspective projection matrix for an image of
 * width x height. With a point at depth d in front of the camera (z = -d):
 *   x_ndc = P[0] x / d - P[8],  y_ndc = P[5] y / d - P[9],
 *   u = (x_ndc + 1) W / 2,  v = (1 - y_ndc) H / 2
 * so fx = P[0] W / 2, cx = (1 - P[8]) W / 2, fy = P[5] H / 2, cy = (1 + P[9]) H / 2.
 */
export function intrinsicsFromProjection(projection: ArrayLike<number>, widthPx: number, heightPx: number): PinholeIntrinsics {
  const p0 = projection[0]!;
  const p5 = projection[5]!;
  const p8 = projection[8]!;
  const p9 = projection[9]!;
  if (!(p0 > 0 && p5 > 0) || projection[11] !== -1) {
    throw new RangeError('not a perspective projection matrix (WebGL convention, column-major)');
  }
  return {
    widthPx,
    heightPx,
    fxPx: (p0 * widthPx) / 2,
    fyPx: (p5 * heightPx) / 2,
    cxPx: ((1 - p8) * widthPx) / 2,
    cyPx: ((1 + p9) * heightPx) / 2,
  };
}

/** Hamilton product a * b (apply b, then a). */
export function multiplyQuaternions(a: Quaternion, b: Quaternion): Quaternion {
  return {
    x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
    y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
    z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
  };
}

/** q_cameraToEnu of a capture: the viewer's orientation in XR carried into ENU. */
export function cameraToEnu(q_xrToEnu: Quaternion, q_viewerInXr: Quaternion): Quaternion {
  return multiplyQuaternions(q_xrToEnu, q_viewerInXr);
}
