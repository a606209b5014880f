/**
 * Small rotation and vector helpers for the engine (gl-matrix style: plain numbers in, plain
 * numbers out, no classes). Quaternions are {x, y, z, w}, Hamilton convention, rotating vectors
 * actively: v' = q v q*.
 */
import type { Quat } from '../session/types.ts';

export const DEG = Math.PI / 180;

/** Quaternion product a * b (apply b first, then a). */
export function qMul(a: Quat, b: Quat): Quat {
  return {
    x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
    y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
    z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
    w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
  };
}

export function qConj(q: Quat): Quat {
  return { x: -q.x, y: -q.y, z: -q.z, w: q.w };
}

export function qNormalize(q: Quat): Quat {
  const n = Math.hypot(q.x, q.y, q.z, q.w);
  return { x: q.x / n, y: q.y / n, z: q.z / n, w: q.w / n };
}

/** Rotate vector v by unit quaternion q. */
export function qRotate(q: Quat, v: readonly number[], out: number[] = [0, 0, 0]): number[] {
  const vx = v[0]!, vy = v[1]!, vz = v[2]!;
  // t = 2 q_vec x v; v' = v + w t + q_vec x t
  const tx = 2 * (q.y * vz - q.z * vy);
  const ty = 2 * (q.z * vx - q.x * vz);
  const tz = 2 * (q.x * vy - q.y * vx);
  out[0] = vx + q.w * tx + (q.y * tz - q.z * ty);
  out[1] = vy + q.w * ty + (q.z * tx - q.x * tz);
  out[2] = vz + q.w * tz + (q.x * ty - q.y * tx);
  return out;
}

/** Rotation by `angle_rad` counter-clockwise about the z axis. */
export function qAboutZ(angle_rad: number): Quat {
  return { x: 0, y: 0, z: Math.sin(angle_rad / 2), w: Math.cos(angle_rad / 2) };
}

/** Rotation by `angle_rad` counter-clockwise about the y axis. */
export function qAboutY(angle_rad: number): Quat {
  return { x: 0, y: Math.sin(angle_rad / 2), z: 0, w: Math.cos(angle_rad / 2) };
}

/**
 * The fixed axis swap from XR (x right, y up, -z forward) to an ENU-aligned frame with yaw 0:
 * +90 degrees about x, so (x, y, z)_xr -> (x, -z, y): XR up becomes ENU up, XR forward (-z) North.
 */
export const Q_XR_TO_LEVEL: Quat = Object.freeze({ x: Math.SQRT1_2, y: 0, z: 0, w: Math.SQRT1_2 });

/** XR vector to the level (yaw-0 ENU-aligned) frame: (x, -z, y). */
export function xrToLevel(p: { x: number; y: number; z: number }, out: number[] = [0, 0, 0]): number[] {
  out[0] = p.x;
  out[1] = -p.z;
  out[2] = p.y;
  return out;
}

/** q_xrToEnu for a yaw (counter-clockwise about up, degrees) after the axis swap. */
export function qXrToEnu(yaw_xrToEnu_deg: number): Quat {
  return qMul(qAboutZ(yaw_xrToEnu_deg * DEG), Q_XR_TO_LEVEL);
}

/**
 * Yaw of a viewer orientation about the XR vertical (y), radians, counter-clockwise seen from above:
 * the angle of the viewer's forward (-z) projected on the horizontal plane, measured from XR -z.
 */
export function viewerYawInXr_rad(q_viewerToXr: Quat): number {
  const f = qRotate(q_viewerToXr, [0, 0, -1]);
  // Forward (-z) at yaw 0; counter-clockwise about +y turns -z towards -x.
  return Math.atan2(-f[0]!, -f[2]!);
}

/** Wrap an angle to (-pi, pi]. */
export function wrapPi(a_rad: number): number {
  let a = a_rad % (2 * Math.PI);
  if (a > Math.PI) a -= 2 * Math.PI;
  else if (a <= -Math.PI) a += 2 * Math.PI;
  return a;
}

/** Wrap degrees to (-180, 180]. */
export function wrap180(a_deg: number): number {
  return wrapPi(a_deg * DEG) / DEG;
}

/**
 * The 4x4 column-major matrix of x -> R x + t for R = the rotation of q (three.js Matrix4 element order).
 */
export function matrixFromQuatTranslation(q: Quat, t: readonly number[]): number[] {
  const { x, y, z, w } = q;
  const x2 = x + x, y2 = y + y, z2 = z + z;
  const xx = x * x2, xy = x * y2, xz = x * z2;
  const yy = y * y2, yz = y * z2, zz = z * z2;
  const wx = w * x2, wy = w * y2, wz = w * z2;
  return [
    1 - (yy + zz), xy + wz, xz - wy, 0,
    xy - wz, 1 - (xx + zz), yz + wx, 0,
    xz + wy, yz - wx, 1 - (xx + yy), 0,
    t[0]!, t[1]!, t[2]!, 1,
  ];
}

/** Unit quaternion of a rotation matrix given row-major (Shepperd's method, numerically stable for every rotation). */
export function qFromRotationMatrix(m: readonly number[]): Quat {
  const [m00, m01, m02, m10, m11, m12, m20, m21, m22] = m as [number, number, number, number, number, number, number, number, number];
  const tr = m00 + m11 + m22;
  let q: Quat;
  if (tr > 0) {
    const s = Math.sqrt(tr + 1) * 2;
    q = { w: 0.25 * s, x: (m21 - m12) / s, y: (m02 - m20) / s, z: (m10 - m01) / s };
  } else if (m00 > m11 && m00 > m22) {
    const s = Math.sqrt(1 + m00 - m11 - m22) * 2;
    q = { w: (m21 - m12) / s, x: 0.25 * s, y: (m01 + m10) / s, z: (m02 + m20) / s };
  } else if (m11 > m22) {
    const s = Math.sqrt(1 + m11 - m00 - m22) * 2;
    q = { w: (m02 - m20) / s, x: (m01 + m10) / s, y: 0.25 * s, z: (m12 + m21) / s };
  } else {
    const s = Math.sqrt(1 + m22 - m00 - m11) * 2;
    q = { w: (m10 - m01) / s, x: (m02 + m20) / s, y: (m12 + m21) / s, z: 0.25 * s };
  }
  return qNormalize(q);
}

/**
 * How far points spread across their main direction: the square root of the ratio of the smaller
 * to the larger principal variance of their horizontal (x, y) coordinates. 0 for points on a line,
 * 1 for a round cloud; 0 for fewer than two distinct points.
 */
export function crossSpread(xs: readonly number[], ys: readonly number[]): number {
  const n = Math.min(xs.length, ys.length);
  if (n < 2) return 0;
  let mx = 0, my = 0;
  for (let i = 0; i < n; i++) {
    mx += xs[i]!;
    my += ys[i]!;
  }
  mx /= n;
  my /= n;
  let sxx = 0, syy = 0, sxy = 0;
  for (let i = 0; i < n; i++) {
    const dx = xs[i]! - mx, dy = ys[i]! - my;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
  }
  const half = 0.5 * (sxx + syy), root = Math.hypot(0.5 * (sxx - syy), sxy);
  const major = half + root, minor = Math.max(0, half - root);
  return major > 0 ? Math.sqrt(minor / major) : 0;
}
