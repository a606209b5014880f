/**
 * Both estimators on deterministic walks (testing/walk.ts): they register, hold the hologram where
 * the truth says, refuse bad samples with a reason, and never answer NaN.
 */
import { describe, expect, it } from 'vitest';
import { createEstimator, type EstimatorName, type RegistrationOutput } from './index.ts';
import { makeWalk, mulberry32, type WalkOptions, type WalkSession } from './testing/walk.ts';
import { qAboutY, qMul, qRotate } from './math.ts';
import type { FeedResult } from './types.ts';
import type { ResetRecord } from '../session/types.ts';
import { CampataRegistration } from './campata/manager.ts';

const NAPLES = { lat: 40.86919, lon: 14.25741, h: 148.5 };
const base: WalkOptions = { seed: 7, duration_s: 150, xrHz: 30, yaw_xrToEnu_deg: 37, latency_s: 0.18, hacc_m: 0.015, origin: NAPLES };

interface Run {
  outputs: RegistrationOutput[];
  firstRegistered_s: number | null;
  /** Error of a point 10 m ahead of the viewer, metres, for registered frames from `after_s` until `until_s`. */
  holo(after_s: number, until_s?: number): number[];
  fixRejections: Record<string, number>;
  resets: FeedResult[];
}

function run(session: WalkSession, name: EstimatorName, options: Record<string, number> = {}): Run {
  const est = createEstimator(name, options, 46);
  const outputs: RegistrationOutput[] = [];
  const fixRejections: Record<string, number> = {};
  const resets: FeedResult[] = [];
  for (const r of session.records) {
    if (r.type === 'xr') {
      est.feedXr(r);
      outputs.push(est.output());
    } else if (r.type === 'fix') {
      const res = est.feedFix(r);
      if (!res.accepted) fixRejections[res.reason!] = (fixRejections[res.reason!] ?? 0) + 1;
    } else resets.push(est.feedReset(r));
  }
  const first = outputs.find((o) => o.registered);
  return {
    outputs,
    firstRegistered_s: first ? first.t : null,
    fixRejections,
    resets,
    holo(after_s: number, until_s = Infinity) {
      const errs: number[] = [];
      for (const o of outputs) {
        if (!o.registered || !o.pose || o.t < after_s || o.t >= until_s) continue;
        const p = session.frame.fromGeodetic(o.pose.lat, o.pose.lon, o.pose.alt + 46);
        const f = qRotate(o.pose.q_viewerToEnu, [0, 0, -10]);
        const truth = session.truthEnu(o.t);
        // True forward: the generator's viewer heading, horizontal.
        const h = session.truthHeading_rad(o.t);
        const tx = truth[0] + 10 * Math.cos(h);
        const ty = truth[1] + 10 * Math.sin(h);
        errs.push(Math.hypot(p[0]! + f[0]! - tx, p[1]! + f[1]! - ty, p[2]! + f[2]! - truth[2]));
      }
      return errs;
    },
  };
}

function p95(v: number[]): number {
  const s = v.slice().sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(0.95 * s.length))]!;
}

function everyOutputFinite(outputs: RegistrationOutput[]): boolean {
  for (const o of outputs) {
    const nums = [o.t, o.sigma_pos_m ?? 0, o.sigma_heading_deg ?? 0, o.latency_s];
    if (o.pose) nums.push(o.pose.lat, o.pose.lon, o.pose.alt, o.pose.q_viewerToEnu.w);
    if (o.xrToEnu) nums.push(...o.xrToEnu.matrix_xrToEnu);
    if (nums.some((x) => !Number.isFinite(x))) return false;
  }
  return true;
}

