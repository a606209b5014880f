/**
 * The campata estimator's parts: the yaw prior of the drift-aware alignment (the Gaussian
 * combination of the window's yaw and the carried one) and the accuracy a float fix is given.
 */
import { describe, expect, it } from 'vitest';
import { allocDriftInput, solveAlignment, solveAlignmentDrift, type DriftInput } from './align.ts';
import { CampataRegistration } from './manager.ts';
import { makeWalk } from '../testing/walk.ts';

/** Noise-free points on an L-shaped walk, rotated by yaw_rad and shifted: g = R a + t. */
function lWalk(yaw_rad: number): DriftInput {
  const inp = allocDriftInput(64);
  const c = Math.cos(yaw_rad), s = Math.sin(yaw_rad);
  let n = 0;
  for (let i = 0; i < 30; i++) {
    const ax = i < 15 ? i : 14, ay = i < 15 ? 0 : i - 14;
    inp.ax[n] = ax;
    inp.ay[n] = ay;
    inp.az[n] = 0.1 * i;
    inp.gx[n] = c * ax - s * ay + 3;
    inp.gy[n] = s * ax + c * ay - 2;
    inp.gz[n] = 0.1 * i + 1.5;
    inp.wh[n] = 1 / 0.02 ** 2;
    inp.wv[n] = 1 / 0.03 ** 2;
    inp.ds[n] = i - 29;
    inp.dsOld[n] = 0;
    n++;
  }
  inp.n = n;
  return inp;
}

describe('drift-aware alignment with a yaw prior', () => {
  it('recovers the exact rotation of noise-free points without a prior', () => {
    const inp = lWalk(0.2);
    const sol = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003)!;
    expect(sol.yaw_rad).toBeCloseTo(0.2, 9);
    expect(sol.tx).toBeCloseTo(3, 6);
    expect(sol.ty).toBeCloseTo(-2, 6);
  });

  it('lands halfway between the data and a prior that carries as much yaw information as the data', () => {
    const inp = lWalk(0.2);
    const free = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003)!;
    const varData = free.cov[0]!;
    expect(varData).toBeGreaterThan(0);
    // Two Gaussians of equal variance: the posterior mean is their average, its variance half.
    const sol = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003, true, { yaw_rad: 0.2 + 0.002, var_rad2: varData })!;
    expect(sol.yaw_rad).toBeCloseTo(0.201, 6);
    expect(sol.cov[0]! / varData).toBeCloseTo(0.5, 3);
  });

  it('follows a prior far tighter than the data', () => {
    const inp = lWalk(-1.1);
    const sol = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003, false, { yaw_rad: -1.1 + 0.001, var_rad2: 1e-14 })!;
    expect(sol.yaw_rad).toBeCloseTo(-1.099, 6);
  });

  it('takes the shorter way round when the prior is across the ±180° seam', () => {
    const inp = lWalk(Math.PI - 0.001);
    const free = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003)!;
    const sol = solveAlignmentDrift(inp, solveAlignment(inp)!, 0.008, 0.003, false, { yaw_rad: -Math.PI + 0.001, var_rad2: free.cov[0]! })!;
    // Halfway between π − 0.001 and −π + 0.001 the short way is π (not 0).
    expect(Math.abs(Math.cos(sol.yaw_rad) + 1)).toBeLessThan(1e-8);
  });
});

describe('float fixes', () => {
  const walk = makeWalk({ seed: 3, duration_s: 40, xrHz: 30, yaw_xrToEnu_deg: 20, latency_s: 0.18, hacc_m: 0.015, origin: { lat: 40.86919, lon: 14.25741, h: 148.5 } });

  function feedUntilFix(est: CampataRegistration, k: number) {
    let fixes = 0;
    for (const r of walk.records) {
      if (r.type === 'xr') est.feedXr(r);
      else if (r.type === 'fix') {
        if (fixes === k) return r;
        est.feedFix(r);
        fixes++;
      }
    }
    throw new Error('walk too short');
  }

  it('a float fix reporting 5 cm counts as 15 cm and is refused as too inaccurate', () => {
    const est = new CampataRegistration();
    const fix = feedUntilFix(est, 10);
    const res = est.feedFix({ ...fix, fix: 'float', hacc: 0.05, vacc: 0.08 });
    expect(res.accepted).toBe(false);
    expect(res.reason).toBe('too-inaccurate');
  });

  it('the same fix reported as RTK fixed is taken at its word', () => {
    const est = new CampataRegistration();
    const fix = feedUntilFix(est, 10);
    expect(est.feedFix({ ...fix, fix: 'fixed', hacc: 0.05, vacc: 0.08 }).accepted).toBe(true);
  });
});
