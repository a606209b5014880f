/**
 * A bank of registration filters that differ only in how fast they let the VIO's errors wander
 * (its yaw random walk in time and per metre walked, and the wander of its drift rate, each scaled
 * by its own factor per model: a grid over both), run side by side as an interacting multiple
 * model (IMM: Blom & Bar-Shalom, IEEE Trans. Automatic Control 33(8), 1988; Bar-Shalom, Li &
 * Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, §11.6.6).
 *
 * Real VIO matches no one set of noise figures: a headset's yaw may wander ten times faster per
 * metre than a phone's, a drift may change direction over twenty metres or five hundred, and the
 * two need not go together (a VIO whose yaw wanders fast may hold its drift direction for hundreds
 * of metres): the models scale the yaw random walk and the wander of the horizontal drift rate
 * independently, on a grid. Each fix
 * weighs the models by the likelihood of its innovation; before each step every model starts from
 * the mixture of all of them (the IMM interaction, with a small probability of switching per
 * second), so a model that fell behind while it was unlikely is brought back, and the bank follows
 * a VIO whose behaviour changes during a walk. The output is the mixture's mean and covariance,
 * whose spread of the models' means is part of the reported uncertainty.
 *
 * The interface is the filter's own (./filter.ts): the manager drives one or the other alike.
 */
import { N, RegistrationFilter, driftWanderVariance, type FilterEpoch, type FilterNoise, type FixMeasurement, type Innovation } from './filter.ts';

/** One model of the bank: factors on the configured yaw random walk's variance and on the drift
 * rate's wander variance (1, 1: the configured figures). */
export interface BankModel {
  yaw: number;
  drift: number;
}

/** Probabilities before any fix of the steps of one factor's ladder (1, f, f^2): the configured
 * figures are the likeliest, a VIO f or f^2 times noisier needs the fixes' evidence. */
const LADDER_PRIOR: readonly number[] = [0.6, 0.3, 0.1];

/**
 * The grid of models {1, f, f^2} x {1, g, g^2} for yaw factor f and drift factor g (a factor of 1
 * keeps that dimension at the configured figure), with its prior: the product of the ladders'.
 */
export function bankGrid(yawFactor: number, driftFactor: number): { models: BankModel[]; prior: number[] } {
  const ladder = (f: number): number[] => (f > 1 ? [1, f, f * f] : [1]);
  const models: BankModel[] = [], prior: number[] = [];
  const ys = ladder(yawFactor), ds = ladder(driftFactor);
  ys.forEach((yaw, i) => ds.forEach((drift, j) => {
    models.push({ yaw, drift });
    prior.push((ys.length > 1 ? LADDER_PRIOR[i]! : 1) * (ds.length > 1 ? LADDER_PRIOR[j]! : 1));
  }));
  return { models, prior };
}
/** Probability per second that the VIO's behaviour switches to another model's. */
export const BANK_SWITCH_PER_S = 0.02;
/** Smallest model probability kept (a model is never ruled out for good). */
const MIN_PROBABILITY = 1e-4;

function scaled(noise: FilterNoise, k: BankModel): FilterNoise {
  return {
    ...noise,
    yawPerSqrtS_rad: noise.yawPerSqrtS_rad * Math.sqrt(k.yaw),
    yawPerSqrtM_rad: noise.yawPerSqrtM_rad * Math.sqrt(k.yaw),
    driftRateVarPerM: noise.driftRateVarPerM * k.drift,
  };
}

export class FilterBank {
  readonly models: RegistrationFilter[];
  /** Model probabilities. */
  readonly mu: Float64Array;
  /** The mixture's mean and covariance (after the latest commit or change). */
  readonly x = new Float64Array(N);
  readonly P = new Float64Array(N * N);
  private readonly saved: { x: Float64Array; P: Float64Array }[];
  private readonly innovations: (Innovation | null)[];
  private readonly cj: Float64Array;
  private readonly mixX = new Float64Array(N);
  private readonly mixP = new Float64Array(N * N);
  /** The models hold their mixed starting states of a prediction (their posteriors are in `saved`). */
  private mixed = false;
  /** The latest prediction's epoch and measurement, and its innovation: the gate and the update of
   * one fix predict to the same epoch, and the second is answered from the first. */
  private readonly lastTo = new Float64Array(5);
  private readonly lastG = new Float64Array(3);
  private lastHadM = false;
  private lastInnovation: Innovation | null = null;

  private readonly prior: readonly number[];

  /** `prior`: the models' probabilities before any fix (default: all alike). */
  constructor(noise: FilterNoise, readonly scales: readonly BankModel[], prior?: readonly number[]) {
    if (!scales.length) throw new Error('a filter bank needs at least one model');
    if (prior && prior.length !== scales.length) throw new Error('one prior probability per model');
    this.models = scales.map((k) => new RegistrationFilter(scaled(noise, k)));
    this.prior = prior ?? scales.map(() => 1);
    this.mu = new Float64Array(scales.length);
    this.resetProbabilities();
    this.saved = scales.map(() => ({ x: new Float64Array(N), P: new Float64Array(N * N) }));
    this.innovations = scales.map(() => null);
    this.cj = new Float64Array(scales.length);
  }

