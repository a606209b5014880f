/**
 * The filter bank on synthetic walks whose VIO drift wanders as the configured model says, or far
 * faster: the fixes' evidence moves the weight to the model that fits, and the bank's reported
 * covariance stays honest where a single filter holding the configured figures is over-confident.
 */
import { describe, expect, it } from 'vitest';
import { DEG } from '../math.ts';
import { gaussian, mulberry32 } from '../testing/walk.ts';
import { FilterBank, bankGrid, type BankModel } from './bank.ts';
import { I_P, type FilterNoise } from './filter.ts';

const CONFIGURED: FilterNoise = {
  yawPerSqrtS_rad: 0, yawPerSqrtM_rad: 0.02 * DEG, driftRateVarPerM: 0.008 ** 2 / (2 * 500),
  driftVerticalSd: 0.002, driftVerticalLength_m: 200, gnssCorrelation_s: 60, stepVarPerM: 1e-8, stepVarPerS: 0,
};
/** The drift ladder 1, 2.5, 6.25 with the configured yaw random walk (and the grid's prior). */
const GRID = bankGrid(1, 2.5);
const SINGLE = { models: [{ yaw: 1, drift: 1 }], prior: [1] };

/**
 * A 300 s walk at 0.5 m/s with turns, one fix a second; the VIO's drift rate wanders with
 * `wanderVarPerM` per axis and metre; fixes carry a unit Gauss-Markov error (60 s) of `sigH`.
 * Returns the bank's normalised horizontal position errors at every fix after the first minute
 * and its final model probabilities.
 */
function walk(seed: number, wanderVarPerM: number, bankModels: { models: BankModel[]; prior: number[] }): { z2: number[]; mu: number[] } {
  const rand = mulberry32(seed);
  const yaw = rand() * 2 * Math.PI;
  const c = Math.cos(-yaw), s = Math.sin(-yaw);
  const bank = new FilterBank(CONFIGURED, bankModels.models, bankModels.prior);
  const drift = [0.005 * gaussian(rand), 0.005 * gaussian(rand), 0];
  const p = [0, 0, 0], a = [0, 0, 0], z = [gaussian(rand), gaussian(rand), gaussian(rand)];
  const sigH = 0.012, sigV = 0.02, phi = Math.exp(-1 / 60);
  let heading = rand() * 2 * Math.PI, legLeft = 8 + 8 * rand(), walked = 0;
  const z2: number[] = [];
  for (let k = 0; k < 300; k++) {
    if (k) {
      const step = 0.5;
      for (let i = 0; i < 2; i++) drift[i] = drift[i]! + Math.sqrt(wanderVarPerM * step) * gaussian(rand);
      const dp = [step * Math.cos(heading), step * Math.sin(heading), 0];
      const ex = dp[0]! + drift[0]! * step, ey = dp[1]! + drift[1]! * step;
      a[0] = a[0]! + c * ex - s * ey;
      a[1] = a[1]! + s * ex + c * ey;
      for (let i = 0; i < 3; i++) p[i] = p[i]! + dp[i]!;
      walked += step;
      legLeft -= step;
      if (legLeft <= 0) {
        heading += (rand() < 0.5 ? 1 : -1) * (40 + 70 * rand()) * DEG;
        legLeft = 8 + 8 * rand();
      }
      for (let i = 0; i < 3; i++) z[i] = phi * z[i]! + Math.sqrt(1 - phi * phi) * gaussian(rand);
    }
    const g = [p[0]! + sigH * z[0]!, p[1]! + sigH * z[1]!, p[2]! + sigV * z[2]!];
    const epoch = { a: [...a], s: walked, t: k };
    const m = { g, sigH, sigV, correlated: true, whiteVar: 1e-6 };
    if (k === 0) bank.init(yaw + 2 * DEG * gaussian(rand), (2 * DEG) ** 2, g, 1, 0.008 ** 2 / 2, epoch);
    bank.predict(epoch, m);
    bank.commit(m);
    if (k >= 60) {
      const ex = bank.x[I_P]! - p[0]!, ey = bank.x[I_P + 1]! - p[1]!;
      z2.push((ex * ex) / bank.variance(I_P) + (ey * ey) / bank.variance(I_P + 1));
    }
  }
  return { z2, mu: Array.from(bank.mu) };
}

const meanOf = (v: number[]): number => v.reduce((x, y) => x + y, 0) / v.length;

describe('filter bank', () => {
  it('keeps the weight on the configured model when the VIO behaves as configured', () => {
    const mu = [0, 0, 0];
    for (let seed = 1; seed <= 20; seed++) walk(seed, CONFIGURED.driftRateVarPerM, GRID).mu.forEach((x, j) => (mu[j]! += x / 20));
    expect(mu[0]!).toBeGreaterThan(mu[2]!);
  });

  it('moves the weight to the noisiest model, and keeps its covariance honest, when the drift wanders 40 times faster', () => {
    const fast = 40 * CONFIGURED.driftRateVarPerM;
    const mu = [0, 0, 0];
    const bankZ: number[] = [], singleZ: number[] = [];
    for (let seed = 1; seed <= 20; seed++) {
      const b = walk(seed, fast, GRID);
      b.mu.forEach((x, j) => (mu[j]! += x / 20));
      bankZ.push(...b.z2);
      singleZ.push(...walk(seed, fast, SINGLE).z2);
    }
    expect(mu[2]!).toBeGreaterThan(mu[0]!);
    // Normalised squared errors per axis: 1 on average when the covariance is honest. Measured: the
    // single filter 1.47 (its sigmas 20 % too small), the bank 1.08.
    const single = meanOf(singleZ) / 2, bank = meanOf(bankZ) / 2;
    expect(single).toBeGreaterThan(1.3);
    expect(bank).toBeLessThan(1.2);
    expect(Math.abs(Math.log(bank))).toBeLessThan(Math.abs(Math.log(single)));
  });
});
