/**
 * The engine on real phone VIO traces (shared data: ARKit and ARCore pose logs from the
 * PyojinKim data loggers, see vio/arcore-arkit-vio-poses/PROVENANCE.md). They carry no GNSS, so
 * they go through the session writer and reader as XR records, first alone (the engine must wait,
 * with a reason, never NaN), then with fixes made from the trace itself at a site in Naples (the
 * engine must register on the real motion and follow it).
 */
import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { parseSession } from '../session/read.ts';
import { newMeta, SessionWriter } from '../session/write.ts';
import type { FixRecord, XrRecord } from '../session/types.ts';
import { EnuFrame } from '../geo/wgs84.ts';
import { createEstimator, ESTIMATORS, type RegistrationOutput } from './index.ts';
import { DEG, qFromRotationMatrix } from './math.ts';
import { gaussian } from './testing/walk.ts';

const SHARED = process.env.CAMPATA_SHARED_DATA ?? resolve(fileURLToPath(new URL('.', import.meta.url)), '../../../../shared/data');
const VIO = resolve(SHARED, 'vio/arcore-arkit-vio-poses');

/** ARKit: 'timestamp_ns r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz' (world Y up). */
function readArkit(path: string): XrRecord[] {
  const out: XrRecord[] = [];
  let t0 = Number.NaN;
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    if (!line.trim() || line.startsWith('#')) continue;
    const v = line.trim().split(/\s+/).map(Number);
    if (v.length !== 13 || v.some((x) => !Number.isFinite(x))) throw new Error(`bad ARKit line: ${line}`);
    if (Number.isNaN(t0)) t0 = v[0]!;
    const rot = [v[1]!, v[2]!, v[3]!, v[5]!, v[6]!, v[7]!, v[9]!, v[10]!, v[11]!];
    out.push({ type: 'xr', t: (v[0]! - t0) / 1e9 + 1, position: { x: v[4]!, y: v[8]!, z: v[12]! }, orientation: qFromRotationMatrix(rot) });
  }
  return out;
}

/** ARCore: 'timestamp_ns qx qy qz qw tx ty tz' (world Y up). */
function readArcore(path: string): XrRecord[] {
  const out: XrRecord[] = [];
  let t0 = Number.NaN;
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    if (!line.trim() || line.startsWith('#')) continue;
    const v = line.trim().split(/\s+/).map(Number);
    if (v.length !== 8 || v.some((x) => !Number.isFinite(x))) throw new Error(`bad ARCore line: ${line}`);
    if (Number.isNaN(t0)) t0 = v[0]!;
    out.push({ type: 'xr', t: (v[0]! - t0) / 1e9 + 1, position: { x: v[5]!, y: v[6]!, z: v[7]! }, orientation: { x: v[1]!, y: v[2]!, z: v[3]!, w: v[4]! } });
  }
  return out;
}

function finite(o: RegistrationOutput): boolean {
  const nums = [o.t, o.latency_s, o.sigma_pos_m ?? 0, o.sigma_heading_deg ?? 0];
  if (o.pose) nums.push(o.pose.lat, o.pose.lon, o.pose.alt, o.pose.q_viewerToEnu.x, o.pose.q_viewerToEnu.w);
  return nums.every(Number.isFinite);
}

const traces = [
  { name: 'ARKit walk', file: 'arkit/ARKit_camera_pose.txt', read: readArkit },
  { name: 'ARKit letters', file: 'arkit/ARKit_camera_pose_LARR_letters.txt', read: readArkit },
  { name: 'ARCore', file: 'arcore/ARCore_sensor_pose.txt', read: readArcore },
];

describe.skipIf(!existsSync(VIO))('real VIO traces', () => {
  it.each(traces)('$name goes through the session log and the engine waits for fixes without NaN', ({ file, read }) => {
    const xr = read(resolve(VIO, file));
    expect(xr.length).toBeGreaterThan(500);
    const w = new SessionWriter(newMeta('import', { device: { source: file } }));
    for (const r of xr) w.append(r);
    const parsed = parseSession(w.toString());
    expect(parsed.invalid).toEqual([]);
    for (const name of ESTIMATORS) {
      const est = createEstimator(name);
      for (const r of parsed.records) if (r.type === 'xr') expect(est.feedXr(r).accepted).toBe(true);
      const o = est.output();
      expect(finite(o)).toBe(true);
      expect(o.mode).toBe('uninitialized');
      expect(o.registered).toBe(false);
      expect(o.reason).toMatch(/waiting for RTK/);
    }
  });

  it('registers on the real ARKit walk with fixes made from it, and follows it', () => {
    const xr = readArkit(resolve(VIO, 'arkit/ARKit_camera_pose.txt'));
    // Place the trace at Naples with the XR frame's -z at bearing 30 degrees (yaw -30, ccw).
    const frame = new EnuFrame(40.86919, 14.25741, 148.5);
    const yaw = -30 * DEG;
    const toEnu = (p: { x: number; y: number; z: number }): number[] => {
      const lx = p.x, ly = -p.z;
      return [Math.cos(yaw) * lx - Math.sin(yaw) * ly, Math.sin(yaw) * lx + Math.cos(yaw) * ly, p.y];
    };
    let seed = 3;
    const rand = () => ((seed = (seed * 16807) % 2147483647) / 2147483647);
    const est = createEstimator('campata', {}, 46);
    const outputs: { o: RegistrationOutput; truth: number[] }[] = [];
    let nextFix = 2;
    for (let i = 0; i < xr.length; i++) {
      const r = xr[i]!;
      // Fixes at whole seconds of the trace, arriving 0.18 s later, 1.5 cm hAcc.
      while (nextFix + 0.18 <= r.t) {
        const j = xr.findIndex((q) => q.t >= nextFix);
        const p = toEnu(xr[Math.max(0, j)]!.position);
        const g = frame.toGeodetic(p[0]! + 0.01 * gaussian(rand), p[1]! + 0.01 * gaussian(rand), p[2]! + 0.02 * gaussian(rand));
        const fix: FixRecord = { type: 'fix', t: nextFix + 0.18, lat: g.lat_deg, lon: g.lon_deg, alt: g.h_ellipsoid_m - 46, alt_ellipsoid: g.h_ellipsoid_m, hacc: 0.015, vacc: 0.025, fix: 'fixed' };
        est.feedFix(fix);
        nextFix += 1;
      }
      est.feedXr(r);
      outputs.push({ o: est.output(), truth: toEnu(r.position) });
    }
    expect(outputs.every(({ o }) => finite(o))).toBe(true);
    const registered = outputs.filter(({ o }) => o.registered && o.pose);
    expect(registered.length).toBeGreaterThan(outputs.length / 3);
    const errs = registered.map(({ o, truth }) => {
      const p = frame.fromGeodetic(o.pose!.lat, o.pose!.lon, o.pose!.alt + 46);
      return Math.hypot(p[0]! - truth[0]!, p[1]! - truth[1]!);
    });
    errs.sort((a, b) => a - b);
    // 1 cm per-axis white noise and a 3 m wide walk: the horizontal position follows within 5 cm.
    expect(errs[Math.floor(0.95 * errs.length)]!).toBeLessThan(0.05);
  });
});