  get epoch(): FilterEpoch {
    return this.models[0]!.epoch;
  }

  get yaw(): number {
    return this.x[0]!;
  }

  /** Expected factor on the configured yaw random walk's variance under the model probabilities. */
  get yawNoiseScale(): number {
    let k = 0;
    for (let j = 0; j < this.scales.length; j++) k += this.mu[j]! * this.scales[j]!.yaw;
    return k;
  }

  /** The mixture's correlation length of the horizontal drift rate: the models' decay rates
   * (1/L) averaged under their probabilities, metres walked (Infinity for random-walk drift). */
  get driftLength_m(): number {
    let r = 0;
    for (let j = 0; j < this.models.length; j++) r += this.mu[j]! / this.models[j]!.driftLength_m;
    return r > 0 ? 1 / r : Infinity;
  }

  /** Per-axis variance the drift's wander adds to the position over `ds` metres walked (./filter.ts
   * driftWanderVariance), under the model probabilities. */
  driftWanderVariance(ds: number): number {
    let v = 0;
    for (let j = 0; j < this.models.length; j++) v += this.mu[j]! * driftWanderVariance(this.models[j]!.noise, ds);
    return v;
  }

  /** Expected factor on the configured drift wander's variance under the model probabilities. */
  get driftNoiseScale(): number {
    let k = 0;
    for (let j = 0; j < this.scales.length; j++) k += this.mu[j]! * this.scales[j]!.drift;
    return k;
  }

  init(yaw: number, varYaw: number, p: number[], varP: number, driftVarH: number, epoch: FilterEpoch, scaleVar = 0): void {
    for (const m of this.models) m.init(yaw, varYaw, p, varP, driftVarH, epoch, scaleVar);
    this.resetProbabilities();
    this.mixed = false;
    this.combine();
  }

  /** Each model predicted to `to` from the mixture (the IMM interaction); the mixture's innovation of `m`. */
  predict(to: FilterEpoch, m: FixMeasurement | null): Innovation | null {
    if (this.mixed && this.samePrediction(to, m)) return this.lastInnovation;
    this.restore();
    const K = this.models.length;
    const dt = Math.max(0, to.t - this.epoch.t);
    const stay = K > 1 ? Math.exp(-BANK_SWITCH_PER_S * dt) : 1;
    const move = K > 1 ? (1 - stay) / (K - 1) : 0;
    for (let j = 0; j < K; j++) {
      let c = 0;
      for (let i = 0; i < K; i++) c += (i === j ? stay : move) * this.mu[i]!;
      this.cj[j] = c;
    }
    for (let j = 0; j < K; j++) {
      const s = this.saved[j]!;
      s.x.set(this.models[j]!.x);
      s.P.set(this.models[j]!.P);
    }
    for (let j = 0; j < K; j++) {
      this.mixX.fill(0);
      this.mixP.fill(0);
      for (let i = 0; i < K; i++) {
        const w = ((i === j ? stay : move) * this.mu[i]!) / this.cj[j]!;
        const xi = this.saved[i]!.x;
        for (let a = 0; a < N; a++) this.mixX[a] = this.mixX[a]! + w * xi[a]!;
      }
      for (let i = 0; i < K; i++) {
        const w = ((i === j ? stay : move) * this.mu[i]!) / this.cj[j]!;
        const { x: xi, P: Pi } = this.saved[i]!;
        for (let a = 0; a < N; a++) {
          const da = xi[a]! - this.mixX[a]!;
          for (let b = 0; b < N; b++) this.mixP[a * N + b] = this.mixP[a * N + b]! + w * (Pi[a * N + b]! + da * (xi[b]! - this.mixX[b]!));
        }
      }
      const model = this.models[j]!;
      model.x.set(this.mixX);
      model.P.set(this.mixP);
    }
    this.mixed = true;
    let out: Innovation | null = null;
    for (let j = 0; j < K; j++) this.innovations[j] = this.models[j]!.predict(to, m);
    if (m) out = this.mixtureInnovation();
    this.lastTo.set([to.a[0]!, to.a[1]!, to.a[2]!, to.s, to.t]);
    this.lastHadM = m !== null;
    if (m) this.lastG.set([m.g[0]!, m.g[1]!, m.g[2]!]);
    this.lastInnovation = out;
    return out;
  }

  private samePrediction(to: FilterEpoch, m: FixMeasurement | null): boolean {
    const e = this.lastTo;
    if (e[0] !== to.a[0] || e[1] !== to.a[1] || e[2] !== to.a[2] || e[3] !== to.s || e[4] !== to.t) return false;
    if ((m !== null) !== this.lastHadM) return false;
    return !m || (this.lastG[0] === m.g[0] && this.lastG[1] === m.g[1] && this.lastG[2] === m.g[2]);
  }

  /** The predicted models taken as the state (no measurement). */
  commitPrediction(): void {
    for (const model of this.models) model.commitPrediction();
    this.mu.set(this.cj);
    this.settle();
  }

