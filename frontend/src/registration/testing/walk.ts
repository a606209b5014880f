/**
 * A small deterministic field-session generator for the engine's unit tests (the full simulator is
 * `campata sim`): a walk at 0.5 m/s around a rectangle with turns, XR poses whose frame has a known
 * yaw against North, RTK fixes with white plus slowly varying errors, latency, optional lies,
 * stops and one tracking reset. Same options, same session.
 */
import type { FixRecord, ResetRecord, XrRecord } from '../../session/types.ts';
import { EnuFrame } from '../../geo/wgs84.ts';
import { DEG, qAboutY } from '../math.ts';

export interface WalkOptions {
  seed: number;
  duration_s: number;
  xrHz: number;
  /** Counter-clockwise yaw of the XR frame against ENU (after the axis swap), degrees. */
  yaw_xrToEnu_deg: number;
  latency_s: number;
  hacc_m: number;
  /** Fixes per second. Default 1. */
  fixHz?: number;
  /** Fixes in [from, to) seconds are off by `offset_m` east (and `up_m` up) while reporting hacc_m. */
  lie?: { from_s: number; to_s: number; offset_m: number; up_m?: number };
  /** Stand still for the whole session. */
  standing?: boolean;
  /** A reference-space reset at this time: new origin 3 m away and 70 degrees of yaw. */
  reset_s?: number;
  /** Tracking lost for this long before the reset: the frames keep the orientation but hold the position (emulatedPosition). */
  resetLoss_s?: number;
  /** The reset record carries the runtime's transform (the new origin's pose in the old space). */
  resetTransform?: boolean;
  origin: { lat: number; lon: number; h: number };
}

export interface WalkSession {
  records: (XrRecord | FixRecord | ResetRecord)[];
  /** True viewer ENU position at time t (metres in the frame at `origin`). */
  truthEnu(t: number): [number, number, number];
  /** True viewer heading, radians counter-clockwise from East. */
  truthHeading_rad(t: number): number;
  frame: EnuFrame;
}

