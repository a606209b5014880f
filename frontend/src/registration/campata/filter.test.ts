/**
 * The registration filter on synthetic tracks built from its own model: exact recovery without
 * noise, honest covariances under noise, and the gain from modelling the receiver's correlated error.
 */
import { describe, expect, it } from 'vitest';
import { DEG } from '../math.ts';
import { gaussian, mulberry32 } from '../testing/walk.ts';
import { I_D, I_P, I_YAW, RegistrationFilter, driftLength_m, driftWanderVariance, type FilterNoise } from './filter.ts';

const NOISE: FilterNoise = {
  yawPerSqrtS_rad: 0,
  yawPerSqrtM_rad: 0,
  driftRateVarPerM: 0.008 ** 2 / (2 * 500),
  driftVerticalSd: 0.002,
  driftVerticalLength_m: 200,
  gnssCorrelation_s: 60,
  stepVarPerM: 1e-8,
  stepVarPerS: 0,
};

interface Track {
  a: number[][];
  s: number[];
  t: number[];
  p: number[][];
  g: number[][];
}

/**
 * A walk at 0.5 m/s, 1 fix per second, legs of 8-16 m with left and right turns; VIO displacements
 * Δa = R(−θ)(Δp + D Δs) (the filter's model) with D a random walk of `NOISE` when `wander`; fixes
 * g = p + σ z with z a unit Gauss-Markov process.
 */
function track(seed: number, yaw: number, drift0: number[], sigH: number, sigV: number, tau_s: number, n = 150, wander = false): Track {
  const drift = [...drift0];
  const rand = mulberry32(seed);
  const c = Math.cos(-yaw), s = Math.sin(-yaw);
  const out: Track = { a: [], s: [], t: [], p: [], g: [] };
  let heading = rand() * 2 * Math.PI;
  let legLeft = 8 + 8 * rand();
  const p = [0, 0, 0];
  const a = [0, 0, 0];
  let walked = 0;
  const phi = Math.exp(-1 / tau_s);
  const z = [gaussian(rand), gaussian(rand), gaussian(rand)];
  for (let k = 0; k < n; k++) {
    if (k) {
      const step = 0.5;
      if (wander) {
        const q = Math.sqrt(NOISE.driftRateVarPerM * step);
        drift[0] = drift[0]! + q * gaussian(rand);
        drift[1] = drift[1]! + q * gaussian(rand);
        const phiV = Math.exp(-step / NOISE.driftVerticalLength_m);
        drift[2] = phiV * drift[2]! + NOISE.driftVerticalSd * Math.sqrt(1 - phiV * phiV) * gaussian(rand);
      }
      const dp = [step * Math.cos(heading), step * Math.sin(heading), 0.01 * gaussian(rand)];
      const ex = dp[0]! + drift[0]! * step, ey = dp[1]! + drift[1]! * step;
      a[0] = a[0]! + c * ex - s * ey;
      a[1] = a[1]! + s * ex + c * ey;
      a[2] = a[2]! + dp[2]! + drift[2]! * step;
      for (let i = 0; i < 3; i++) p[i] = p[i]! + dp[i]!;
      walked += step;
      legLeft -= step;
      if (legLeft <= 0) {
        heading += (rand() < 0.5 ? 1 : -1) * (40 + 70 * rand()) * DEG;
        legLeft = 8 + 8 * rand();
      }
      for (let i = 0; i < 3; i++) z[i] = phi * z[i]! + Math.sqrt(1 - phi * phi) * gaussian(rand);
    }
    out.a.push([...a]);
    out.s.push(walked);
    out.t.push(k);
    out.p.push([...p]);
    out.g.push([p[0]! + sigH * z[0]!, p[1]! + sigH * z[1]!, p[2]! + sigV * z[2]!]);
  }
  return out;
}

function run(tr: Track, yaw0: number, sigH: number, sigV: number, noise: FilterNoise = NOISE): RegistrationFilter {
  const f = new RegistrationFilter(noise);
  const ep = (k: number) => ({ a: tr.a[k]!, s: tr.s[k]!, t: tr.t[k]! });
  f.init(yaw0, (2 * DEG) ** 2, tr.g[0]!, 1, 0.008 ** 2 / 2, ep(0));
  for (let k = 0; k < tr.t.length; k++) {
    f.predict(ep(k), null);
    f.commit({ g: tr.g[k]!, sigH, sigV, correlated: true, whiteVar: 1e-6 });
  }
  return f;
}