describe('campata estimator', () => {
  const walk = makeWalk(base);
  const r = run(walk, 'campata');

  it('registers within 15 s of starting to walk', () => {
    // Walking starts at t = 2 s.
    expect(r.firstRegistered_s).not.toBeNull();
    expect(r.firstRegistered_s! - 2).toBeLessThan(15);
  });

  it('keeps a hologram 10 m ahead within 3 cm (p95) once settled', () => {
    // 1.5 cm hAcc (about 1 cm per axis): with the heading known to 0.1 degree (1.7 cm at 10 m), the
    // hologram error is dominated by the fixes' slowly varying bias. Measured on this walk: 2.44 cm;
    // bound 3 cm (0.56 cm margin). A 0.2 degree yaw bias makes it 5.6 cm.
    expect(p95(r.holo(40))).toBeLessThan(0.03);
  });

  it('never answers NaN, and before registration says why', () => {
    expect(everyOutputFinite(r.outputs)).toBe(true);
    const early = r.outputs[5]!;
    expect(early.registered).toBe(false);
    expect(early.pose).toBeNull();
    expect(early.reason.length).toBeGreaterThan(0);
    expect(early.indicator).toBe('red');
  });

  it('ends in rtk mode with a green indicator and honest heading sigma', () => {
    const last = r.outputs[r.outputs.length - 1]!;
    expect(last.mode).toBe('rtk');
    expect(last.indicator).toBe('green');
    // Measured: sigma 0.111 degree, true yaw error -0.077 degree (with the configured VIO model
    // alone, before the filter bank weighed VIO models up to 6 times noisier: sigma 0.079). The
    // sigma covers the error within 2 sigma (not over-confident) and stays under 0.12 degree (0.009
    // margin; three times too large is 0.24). Coverage over many frames and walks:
    // calibration.test.ts; across the simulator's VIO family: make bench-registration.
    const yawError_deg = last.xrToEnu!.yaw_xrToEnu_deg - base.yaw_xrToEnu_deg;
    expect(Math.abs(yawError_deg)).toBeLessThan(2 * last.sigma_heading_deg!);
    expect(last.sigma_heading_deg!).toBeLessThan(0.12);
  });

  it('rejects fixes that report 1.5 cm but are 1 m off, with the residual-outlier reason', () => {
    const lying = run(makeWalk({ ...base, lie: { from_s: 60, to_s: 75, offset_m: 1 } }), 'campata');
    expect(lying.fixRejections['residual-outlier']).toBeGreaterThanOrEqual(12);
    // Measured 2.49 cm, as on the clean walk (2.44): the lies leave no trace. Bound 3 cm.
    expect(p95(lying.holo(40))).toBeLessThan(0.03);
  });

  it('rejects fixes that are right in plan but 0.5 m off in height, and keeps the hologram height', () => {
    const lying = run(makeWalk({ ...base, lie: { from_s: 60, to_s: 75, offset_m: 0, up_m: 0.5 } }), 'campata');
    expect(lying.fixRejections['residual-outlier']).toBeGreaterThanOrEqual(14);
    // Measured 2.49 cm; bound 3 cm.
    expect(p95(lying.holo(40))).toBeLessThan(0.03);
  });

  it('follows a height offset that persists past a multipath episode (re-anchors on it)', () => {
    const walk = makeWalk({ ...base, lie: { from_s: 60, to_s: 1e9, offset_m: 0, up_m: 0.3 } });
    const rr = run(walk, 'campata');
    // Held back for the 30 s a multipath episode may last, then taken: the height follows the receiver.
    expect(rr.fixRejections['residual-outlier']).toBeGreaterThanOrEqual(25);
    expect(rr.fixRejections['residual-outlier']).toBeLessThanOrEqual(40);
    const last = rr.outputs[rr.outputs.length - 1]!;
    const up = walk.frame.fromGeodetic(last.pose!.lat, last.pose!.lon, last.pose!.alt + 46)[2]! - walk.truthEnu(last.t)[2];
    expect(up).toBeGreaterThan(0.25);
    expect(up).toBeLessThan(0.35);
  });

  it('drops a fix 11 m off before the first registration instead of registering on it', () => {
    const walk = makeWalk(base);
    const f = walk.records.find((r) => r.type === 'fix' && r.t > 6)!;
    if (f.type === 'fix') f.lat += 1e-4;
    const rr = run(walk, 'campata');
    const clean = run(makeWalk(base), 'campata');
    // Without the drop it registered on it and refused every later fix: 10 m of error for the whole walk.
    expect(rr.fixRejections['residual-outlier'] ?? 0).toBe(0);
    expect(p95(rr.holo(30))).toBeCloseTo(p95(clean.holo(30)), 3);
  });

  it('registers again when the fixes disagree with its yaw for longer than a multipath episode', () => {
    // The receiver drifts 10 cm/s north while reporting 1.5 cm for the first 15 s: the first
    // registration takes a rotated track, and no shift makes the later fixes fit it.
    const walk = makeWalk({ ...base, duration_s: 120 });
    for (const r of walk.records) if (r.type === 'fix' && r.t < 15) r.lat += (((0.1 * r.t) / 6371000) * 180) / Math.PI;
    const rr = run(walk, 'campata');
    expect(p95(rr.holo(15, 40))).toBeGreaterThan(1);
    expect(rr.fixRejections['residual-outlier']).toBeLessThanOrEqual(35);
    // Measured 2.51 cm once registered again; bound 3 cm.
    expect(p95(rr.holo(70))).toBeLessThan(0.03);
    expect(rr.outputs.filter((o) => o.t > 70).every((o) => o.registered && o.mode === 'rtk')).toBe(true);
  });

  it('follows a step of the receiver clock after three fixes, and is not moved by one late fix', () => {
    const clean = run(makeWalk(base), 'campata');
    for (const step_s of [1, -3600]) {
      const walk = makeWalk(base);
      for (const r of walk.records) {
        if (r.type === 'fix' && r.t > 60) r.gnss_time = new Date(Date.parse(r.gnss_time!) + step_s * 1000).toISOString();
      }
      const rr = run(walk, 'campata');
      // Before the three it takes to tell a step from a late fix, two are matched at the wrong epoch.
      expect(rr.fixRejections).toEqual({ stale: 2 });
      expect(p95(rr.holo(60))).toBeLessThan(p95(clean.holo(60)) + 0.002);
    }
    const late = makeWalk(base);
    const i = late.records.findIndex((r) => r.type === 'fix' && r.t > 60);
    const [fix] = late.records.splice(i, 1);
    late.records.splice(i + 24, 0, { ...fix!, t: fix!.t + 0.8 }); // arrives 0.8 s late, after 24 XR frames
    const rl = run(late, 'campata');
    expect(rl.fixRejections).toEqual({});
    expect(p95(rl.holo(60))).toBeCloseTo(p95(clean.holo(60)), 3);
  });

  it('estimates a 0.5 s latency it was not told about', () => {
    const walk5 = makeWalk({ ...base, latency_s: 0.5, duration_s: 120 });
    const est = new CampataRegistration();
    for (const rec of walk5.records) {
      if (rec.type === 'xr') est.feedXr(rec);
      else if (rec.type === 'fix') est.feedFix(rec);
    }
    expect(Math.abs(est.latency - 0.5)).toBeLessThan(0.08);
  });

  it('stays registered across a reference-space reset without losing the hologram', () => {
    const rr = run(makeWalk({ ...base, reset_s: 80 }), 'campata');
    const after = rr.outputs.filter((o) => o.t > 80);
    expect(after.every((o) => o.registered)).toBe(true);
    // Measured 2.53 cm (2.44 without the reset); bound 3 cm.
    expect(p95(rr.holo(40))).toBeLessThan(0.03);
  });

  it('bridges a reset after half a second of lost tracking: the hologram is where it was', () => {
    const rr = run(makeWalk({ ...base, reset_s: 80, resetLoss_s: 0.5 }), 'campata');
    expect(rr.outputs.filter((o) => o.t > 40).every((o) => o.registered)).toBe(true);
    // While the position is held the viewer walks on (25 cm): those frames are not scored.
    const before = rr.holo(70, 79.5), after = rr.holo(80, 90);
    const mean = (v: number[]) => v.reduce((a, b) => a + b, 0) / v.length;
    // Measured: p95 2.66 cm after the reset, mean moved by 0.45 cm; bounds 3.2 cm and 0.6 cm.
    expect(p95(after)).toBeLessThan(0.032);
    expect(Math.abs(mean(after) - mean(before))).toBeLessThan(0.006);
  });

  it('takes the runtime reset transform as exact: the estimate goes on as if there had been no reset', () => {
    const withReset = run(makeWalk({ ...base, reset_s: 80, resetTransform: true }), 'campata');
    const without = run(makeWalk(base), 'campata');
    const a = withReset.holo(79, 150), b = without.holo(79, 150);
    expect(a.length).toBe(b.length);
    // The two walks differ only in the frame their 0.4 mm XR noise is drawn in.
    const diff = a.map((e, i) => Math.abs(e - b[i]!)).sort((x, y) => x - y);
    expect(diff[diff.length >> 1]!).toBeLessThan(0.001);
    expect(Math.abs(a.reduce((s, e) => s + e, 0) - b.reduce((s, e) => s + e, 0)) / a.length).toBeLessThan(0.0005);
  });

  it('sets aside a reset transform that is not a rigid transform and bridges from the motion', () => {
    const breakers: ((tr: NonNullable<ResetRecord['transform']>) => void)[] = [
      (tr) => { tr.position = { x: Number.NaN, y: 0, z: 0 }; },
      (tr) => { tr.orientation = { x: 0, y: 0, z: 0, w: 0 }; },
    ];
    for (const breakIt of breakers) {
      const walk = makeWalk({ ...base, reset_s: 80, resetTransform: true });
      for (const r of walk.records) if (r.type === 'reset') breakIt(r.transform!);
      const rr = run(walk, 'campata');
      expect(rr.resets).toHaveLength(1);
      expect(rr.resets[0]!.accepted).toBe(true);
      expect(rr.resets[0]!.detail).toMatch(/ignored .*bridged from the viewer's motion/);
      expect(rr.outputs.filter((o) => o.t > 40).every((o) => o.registered && Number.isFinite(o.pose!.lat))).toBe(true);
      // Measured 2.57 cm for both; bound 3.1 cm.
      expect(p95(rr.holo(80, 150))).toBeLessThan(0.031);
    }
  });

  it('asks for a turn while a straight walk leaves the heading open, and is green after the corner', () => {
    // The walk's first leg runs 20 m east (2-42 s): lateral VIO drift and a heading error look alike.
    const r = run(makeWalk({ ...base, duration_s: 70 }), 'campata');
    const straight = r.outputs.filter((o) => o.registered && o.t < 40);
    expect(straight.length).toBeGreaterThan(100);
    for (const o of straight) {
      expect(o.indicator).toBe('yellow');
      expect(o.sigma_heading_deg!).toBeGreaterThan(0.3);
      expect(o.reason).toMatch(/turn once/);
    }
    const after = r.outputs.filter((o) => o.t > 50);
    for (const o of after) {
      expect(o.indicator).toBe('green');
      expect(o.sigma_heading_deg!).toBeLessThan(0.3);
    }
  });

  it('does not register while standing still: no baseline, no heading', () => {
    const still = run(makeWalk({ ...base, standing: true, duration_s: 60 }), 'campata');
    expect(still.firstRegistered_s).toBeNull();
    const last = still.outputs[still.outputs.length - 1]!;
    expect(last.mode).toBe('aligning');
    expect(last.reason).toMatch(/walk/);
  });

  it('turns to vio-only when fixes stop, with uncertainty growing with distance walked', () => {
    const w = makeWalk(base);
    const est = createEstimator('campata', {}, 46);
    let atLoss: RegistrationOutput | null = null;
    let end: RegistrationOutput | null = null;
    for (const rec of w.records) {
      if (rec.type === 'xr') {
        est.feedXr(rec);
        if (rec.t >= 100 && !atLoss) atLoss = est.output();
        end = est.output();
      } else if (rec.type === 'fix' && rec.t < 100) est.feedFix(rec);
    }
    expect(end!.mode).toBe('vio-only');
    expect(end!.registered).toBe(true);
    expect(end!.indicator).toBe('yellow');
    // 25 m walked without fixes at 0.8 %: the sigma grows by about 20 cm.
    expect(end!.sigma_pos_m!).toBeGreaterThan(atLoss!.sigma_pos_m! + 0.1);
  });

  it('comes back from a minute without fixes as good as if there had been none, with no jump', () => {
    const w = makeWalk({ ...base, duration_s: 240 });
    const replay = (outage: boolean) => {
      const est = createEstimator('campata', {}, 46);
      const outputs: RegistrationOutput[] = [];
      const reasons: string[] = [];
      for (const rec of w.records) {
        if (rec.type === 'xr') {
          est.feedXr(rec);
          outputs.push(est.output());
        } else if (rec.type === 'fix' && (!outage || rec.t < 100 || rec.t >= 160)) {
          const res = est.feedFix(rec);
          if (!res.accepted && rec.t >= 160) reasons.push(res.reason!);
        }
      }
      return { outputs, reasons };
    };
    const errAt = (o: RegistrationOutput): number => {
      const p = w.frame.fromGeodetic(o.pose!.lat, o.pose!.lon, o.pose!.alt + 46);
      const f = qRotate(o.pose!.q_viewerToEnu, [0, 0, -10]);
      const truth = w.truthEnu(o.t);
      const h = w.truthHeading_rad(o.t);
      return Math.hypot(p[0]! + f[0]! - truth[0] - 10 * Math.cos(h), p[1]! + f[1]! - truth[1] - 10 * Math.sin(h), p[2]! + f[2]! - truth[2]);
    };
    const during = (outputs: RegistrationOutput[], a: number, b: number) => outputs.filter((o) => o.t >= a && o.t < b);
    const cut = replay(true);
    const full = replay(false);
    expect(cut.outputs.filter((o) => o.t > 60).every((o) => o.registered)).toBe(true);
    const last = during(cut.outputs, 159, 160)[0]!;
    expect(last.mode).toBe('vio-only');
    expect(last.sigma_pos_m!).toBeGreaterThan(0.1);
    // The drift learnt before the outage predicts the track well enough to take the fixes back at once.
    expect(cut.reasons).not.toContain('residual-outlier');
    expect(during(cut.outputs, 170, 240).every((o) => o.mode === 'rtk')).toBe(true);
    // From 15 s after the fixes return, the hologram is where the uninterrupted session puts it.
    const back = p95(during(cut.outputs, 175, 240).map(errAt));
    const never = p95(during(full.outputs, 175, 240).map(errAt));
    expect(back).toBeLessThan(never + 0.01);
    // The correction is blended in: no frame moves a hologram 10 m ahead by more than 1 cm.
    const xr = w.records.filter((r) => r.type === 'xr');
    let jump = 0;
    for (let i = 1; i < cut.outputs.length; i++) {
      const m0 = cut.outputs[i - 1]!.xrToEnu?.matrix_xrToEnu, m1 = cut.outputs[i]!.xrToEnu?.matrix_xrToEnu;
      if (!m0 || !m1) continue;
      const x = (xr[i] as { position: { x: number; y: number; z: number } }).position;
      const q = [x.x, x.y, x.z - 10];
      const map = (m: number[]) => [0, 1, 2].map((r) => m[r]! * q[0]! + m[4 + r]! * q[1]! + m[8 + r]! * q[2]! + m[12 + r]!);
      const d0 = map(m0), d1 = map(m1);
      jump = Math.max(jump, Math.hypot(d1[0]! - d0[0]!, d1[1]! - d0[1]!, d1[2]! - d0[2]!));
    }
    expect(jump).toBeGreaterThan(0);
    expect(jump).toBeLessThan(0.01);
  });
});

describe('gates', () => {
  it('refuses NaN, out-of-order and inaccurate samples with their reason codes', () => {
    const est = createEstimator('campata');
    const q = { x: 0, y: 0, z: 0, w: 1 };
    expect(est.feedXr({ type: 'xr', t: 1, position: { x: Number.NaN, y: 0, z: 0 }, orientation: q }).reason).toBe('invalid');
    expect(est.feedXr({ type: 'xr', t: 1, position: { x: 0, y: 0, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 0 } }).reason).toBe('invalid');
    expect(est.feedXr({ type: 'xr', t: 2, position: { x: 0, y: 0, z: 0 }, orientation: q }).accepted).toBe(true);
    expect(est.feedXr({ type: 'xr', t: 1.5, position: { x: 0, y: 0, z: 0 }, orientation: q }).reason).toBe('out-of-order');
    const fix = { type: 'fix' as const, t: 2, lat: 40, lon: 14, alt: 10, hacc: 0.02, vacc: 0.03, fix: 'fixed' as const };
    expect(est.feedFix({ ...fix, lat: Number.NaN }).reason).toBe('invalid');
    expect(est.feedFix({ ...fix, hacc: 3.2, fix: 'single' }).reason).toBe('too-inaccurate');
    expect(est.feedFix({ ...fix, hacc: null }).reason).toBe('too-inaccurate');
    // One XR pose at t = 2 s: nothing 0.18 s earlier to match this fix to.
    expect(est.feedFix(fix).reason).toBe('stale');
    expect(est.feedFix({ ...fix, t: 1.9 }).reason).toBe('out-of-order');
    expect(est.feedFix({ ...fix, t: 20 }).reason).toBe('no-vio');
    const paper = createEstimator('paper');
    expect(paper.feedFix(fix).reason).toBe('no-vio');
    expect(est.output().registered).toBe(false);
    expect(est.output().pose).toBeNull();
  });

  for (const name of ['campata', 'paper'] as const) {
    it(`${name}: a corrupt timestamp costs only its own sample`, () => {
      const clean = run(makeWalk(base), name);
      const walk = makeWalk(base);
      for (const type of ['xr', 'fix'] as const) {
        const i = walk.records.findIndex((r) => r.type === type && r.t > 60);
        walk.records.splice(i, 0, { ...walk.records[i]!, t: 1e12 } as (typeof walk.records)[number]);
      }
      const bad = run(walk, name);
      const extra = Object.entries(bad.fixRejections).filter(([k, v]) => v !== (clean.fixRejections[k] ?? 0));
      expect(extra).toEqual([['no-vio', (clean.fixRejections['no-vio'] ?? 0) + 1]]);
      // A clock moved to 1e12 s would refuse every later pose and fix: the holograms would freeze.
      expect(p95(bad.holo(60))).toBeCloseTo(p95(clean.holo(60)), 3);
    });
  }

  it('refuses positions no XR space or fix can have', () => {
    const est = createEstimator('campata');
    const q = { x: 0, y: 0, z: 0, w: 1 };
    expect(est.feedXr({ type: 'xr', t: 1, position: { x: 1e300, y: 0, z: 0 }, orientation: q }).detail).toMatch(/from the origin/);
    expect(est.feedXr({ type: 'xr', t: 1, position: { x: 0, y: 1.5, z: 0 }, orientation: q }).accepted).toBe(true);
    const fix = { type: 'fix' as const, t: 1, lat: 40, lon: 14, alt: 1e6, hacc: 0.02, vacc: 0.03, fix: 'fixed' as const };
    expect(est.feedFix(fix).detail).toMatch(/not a height on Earth/);
    expect(est.feedFix({ ...fix, alt: 10, alt_ellipsoid: -5e4 }).detail).toMatch(/not a height on Earth/);
  });

  it('drops a one-frame glitch of the XR pose instead of bridging it as two resets', () => {
    const clean = run(makeWalk(base), 'campata');
    for (const glitch of [{ dx: 5, yaw: 0 }, { dx: 0, yaw: Math.PI / 2 }]) {
      const walk = makeWalk(base);
      const i = walk.records.findIndex((r) => r.type === 'xr' && r.t > 70);
      const r = walk.records[i]!;
      if (r.type !== 'xr') throw new Error('not an XR record');
      walk.records[i] = { ...r, position: { ...r.position, x: r.position.x + glitch.dx }, orientation: qMul(qAboutY(glitch.yaw), r.orientation) };
      const rr = run(walk, 'campata');
      expect(p95(rr.holo(60))).toBeCloseTo(p95(clean.holo(60)), 3);
    }
  });

  it('sets aside a reset transform that contradicts the viewer motion across a one-frame gap', () => {
    const clean = run(makeWalk({ ...base, reset_s: 80 }), 'campata');
    const walk = makeWalk({ ...base, reset_s: 80, resetTransform: true });
    for (const r of walk.records) if (r.type === 'reset') r.transform!.position.x += 1;
    const rr = run(walk, 'campata');
    // Bridged from the motion instead: the same as with no transform at all.
    expect(p95(rr.holo(80, 150))).toBeCloseTo(p95(clean.holo(80, 150)), 3);
  });

  it('keeps its accuracy through a storm of corrupt records (fuzzed, deterministic)', () => {
    for (let seed = 1; seed <= 4; seed++) {
      const rand = mulberry32(seed);
      const walk = makeWalk({ ...base, duration_s: 200 });
      const junk = [Number.NaN, Infinity, -Infinity, 1e300, -1e300, 0, -1, 1e-300];
      const pick = () => junk[Math.floor(rand() * junk.length)]!;
      const records: typeof walk.records = [];
      for (const r of walk.records) {
        records.push(r);
        if (r.t < 30 || r.t > 120 || rand() > 0.02) continue;
        const k = Math.floor(rand() * 6);
        if (r.type === 'xr') {
          const c = structuredClone(r);
          if (k === 0) c.position.x = pick();
          else if (k === 1) c.orientation.w = pick();
          else if (k === 2) c.t = pick();
          else if (k === 3) c.t = r.t - 5;
          else if (k === 4) c.position.z += 3 * pick();
          else {
            records.push({ type: 'reset', t: r.t, transform: { position: { x: pick(), y: 0, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } });
            continue;
          }
          records.push(c);
        } else if (r.type === 'fix') {
          const c = structuredClone(r);
          if (k === 0) c.lat = pick();
          else if (k === 1) c.hacc = pick();
          else if (k === 2) c.t = pick();
          else if (k === 3) c.alt = pick();
          else if (k === 4) c.gnss_time = 'not a time';
          else c.vacc = pick();
          records.push(c);
        }
      }
      const rr = run({ ...walk, records }, 'campata');
      expect(everyOutputFinite(rr.outputs)).toBe(true);
      // Measured 3.35-3.44 cm over the four seeds; bound 4 cm.
      expect(p95(rr.holo(150))).toBeLessThan(0.04);
      expect(rr.outputs[rr.outputs.length - 1]!.mode).toBe('rtk');
    }
  }, 30_000); // four 200 s walks through the nine-filter bank: 1.3 s at load 8, 6.4 s once at load 15 (past the default 5 s)

  it('takes XR poses again after a pause once five in a row carry on from the jump', () => {
    const est = createEstimator('campata');
    const q = { x: 0, y: 0, z: 0, w: 1 };
    const at = (t: number) => est.feedXr({ type: 'xr', t, position: { x: 0, y: 0, z: 0 }, orientation: q });
    expect(at(1).accepted).toBe(true);
    const after = [61, 61.02, 61.04, 61.06, 61.08, 61.1].map((t) => at(t));
    expect(after.slice(0, 4).map((r) => r.reason)).toEqual(['invalid', 'invalid', 'invalid', 'invalid']);
    expect(after.slice(4).every((r) => r.accepted)).toBe(true);
    expect(at(61.05).reason).toBe('out-of-order');
  });
});

describe('paper estimator', () => {
  const walk = makeWalk({ ...base, duration_s: 200 });
  const r = run(walk, 'paper');

  it('registers after its first 5 m azimuth segment', () => {
    // 5 m at 0.5 m/s from t = 2 s, plus the 1 Hz fix spacing.
    expect(r.firstRegistered_s).not.toBeNull();
    expect(r.firstRegistered_s!).toBeGreaterThan(10);
    expect(r.firstRegistered_s!).toBeLessThan(16);
  });

  it('places the hologram within 3.5 cm at 10 m (p95) on a clean walk', () => {
    // The paper claims 5 cm at 10 m. Measured on this walk: 2.87 cm; bound 3.5 cm (0.63 cm margin),
    // so a degraded baseline cannot make campata look better. A 0.2 degree yaw bias makes it 4.7-5.6 cm.
    expect(p95(r.holo(60))).toBeLessThan(0.035);
    expect(everyOutputFinite(r.outputs)).toBe(true);
  });

  it('restarts its alignment after a reset (the paper has no answer to one)', () => {
    const rr = run(makeWalk({ ...base, reset_s: 80 }), 'paper');
    const justAfter = rr.outputs.find((o) => o.t > 80.5)!;
    expect(justAfter.registered).toBe(false);
  });
});

describe('campata after input glitches: back within 1.5x its error before the glitch within 30 s', () => {
  // A 240 s walk; the glitch at 120 s; the error before it over [90, 120) s, after it over [150, 180) s
  // (30 s of good data later) and to the end.
  const walk = makeWalk({ ...base, duration_s: 240 });
  const T = 120;
  const recovered = (rr: Run): { before: number; after: number; late: number } => ({
    before: p95(rr.holo(T - 30, T)),
    after: p95(rr.holo(T + 30, T + 60)),
    late: p95(rr.holo(T + 60)),
  });
  const clean = recovered(run(walk, 'campata'));

  it.each([[120, 0.5], [90, 1], [50, 0.2]])('recovers from XR orientations that jump by %d degrees for %d s (a relocalising runtime)', (deg, dur) => {
    // Bridged as two resets (before the position alone told a reset), the first two stayed 0.40 m and
    // 0.68 m off over [150, 180) s while the fixes were held as lies.
    const records = walk.records.map((r) => {
      if (r.type !== 'xr' || r.t < T || r.t >= T + dur) return r;
      return { ...r, orientation: qMul(qAboutY((deg * Math.PI) / 180), r.orientation) };
    });
    const e = recovered(run({ ...walk, records }, 'campata'));
    expect(e.after).toBeLessThan(1.5 * Math.max(e.before, clean.after));
    expect(e.late).toBeLessThan(1.5 * Math.max(e.before, clean.late));
  });

  it('recovers from a step of the fix stream clock (GNSS time 20 s back from then on)', () => {
    const records = walk.records.map((r) => {
      if (r.type !== 'fix' || r.t < T || typeof r.gnss_time !== 'string') return r;
      return { ...r, gnss_time: new Date(Date.parse(r.gnss_time) - 20_000).toISOString() };
    });
    const e = recovered(run({ ...walk, records }, 'campata'));
    expect(e.after).toBeLessThan(1.5 * Math.max(e.before, clean.after));
    expect(e.late).toBeLessThan(1.5 * Math.max(e.before, clean.late));
  });

  it('recovers from a burst of ten fixes that report 1.5 cm while 1 m off', () => {
    const e = recovered(run(makeWalk({ ...base, duration_s: 240, lie: { from_s: T, to_s: T + 10, offset_m: 1 } }), 'campata'));
    expect(e.after).toBeLessThan(1.5 * Math.max(e.before, clean.after));
    expect(e.late).toBeLessThan(1.5 * Math.max(e.before, clean.late));
  });
});