  /** Each predicted model updated with `m`, and the models weighed by the likelihood of its innovation. */
  commit(m: FixMeasurement): void {
    const K = this.models.length;
    let maxLog = -Infinity;
    const logs = this.saved.map(() => 0);
    for (let j = 0; j < K; j++) {
      const inn = this.innovations[j];
      const det = inn ? inn.sxx * inn.syy - inn.sxy * inn.sxy : 0;
      // Horizontal only: the models differ in the yaw and the horizontal drift, and a height the
      // receiver's model misdescribes (white where it assumes correlated errors) would otherwise
      // reward the noisier models for no reason of the VIO's.
      logs[j] = inn && det > 0 ? -0.5 * (inn.d2h + Math.log(det)) : 0;
      maxLog = Math.max(maxLog, logs[j]!);
    }
    let sum = 0;
    for (let j = 0; j < K; j++) {
      const w = this.cj[j]! * Math.exp(logs[j]! - maxLog);
      this.mu[j] = w;
      sum += w;
    }
    for (let j = 0; j < K; j++) this.mu[j] = sum > 0 && Number.isFinite(sum) ? this.mu[j]! / sum : 1 / K;
    for (const model of this.models) model.commit(m);
    this.settle();
  }

  inflate(i: number, variance: number): void {
    this.restore();
    for (const m of this.models) m.inflate(i, variance);
    this.combine();
  }

  resetReceiverError(): void {
    this.restore();
    for (const m of this.models) m.resetReceiverError();
    this.combine();
  }

  reframe(phi: number, a: number[]): void {
    this.restore();
    for (const m of this.models) m.reframe(phi, a);
    this.combine();
  }

  healthy(): boolean {
    return this.models.every((m) => m.healthy());
  }

  variance(i: number): number {
    return this.P[i * N + i]!;
  }

  covariance(i: number, j: number): number {
    return this.P[i * N + j]!;
  }

  private resetProbabilities(): void {
    const K = this.models.length;
    let sum = 0;
    for (let j = 0; j < K; j++) sum += this.prior[j]!;
    for (let j = 0; j < K; j++) this.mu[j] = this.prior[j]! / sum;
  }

  /** A prediction was made but neither committed: the models go back to their posteriors. */
  private restore(): void {
    if (!this.mixed) return;
    for (let j = 0; j < this.models.length; j++) {
      this.models[j]!.x.set(this.saved[j]!.x);
      this.models[j]!.P.set(this.saved[j]!.P);
    }
    this.mixed = false;
  }

  private settle(): void {
    const K = this.models.length;
    let sum = 0;
    for (let j = 0; j < K; j++) {
      this.mu[j] = Math.max(this.mu[j]!, MIN_PROBABILITY);
      sum += this.mu[j]!;
    }
    for (let j = 0; j < K; j++) this.mu[j] = this.mu[j]! / sum;
    this.mixed = false;
    this.combine();
  }

  /** The mixture's moments from the models' posteriors. */
  private combine(): void {
    const K = this.models.length;
    this.x.fill(0);
    this.P.fill(0);
    for (let j = 0; j < K; j++) {
      const xj = this.models[j]!.x;
      for (let a = 0; a < N; a++) this.x[a] = this.x[a]! + this.mu[j]! * xj[a]!;
    }
    for (let j = 0; j < K; j++) {
      const { x: xj, P: Pj } = this.models[j]!;
      const w = this.mu[j]!;
      for (let a = 0; a < N; a++) {
        const da = xj[a]! - this.x[a]!;
        for (let b = 0; b < N; b++) this.P[a * N + b] = this.P[a * N + b]! + w * (Pj[a * N + b]! + da * (xj[b]! - this.x[b]!));
      }
    }
  }

  /** The mixture of the models' predicted innovations (mean and covariance with their spread). */
  private mixtureInnovation(): Innovation {
    const K = this.models.length;
    let dx = 0, dy = 0, dz = 0;
    for (let j = 0; j < K; j++) {
      const inn = this.innovations[j]!;
      dx += this.cj[j]! * inn.dx;
      dy += this.cj[j]! * inn.dy;
      dz += this.cj[j]! * inn.dz;
    }
    let sxx = 0, sxy = 0, syy = 0, szz = 0;
    for (let j = 0; j < K; j++) {
      const inn = this.innovations[j]!;
      const w = this.cj[j]!;
      const ex = inn.dx - dx, ey = inn.dy - dy, ez = inn.dz - dz;
      sxx += w * (inn.sxx + ex * ex);
      sxy += w * (inn.sxy + ex * ey);
      syy += w * (inn.syy + ey * ey);
      szz += w * (inn.szz + ez * ez);
    }
    const det = sxx * syy - sxy * sxy;
    const d2h = det > 0 ? (syy * dx * dx - 2 * sxy * dx * dy + sxx * dy * dy) / det : Infinity;
    return { dx, dy, dz, sxx, sxy, syy, szz, d2h };
  }
}