const wrap = (x: number): number => Math.atan2(Math.sin(x), Math.cos(x));

describe('registration filter', () => {
  it('recovers the yaw, the drift rate and the position exactly from error-free fixes', () => {
    const drift = [0.004, -0.003, 0.001];
    const tr = track(3, 30 * DEG, drift, 0, 0, 60);
    const f = run(tr, 28.5 * DEG, 1e-4, 1e-4);
    expect(wrap(f.yaw - 30 * DEG) / DEG).toBeCloseTo(0, 3);
    for (let i = 0; i < 3; i++) expect(f.x[I_D + i]!).toBeCloseTo(drift[i]!, 4);
    const last = tr.p[tr.p.length - 1]!;
    for (let i = 0; i < 3; i++) expect(Math.abs(f.x[I_P + i]! - last[i]!)).toBeLessThan(1e-3);
    expect(Math.sqrt(f.variance(I_YAW)) / DEG).toBeLessThan(0.03);
  });

  it('reports covariances its errors keep to (normalised errors with unit spread over 200 walks)', () => {
    const sigH = 0.014, sigV = 0.03;
    let yaw2 = 0, pos2 = 0, n = 0;
    for (let seed = 1; seed <= 200; seed++) {
      const rand = mulberry32(1000 + seed);
      const ang = rand() * 2 * Math.PI;
      const drift = [0.0057 * gaussian(rand), 0.0057 * gaussian(rand), 0.002 * gaussian(rand)];
      const tr = track(seed, ang, drift, sigH, sigV, 60, 120, true);
      const f = run(tr, ang + 1.5 * DEG * gaussian(rand), sigH, sigV);
      yaw2 += wrap(f.yaw - ang) ** 2 / f.variance(I_YAW);
      const last = tr.p[tr.p.length - 1]!;
      pos2 += (f.x[I_P]! - last[0]!) ** 2 / f.variance(I_P) + (f.x[I_P + 1]! - last[1]!) ** 2 / f.variance(I_P + 1);
      n++;
    }
    // chi-square means: 1 per yaw sample, 2 per horizontal position sample (a 200-sample mean is within ~±0.2 of it).
    expect(yaw2 / n).toBeGreaterThan(0.7);
    expect(yaw2 / n).toBeLessThan(1.35);
    expect(pos2 / n / 2).toBeGreaterThan(0.7);
    expect(pos2 / n / 2).toBeLessThan(1.35);
  });

  it('stays honest on correlated receiver errors where a filter that takes them as white is overconfident', () => {
    const sigH = 0.014, sigV = 0.03;
    const white = { ...NOISE, gnssCorrelation_s: 1e-3 };
    let c2 = 0, w2 = 0, cn = 0, wn = 0;
    for (let seed = 1; seed <= 80; seed++) {
      const tr = track(seed, 0.3, [0.004, 0.002, 0.001], sigH, sigV, 60, 90, true);
      const fc = run(tr, 0.3 + 1 * DEG, sigH, sigV);
      const fw = run(tr, 0.3 + 1 * DEG, sigH, sigV, white);
      c2 += wrap(fc.yaw - 0.3) ** 2;
      w2 += wrap(fw.yaw - 0.3) ** 2;
      cn += wrap(fc.yaw - 0.3) ** 2 / fc.variance(I_YAW);
      wn += wrap(fw.yaw - 0.3) ** 2 / fw.variance(I_YAW);
    }
    expect(cn / 80).toBeGreaterThan(0.6);
    expect(cn / 80).toBeLessThan(1.5);
    expect(wn / 80).toBeGreaterThan(1.3);
    expect(Math.sqrt(c2 / 80)).toBeLessThanOrEqual(1.05 * Math.sqrt(w2 / 80));
  });

  it('predicts without changing its state, and gates a fix a metre off by its innovation', () => {
    const tr = track(5, 1, [0, 0, 0], 0.014, 0.03, 60, 60);
    const f = run(tr, 1, 0.014, 0.03);
    const x = Float64Array.from(f.x);
    const k = tr.t.length - 1;
    const next = { a: [tr.a[k]![0]! + 0.5, tr.a[k]![1]!, tr.a[k]![2]!], s: tr.s[k]! + 0.5, t: tr.t[k]! + 1 };
    const c = Math.cos(1), s = Math.sin(1);
    const truth = [tr.p[k]![0]! + 0.5 * c, tr.p[k]![1]! + 0.5 * s, tr.p[k]![2]!];
    const good = f.predict(next, { g: truth, sigH: 0.014, sigV: 0.03, correlated: true, whiteVar: 1e-6 })!;
    const bad = f.predict(next, { g: [truth[0]! + 1, truth[1]!, truth[2]!], sigH: 0.014, sigV: 0.03, correlated: true, whiteVar: 1e-6 })!;
    expect(Array.from(f.x)).toEqual(Array.from(x));
    expect(good.d2h).toBeLessThan(25);
    expect(bad.d2h).toBeGreaterThan(1000);
    expect(bad.dx).toBeCloseTo(good.dx + 1, 9);
  });

  it('says when it is no longer healthy (a non-finite measurement got in)', () => {
    const tr = track(7, 0.5, [0, 0, 0], 0.014, 0.03, 60, 20);
    const f = run(tr, 0.5, 0.014, 0.03);
    expect(f.healthy()).toBe(true);
    f.predict({ a: tr.a[19]!, s: tr.s[19]! + 0.5, t: 20 }, null);
    f.commit({ g: [Number.NaN, 0, 0], sigH: 0.014, sigV: 0.03, correlated: true, whiteVar: 1e-6 });
    expect(f.healthy()).toBe(false);
  });

  it('turns its yaw with the XR frame and takes the new VIO position of its epoch', () => {
    const tr = track(6, 0.5, [0, 0, 0], 0.014, 0.03, 60, 40);
    const f = run(tr, 0.5, 0.014, 0.03);
    const yaw = f.yaw;
    f.reframe(0.2, [1, 2, 3]);
    expect(f.yaw).toBeCloseTo(yaw - 0.2, 12);
    expect(f.epoch.a).toEqual([1, 2, 3]);
  });

  it('lets a drift rate whose direction wanders fade over its correlation length, and the position uncertainty grow as its integral', () => {
    // h = 1.2 % with the azimuth wandering by 1 rad^2 per 25 m: the rate forgets its direction over 2 L = 50 m.
    const gm: FilterNoise = { ...NOISE, driftRateVarPerM: 0.012 ** 2 / (2 * 25), driftHorizontalSd: 0.012 / Math.SQRT2 };
    expect(driftLength_m(gm)).toBeCloseTo(50, 9);
    expect(driftLength_m(NOISE)).toBe(Infinity);
    const f = new RegistrationFilter(gm);
    f.init(0, 1e-6, [0, 0, 0], 1e-4, 1e-10, { a: [0, 0, 0], s: 0, t: 0 });
    f.x[I_D] = 0.01;
    // 100 m walked east without a fix: the known rate acts over L (1 - e^-2) = 43.2 m, not 100 m.
    f.predict({ a: [100, 0, 0], s: 100, t: 100 }, null);
    f.commitPrediction();
    expect(f.x[I_P]!).toBeCloseTo(100 - 0.01 * 50 * (1 - Math.exp(-2)), 9);
    expect(f.x[I_D]!).toBeCloseTo(0.01 * Math.exp(-2), 12);
    expect(f.variance(I_D)).toBeCloseTo(1e-10 * Math.exp(-4) + (0.012 ** 2 / 2) * (1 - Math.exp(-4)), 14);
    // The wander's position variance: q ds^3 / 3 over a short walk; over a long one it grows about
    // linearly, as a random walk of 2 SD^2 L per metre.
    expect(driftWanderVariance(gm, 0.1) / ((gm.driftRateVarPerM * 0.1 ** 3) / 3)).toBeCloseTo(1, 2);
    const far = driftWanderVariance(gm, 2000) - driftWanderVariance(gm, 1000);
    expect(far / (2 * gm.driftHorizontalSd! ** 2 * 50 * 1000)).toBeCloseTo(1, 2);
    expect(driftWanderVariance(NOISE, 100) / ((NOISE.driftRateVarPerM * 100 ** 3) / 3)).toBeCloseTo(1, 12);
  });
});
