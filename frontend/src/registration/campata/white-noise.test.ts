/**
 * The white part of the fixes' error, learnt from their second differences: it finds white noise
 * under a correlated receiver error, a VIO drift and a yaw error, and finds next to none when the
 * error is only correlated.
 */
import { describe, expect, it } from 'vitest';
import { DEG } from '../math.ts';
import { gaussian, mulberry32 } from '../testing/walk.ts';
import { WhiteNoiseEstimate } from './white-noise.ts';

/**
 * 120 fixes a second along a walk with turns at 1.3 m/s: the fix is the true position plus a unit
 * Gauss-Markov error (60 s) of `correlated_m` per axis and white noise of `white_m` per axis; the
 * VIO position is the truth turned by the registration's yaw plus 1 % drift. The estimator is
 * given a yaw 0.3 degrees off.
 */
function estimate(seed: number, correlated_m: number, white_m: number): number {
  const rand = mulberry32(seed);
  const yaw = 2 * Math.PI * rand();
  const est = new WhiteNoiseEstimate();
  const z = [gaussian(rand), gaussian(rand)];
  const phi = Math.exp(-1 / 60);
  const p = [0, 0];
  let heading = 2 * Math.PI * rand();
  const drift = [0.007, -0.007];
  for (let k = 0; k < 120; k++) {
    if (k % 12 === 11) heading += (rand() < 0.5 ? 1 : -1) * 60 * DEG;
    p[0] = p[0]! + 1.3 * Math.cos(heading);
    p[1] = p[1]! + 1.3 * Math.sin(heading);
    for (let i = 0; i < 2; i++) z[i] = phi * z[i]! + Math.sqrt(1 - phi * phi) * gaussian(rand);
    const s = 1.3 * (k + 1);
    // VIO level position: the truth with drift, in the VIO frame (rotated by -yaw).
    const ex = p[0]! + drift[0]! * s, ey = p[1]! + drift[1]! * s;
    const c = Math.cos(-yaw), sn = Math.sin(-yaw);
    const gx = p[0]! + correlated_m * z[0]! + white_m * gaussian(rand);
    const gy = p[1]! + correlated_m * z[1]! + white_m * gaussian(rand);
    est.push(k, gx, gy, c * ex - sn * ey, sn * ex + c * ey, yaw + 0.3 * DEG, 0);
  }
  return est.variance;
}

describe('white noise of the fixes', () => {
  it('finds white noise under a correlated error, drift and a yaw error, to within a quarter of its variance', () => {
    for (const white of [0.005, 0.01, 0.02]) {
      const v: number[] = [];
      for (let seed = 1; seed <= 10; seed++) v.push(estimate(seed, 0.012, white));
      const mean = v.reduce((a, b) => a + b, 0) / v.length;
      expect(Math.sqrt(mean)).toBeGreaterThan(0.85 * white);
      expect(Math.sqrt(mean)).toBeLessThan(1.15 * white);
    }
  });

  it('finds next to none when the receiver error is only correlated', () => {
    for (let seed = 1; seed <= 10; seed++) expect(Math.sqrt(estimate(seed, 0.015, 0))).toBeLessThan(0.002);
  });

  it('is 0 until it has seen enough fixes, and does not difference fixes across a change of frame', () => {
    const est = new WhiteNoiseEstimate();
    // Three fixes per frame that the VIO follows exactly, each frame's VIO positions shifted by 5 m:
    // differenced across frames they would be metres of noise.
    for (let k = 0; k < 30; k++) {
      const frame = Math.floor(k / 3);
      est.push(k, k, 0, k - 5 * frame, 0, 0, frame);
    }
    expect(est.variance).toBeLessThan(0.001 ** 2);
    const fresh = new WhiteNoiseEstimate();
    for (let k = 0; k < 5; k++) fresh.push(k, 0.05 * (k % 2), 0, 0, 0, 0, 0);
    expect(fresh.variance).toBe(0);
  });
});