/** Deterministic uniform [0, 1) generator (mulberry32). */
export function mulberry32(seed: number): () => number {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

export function gaussian(rand: () => number): number {
  const u = Math.max(rand(), 1e-12);
  return Math.sqrt(-2 * Math.log(u)) * Math.cos(2 * Math.PI * rand());
}

/** Walk along a 20 m x 12 m rectangle (counter-clockwise from the south-west corner heading east). */
function pathAt(s_m: number): { e: number; n: number; heading_rad: number } {
  const legs: [number, number, number][] = [
    [20, 1, 0],
    [12, 0, 1],
    [20, -1, 0],
    [12, 0, -1],
  ];
  let s = s_m % 64;
  let e = 0, n = 0;
  for (const [len, de, dn] of legs) {
    if (s <= len) return { e: e + de * s, n: n + dn * s, heading_rad: Math.atan2(dn, de) };
    e += de * len;
    n += dn * len;
    s -= len;
  }
  return { e, n, heading_rad: 0 };
}

export function makeWalk(o: WalkOptions): WalkSession {
  const rand = mulberry32(o.seed);
  const frame = new EnuFrame(o.origin.lat, o.origin.lon, o.origin.h);
  const speed = o.standing ? 0 : 0.5;
  const truthEnu = (t: number): [number, number, number] => {
    const p = pathAt(Math.max(0, t - 2) * speed);
    return [p.e, p.n, 1.6];
  };
  // The viewer looks where it walks, turning over about a second at corners (no head turns faster).
  const truthHeading_rad = (t: number): number => {
    const behind = truthEnu(t - 0.6), ahead = truthEnu(t + 0.6);
    return Math.hypot(ahead[0] - behind[0], ahead[1] - behind[1]) > 1e-6 ? Math.atan2(ahead[1] - behind[1], ahead[0] - behind[0]) : 0;
  };
  const records: (XrRecord | FixRecord | ResetRecord)[] = [];
  // XR frame k: level = Rz(-yaw_k) (enu - T_k).
  let yaw = o.yaw_xrToEnu_deg * DEG;
  let T: [number, number, number] = [0, 0, 0];
  const dtXr = 1 / o.xrHz;
  const dtFix = 1 / (o.fixHz ?? 1);
  // The slowly varying error: the same first-order process whatever the rate (0.98 per second).
  const biasPhi = 0.98 ** dtFix, biasQ = 0.2 * Math.sqrt(dtFix);
  let fixIndex = 0;
  let nextFix = 1;
  let reset = o.reset_s;
  let biasE = 0, biasN = 0;
  const pending: FixRecord[] = [];
  let held: XrRecord['position'] | null = null;
  for (let t = 0; t <= o.duration_s + 1e-9; t += dtXr) {
    const tt = Math.round(t * 1e6) / 1e6;
    if (reset !== undefined && tt >= reset) {
      // New reference space: the frame's yaw and origin change.
      const here = truthEnu(tt);
      const newYaw = yaw + 70 * DEG;
      const newT: [number, number, number] = [here[0] - 3, here[1] + 1, 0];
      // The new origin in the old level frame, Rz(-yaw)(T' - T); XR (x, y, z) = level (x, z, -y).
      const c0 = Math.cos(-yaw), s0 = Math.sin(-yaw);
      const ox = c0 * (newT[0] - T[0]) - s0 * (newT[1] - T[1]), oy = s0 * (newT[0] - T[0]) + c0 * (newT[1] - T[1]);
      const transform = { position: { x: ox, y: newT[2] - T[2], z: -oy }, orientation: qAboutY(newYaw - yaw) };
      records.push(o.resetTransform ? { type: 'reset', t: tt, transform } : { type: 'reset', t: tt });
      yaw = newYaw;
      T = newT;
      reset = undefined;
    }
    // Fixes due by now (epoch + latency <= t).
    while (pending.length && pending[0]!.t <= tt) records.push(pending.shift()!);
    while (nextFix <= tt) {
      const epoch = nextFix;
      const g = truthEnu(epoch);
      biasE = biasPhi * biasE + biasQ * (o.hacc_m / Math.SQRT2) * gaussian(rand);
      biasN = biasPhi * biasN + biasQ * (o.hacc_m / Math.SQRT2) * gaussian(rand);
      let e = g[0] + biasE + 0.3 * (o.hacc_m / Math.SQRT2) * gaussian(rand);
      const n = g[1] + biasN + 0.3 * (o.hacc_m / Math.SQRT2) * gaussian(rand);
      const lying = o.lie !== undefined && epoch >= o.lie.from_s && epoch < o.lie.to_s;
      if (lying) e += o.lie!.offset_m;
      const geo = frame.toGeodetic(e, n, g[2] + 0.01 * gaussian(rand) + (lying ? o.lie!.up_m ?? 0 : 0));
      pending.push({
        type: 'fix', t: Math.round((epoch + o.latency_s) * 1e6) / 1e6, lat: geo.lat_deg, lon: geo.lon_deg,
        alt: geo.h_ellipsoid_m - 46, alt_ellipsoid: geo.h_ellipsoid_m, hacc: o.hacc_m, vacc: 1.7 * o.hacc_m, fix: 'fixed',
        gnss_time: new Date(Date.UTC(2026, 0, 1, 12, 0, 0) + epoch * 1000).toISOString(),
      });
      fixIndex++;
      nextFix = Math.round((1 + fixIndex * dtFix) * 1e6) / 1e6;
    }
    const p = truthEnu(tt);
    const c = Math.cos(-yaw), s = Math.sin(-yaw);
    const dx = p[0] - T[0], dy = p[1] - T[1];
    const lx = c * dx - s * dy, ly = s * dx + c * dy, lz = p[2] - T[2];
    const head = truthHeading_rad(tt);
    // Viewer forward = walking direction: ENU heading (ccw from east) -> level frame -> XR yaw about +y from -z.
    const levelHeading = head - yaw;
    const yawXr = levelHeading - Math.PI / 2;
    const position = { x: lx + 0.0004 * gaussian(rand), y: lz + 0.0004 * gaussian(rand), z: -ly + 0.0004 * gaussian(rand) };
    const lost = reset !== undefined && o.resetLoss_s !== undefined && tt >= reset - o.resetLoss_s;
    if (lost) held ??= position;
    records.push(lost ? { type: 'xr', t: tt, position: held!, orientation: qAboutY(yawXr), emulated_position: true } : { type: 'xr', t: tt, position, orientation: qAboutY(yawXr) });
  }
  return { records, truthEnu, truthHeading_rad, frame };
}
