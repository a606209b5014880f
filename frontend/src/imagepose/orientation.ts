/**
 * Camera orientation for the pose-in-image-metadata format: the camera-to-ENU quaternion and the
 * heading/pitch/roll derived from it. Pure functions; mirrors backend/campata/images/orientation.py.
 *
 * Camera frame C = the WebXR viewer axes: x right, y up, -z along the optical axis.
 * ENU frame E: x East, y North, z Up at the camera. q_cameraToEnu rotates camera coordinates into ENU:
 * v_enu = R(q) v_camera (Hamilton quaternion, {x, y, z, w}).
 *
 * heading: azimuth of the optical axis, degrees clockwise from true North, [0, 360);
 * pitch: elevation of the optical axis above the horizon, degrees, [-90, 90];
 * roll: rotation about the optical axis, degrees, (-180, 180], positive when the camera turns
 * clockwise seen from behind (the horizon turns counter-clockwise in the image, as GPano states).
 *
 * With R0 = Rx(+90 deg) (level camera looking North):
 *   R = Rz(-heading) . Rx(pitch) . R0 . Rz(-roll),  M = R . R0^T = Rz(-heading) . Rx(pitch) . Ry(roll).
 * For a vertical optical axis (|pitch| = 90 deg) roll is 0 by convention and heading is the azimuth of
 * the image's top edge direction (nadir) or bottom edge direction (zenith).
 */

export interface Quaternion {
  x: number;
  y: number;
  z: number;
  w: number;
}

/** Row-major 3x3 matrix. */
export type Mat3 = [number, number, number, number, number, number, number, number, number];

export const GIMBAL_LOCK_COS = 1e-9;

const DEG = Math.PI / 180;

function mul(a: Mat3, b: Mat3): Mat3 {
  const out = new Array<number>(9).fill(0);
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      let s = 0;
      for (let k = 0; k < 3; k++) s += a[i * 3 + k]! * b[k * 3 + j]!;
      out[i * 3 + j] = s;
    }
  }
  return out as Mat3;
}

function rx(a: number): Mat3 {
  const c = Math.cos(a);
  const s = Math.sin(a);
  return [1, 0, 0, 0, c, -s, 0, s, c];
}

function rz(a: number): Mat3 {
  const c = Math.cos(a);
  const s = Math.sin(a);
  return [c, -s, 0, s, c, 0, 0, 0, 1];
}

function transpose(m: Mat3): Mat3 {
  return [m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]];
}

export const R0_CAMERA_TO_ENU: Mat3 = rx(Math.PI / 2);

export function matrixFromHpr(heading_deg: number, pitch_deg: number, roll_deg: number): Mat3 {
  return mul(mul(mul(rz(-heading_deg * DEG), rx(pitch_deg * DEG)), R0_CAMERA_TO_ENU), rz(-roll_deg * DEG));
}

export interface Hpr {
  heading_deg: number;
  pitch_deg: number;
  roll_deg: number;
}

export function hprFromMatrix(r_cameraToEnu: Mat3): Hpr {
  const m = mul(r_cameraToEnu, transpose(R0_CAMERA_TO_ENU));
  // M = Rz(a) Rx(b) Ry(c), a = -heading, b = pitch, c = roll:
  // M21 = sin b, M01 = -sin a cos b, M11 = cos a cos b, M20 = -cos b sin c, M22 = cos b cos c.
  const sinB = Math.max(-1, Math.min(1, m[7]));
  const pitch = Math.asin(sinB);
  const cosB = Math.hypot(m[1], m[4]);
  let a: number;
  let roll: number;
  if (cosB > GIMBAL_LOCK_COS) {
    a = Math.atan2(-m[1], m[4]);
    roll = Math.atan2(-m[6], m[8]);
  } else {
    a = Math.atan2(m[3], m[0]);
    roll = 0;
  }
  let heading = ((-a / DEG) % 360 + 360) % 360;
  if (heading >= 360) heading = 0;
  let roll_deg = roll / DEG;
  if (roll_deg <= -180) roll_deg += 360;
  return { heading_deg: heading, pitch_deg: pitch / DEG, roll_deg: roll_deg === 0 ? 0 : roll_deg };
}

export function normalizeQuaternion(q: Quaternion): Quaternion {
  const n = Math.hypot(q.x, q.y, q.z, q.w);
  if (!Number.isFinite(n) || n < 1e-6) throw new RangeError('quaternion must be finite and non-zero');
  return { x: q.x / n, y: q.y / n, z: q.z / n, w: q.w / n };
}

export function matrixFromQuaternion(q: Quaternion): Mat3 {
  const { x, y, z, w } = normalizeQuaternion(q);
  return [
    1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
    2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
    2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
  ];
}

/** Shepperd's method (J. Guidance 1(3), 1978), w >= 0. */
export function quaternionFromMatrix(m: Mat3): Quaternion {
  const [m00, m01, m02, m10, m11, m12, m20, m21, m22] = m;
  const tr = m00 + m11 + m22;
  let w: number, x: number, y: number, z: number;
  if (tr > 0) {
    const s = Math.sqrt(tr + 1) * 2;
    w = 0.25 * s; x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s;
  } else if (m00 > m11 && m00 > m22) {
    const s = Math.sqrt(1 + m00 - m11 - m22) * 2;
    w = (m21 - m12) / s; x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s;
  } else if (m11 > m22) {
    const s = Math.sqrt(1 + m11 - m00 - m22) * 2;
    w = (m02 - m20) / s; x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s;
  } else {
    const s = Math.sqrt(1 + m22 - m00 - m11) * 2;
    w = (m10 - m01) / s; x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s;
  }
  if (w < 0) { w = -w; x = -x; y = -y; z = -z; }
  return normalizeQuaternion({ x, y, z, w });
}

export function quaternionFromHpr(heading_deg: number, pitch_deg: number, roll_deg: number): Quaternion {
  return quaternionFromMatrix(matrixFromHpr(heading_deg, pitch_deg, roll_deg));
}

export function hprFromQuaternion(q: Quaternion): Hpr {
  return hprFromMatrix(matrixFromQuaternion(q));
}
