/**
 * The `campata` estimator's recursive core: an extended Kalman filter on the XR-to-ENU registration
 * that models the two error sources that limit it, each as the process it is, instead of treating
 * the fixes as independent points on a rigid track.
 *
 * State (at the GNSS epoch of the latest fix taken, ENU metres and radians):
 *   0     θ           yaw of the level VIO frame against ENU (random walk in time and distance walked)
 *   1-3   p           the device's true ENU position
 *   4-6   D           VIO drift rate in ENU (metres of error per metre walked): first-order
 *                     Gauss-Markov in distance, horizontally (the drift direction wanders, so what is
 *                     learnt of it fades over the length it takes to turn) and vertically
 *   7-9   z           the receiver's error, per axis, in units of its reported sigma: first-order
 *                     Gauss-Markov in time (RTK fixed errors are correlated over tens of seconds)
 *   10    k           the VIO's scale error: it reports (1 + k) times the distances moved (a nearly
 *                     constant error of its metric scale, along the track whichever way it turns)
 *
 * Propagation from one fix epoch to the next, with Δa the VIO displacement (level frame) and Δs the
 * distance walked between them: p' = p + (1 − k) R(θ) Δa − D Δs', with Δs' = L (1 − e^(−Δs/L))
 * for a drift rate that fades over L (VIO reports (1 + k) times the true motion plus D per metre;
 * Brown & Hwang, *Introduction to Random Signals and Applied Kalman Filtering*, 4th ed., ch. 7 for
 * the error-state form and eq. 4.2.26 for the Gauss-Markov transition). Measurement of an
 * RTK fixed solution: g = p + diag(hAcc/√2, hAcc/√2, vAcc) z + v, v white (VIO frame noise, residual
 * latency); float/DGPS/single solutions are taken as white noise of their (scaled) accuracy.
 *
 * What the model buys over a rigid fit of the window taken as independent points: consecutive fixes
 * share most of their error, and a fit that counts them as independent is several times too sure of
 * its heading and position (so it gates, blends and reports on the wrong scale) and lets a slow
 * error trend turn the track; the drift rate wanders as it does instead of changing at a fixed kink;
 * the height is filtered the same way; and what was learnt before an outage or a reset is kept, with
 * its uncertainty grown by the model, instead of falling out of the window.
 *
 * Allocation-free after construction: dense 11x11 arithmetic in Float64Arrays.
 */

export const N = 11;
export const I_YAW = 0;
export const I_P = 1;
export const I_D = 4;
export const I_Z = 7;
export const I_K = 10;

export interface FilterNoise {
  /** Yaw random walk per sqrt(second), radians. */
  yawPerSqrtS_rad: number;
  /** Yaw random walk per sqrt(metre walked), radians. */
  yawPerSqrtM_rad: number;
  /** Horizontal drift-rate wander, per-axis variance per metre walked (for short distances). */
  driftRateVarPerM: number;
  /** Horizontal drift rate's stationary SD per axis: with it the drift rate is first-order
   * Gauss-Markov with correlation length 2 SD^2 / driftRateVarPerM (a drift whose azimuth wanders as
   * a random walk of 1/L rad^2 per metre forgets its direction over 2 L: E[cos φ] = e^(-Δs / 2L));
   * without it, a random walk. */
  driftHorizontalSd?: number;
  /** Vertical drift rate: SD and correlation length (metres walked). */
  driftVerticalSd: number;
  driftVerticalLength_m: number;
  /** Correlation time of the receiver's RTK fixed errors, seconds. */
  gnssCorrelation_s: number;
  /** White position noise of the VIO per step, variance per metre walked and per second, m^2. */
  stepVarPerM: number;
  stepVarPerS: number;
  /** Random walk of the VIO's scale error, variance per metre walked (0: a constant). */
  scaleVarPerM?: number;
}

export interface FilterEpoch {
  /** Level-frame VIO position at the epoch (x, y horizontal, z up), metres. */
  a: number[];
  /** Distance walked at the epoch, metres. */
  s: number;
  /** Epoch time on the device clock, seconds. */
  t: number;
}

export interface Innovation {
  /** Measured minus predicted, ENU metres. */
  dx: number;
  dy: number;
  dz: number;
  /** Horizontal innovation covariance (2x2, symmetric) and vertical variance, m^2. */
  sxx: number;
  sxy: number;
  syy: number;
  szz: number;
  /** Horizontal Mahalanobis distance squared. */
  d2h: number;
}

export interface FixMeasurement {
  g: number[];
  /** Per-axis horizontal and vertical 1-sigma of the receiver's error, metres. */
  sigH: number;
  sigV: number;
  /** Errors correlated in time (RTK fixed) or white (float, DGPS, single). */
  correlated: boolean;
  /** White noise added to each axis, m^2. */
  whiteVar: number;
}

/** Correlation length of the horizontal drift rate, metres walked (Infinity: a random walk). */
export function driftLength_m(noise: FilterNoise): number {
  const sd = noise.driftHorizontalSd;
  return sd && noise.driftRateVarPerM > 0 ? (2 * sd * sd) / noise.driftRateVarPerM : Infinity;
}

/**
 * Per-axis variance of the position error that the drift rate's wander adds over `ds` metres
 * walked, with the rate at its start known: the integral of a first-order Gauss-Markov process,
 * SD^2 L^2 (2 x - 3 + 4 e^-x - e^-2x) with x = ds / L (Brown & Hwang, ch. 2, the integrated
 * Gauss-Markov process), which is q ds^3 / 3 for ds << L and the random walk's figure when L is Infinity.
 */
export function driftWanderVariance(noise: FilterNoise, ds: number): number {
  const L = driftLength_m(noise);
  if (!(ds > 0)) return 0;
  if (!Number.isFinite(L) || ds < 1e-3 * L) return (noise.driftRateVarPerM * ds * ds * ds) / 3;
  const x = ds / L, sd = noise.driftHorizontalSd!;
  return sd * sd * L * L * (2 * x - 3 + 4 * Math.exp(-x) - Math.exp(-2 * x));
}

export class RegistrationFilter {
  readonly x = new Float64Array(N);
  readonly P = new Float64Array(N * N);
  readonly epoch: FilterEpoch = { a: [0, 0, 0], s: 0, t: 0 };
  private readonly xp = new Float64Array(N);
  private readonly Pp = new Float64Array(N * N);
  private readonly F = new Float64Array(N * N);
  private readonly T = new Float64Array(N * N);
  private readonly ph = new Float64Array(N);
  /** F's non-zeros per row: columns, values and count. */
  private readonly fCols = new Int32Array(N * N);
  private readonly fVals = new Float64Array(N * N);
  private readonly fCount = new Int32Array(N);
  private predicted: FilterEpoch = { a: [0, 0, 0], s: 0, t: 0 };

  /** Correlation length of the horizontal drift rate, metres walked (Infinity: a random walk). */
  readonly driftLength_m: number;

  constructor(readonly noise: FilterNoise) {
    this.driftLength_m = driftLength_m(noise);
  }

  /** Start at an epoch: yaw (with its variance), position (variance per axis), drift, scale and receiver errors from their priors. */
  init(yaw: number, varYaw: number, p: number[], varP: number, driftVarH: number, epoch: FilterEpoch, scaleVar = 0): void {
    this.x.fill(0);
    this.P.fill(0);
    this.x[I_YAW] = yaw;
    this.P[I_YAW * N + I_YAW] = varYaw;
    for (let i = 0; i < 3; i++) {
      this.x[I_P + i] = p[i]!;
      this.P[(I_P + i) * N + I_P + i] = varP;
      this.P[(I_Z + i) * N + I_Z + i] = 1;
    }
    this.P[I_D * N + I_D] = driftVarH;
    this.P[(I_D + 1) * N + I_D + 1] = driftVarH;
    this.P[(I_D + 2) * N + I_D + 2] = this.noise.driftVerticalSd ** 2;
    this.P[I_K * N + I_K] = scaleVar;
    copyEpoch(epoch, this.epoch);
  }

  /**
   * Predict the state at `to` into the scratch buffers (the filter itself is unchanged until
   * {@link commit}); returns the innovation of `m` against that prediction.
   */
  predict(to: FilterEpoch, m: FixMeasurement | null): Innovation | null {
    const nz = this.noise;
    const x = this.x, xp = this.xp, F = this.F;
    const e = this.epoch;
    const dax = to.a[0]! - e.a[0]!, day = to.a[1]! - e.a[1]!, daz = to.a[2]! - e.a[2]!;
    const ds = Math.max(0, to.s - e.s);
    const dt = Math.max(0, to.t - e.t);
    const c = Math.cos(x[I_YAW]!), s = Math.sin(x[I_YAW]!);
    const bx = c * dax - s * day, by = s * dax + c * day;
    const k1 = 1 - x[I_K]!;
    // Distance over which the drift rate at the start acts: Δs for a random walk, L (1 - e^(-Δs/L))
    // for a Gauss-Markov rate that fades over L.
    const sD = Number.isFinite(this.driftLength_m) ? this.driftLength_m * -Math.expm1(-ds / this.driftLength_m) : ds;
    const phiV = Math.exp(-ds / nz.driftVerticalLength_m);
    const phiH = Math.exp(-ds / this.driftLength_m);
    const phiZ = Math.exp(-dt / nz.gnssCorrelation_s);
    xp.set(x);
    xp[I_P] = x[I_P]! + k1 * bx - x[I_D]! * sD;
    xp[I_P + 1] = x[I_P + 1]! + k1 * by - x[I_D + 1]! * sD;
    xp[I_P + 2] = x[I_P + 2]! + k1 * daz - x[I_D + 2]! * ds;
    xp[I_D] = phiH * x[I_D]!;
    xp[I_D + 1] = phiH * x[I_D + 1]!;
    xp[I_D + 2] = phiV * x[I_D + 2]!;
    for (let i = 0; i < 3; i++) xp[I_Z + i] = phiZ * x[I_Z + i]!;

    F.fill(0);
    for (let i = 0; i < N; i++) F[i * N + i] = 1;
    F[I_P * N + I_YAW] = -k1 * by;
    F[(I_P + 1) * N + I_YAW] = k1 * bx;
    F[I_P * N + I_K] = -bx;
    F[(I_P + 1) * N + I_K] = -by;
    F[(I_P + 2) * N + I_K] = -daz;
    F[I_P * N + I_D] = -sD;
    F[(I_P + 1) * N + I_D + 1] = -sD;
    F[(I_P + 2) * N + I_D + 2] = -ds;
    F[I_D * N + I_D] = phiH;
    F[(I_D + 1) * N + I_D + 1] = phiH;
    F[(I_D + 2) * N + I_D + 2] = phiV;
    for (let i = 0; i < 3; i++) F[(I_Z + i) * N + I_Z + i] = phiZ;
    // Pp = F P F^T + Q, over the non-zeros of F's rows (at most four of eleven).
    const P = this.P, Pp = this.Pp, T = this.T, fc = this.fCols, fv = this.fVals, fn = this.fCount;
    for (let i = 0; i < N; i++) {
      let n = 0;
      for (let k = 0; k < N; k++) {
        const f = F[i * N + k]!;
        if (f !== 0) {
          fc[i * N + n] = k;
          fv[i * N + n] = f;
          n++;
        }
      }
      fn[i] = n;
    }
    for (let i = 0; i < N; i++) {
      const n = fn[i]!;
      for (let j = 0; j < N; j++) {
        let acc = 0;
        for (let q = 0; q < n; q++) acc += fv[i * N + q]! * P[fc[i * N + q]! * N + j]!;
        T[i * N + j] = acc;
      }
    }
    for (let j = 0; j < N; j++) {
      const n = fn[j]!;
      for (let i = 0; i < N; i++) {
        let acc = 0;
        for (let q = 0; q < n; q++) acc += T[i * N + fc[j * N + q]!]! * fv[j * N + q]!;
        Pp[i * N + j] = acc;
      }
    }
    Pp[I_YAW * N + I_YAW] = Pp[I_YAW * N + I_YAW]! + nz.yawPerSqrtS_rad ** 2 * dt + nz.yawPerSqrtM_rad ** 2 * ds;
    const qStep = nz.stepVarPerM * ds + nz.stepVarPerS * dt;
    // The drift rate's wander within the step moves the position too (a long step: an outage).
    const qWander = driftWanderVariance(nz, ds);
    for (let i = 0; i < 3; i++) Pp[(I_P + i) * N + I_P + i] = Pp[(I_P + i) * N + I_P + i]! + qStep + (i < 2 ? qWander : 0);
    const qD = Number.isFinite(this.driftLength_m) ? nz.driftHorizontalSd! ** 2 * (1 - phiH * phiH) : nz.driftRateVarPerM * ds;
    Pp[I_D * N + I_D] = Pp[I_D * N + I_D]! + qD;
    Pp[(I_D + 1) * N + I_D + 1] = Pp[(I_D + 1) * N + I_D + 1]! + qD;
    Pp[(I_D + 2) * N + I_D + 2] = Pp[(I_D + 2) * N + I_D + 2]! + nz.driftVerticalSd ** 2 * (1 - phiV * phiV);
    for (let i = 0; i < 3; i++) Pp[(I_Z + i) * N + I_Z + i] = Pp[(I_Z + i) * N + I_Z + i]! + (1 - phiZ * phiZ);
    Pp[I_K * N + I_K] = Pp[I_K * N + I_K]! + (nz.scaleVarPerM ?? 0) * ds;
    copyEpoch(to, this.predicted);
    return m ? this.innovation(m) : null;
  }

  /** Innovation of `m` against the latest prediction. */
  private innovation(m: FixMeasurement): Innovation {
    const xp = this.xp, Pp = this.Pp;
    const hx = m.correlated ? m.sigH : 0, hz = m.correlated ? m.sigV : 0;
    const rh = m.whiteVar + (m.correlated ? 0 : m.sigH * m.sigH);
    const rv = m.whiteVar + (m.correlated ? 0 : m.sigV * m.sigV);
    const px = I_P, py = I_P + 1, pz = I_P + 2, zx = I_Z, zy = I_Z + 1, zz = I_Z + 2;
    // S = H Pp H^T + R with H rows [p_i + h z_i].
    const cov = (i: number, zi: number, j: number, zj: number, hi: number, hj: number): number =>
      Pp[i * N + j]! + hi * Pp[zi * N + j]! + hj * Pp[i * N + zj]! + hi * hj * Pp[zi * N + zj]!;
    const sxx = cov(px, zx, px, zx, hx, hx) + rh;
    const syy = cov(py, zy, py, zy, hx, hx) + rh;
    const sxy = cov(px, zx, py, zy, hx, hx);
    const szz = cov(pz, zz, pz, zz, hz, hz) + rv;
    const dx = m.g[0]! - (xp[px]! + hx * xp[zx]!);
    const dy = m.g[1]! - (xp[py]! + hx * xp[zy]!);
    const dz = m.g[2]! - (xp[pz]! + hz * xp[zz]!);
    const det = sxx * syy - sxy * sxy;
    const d2h = det > 0 ? (syy * dx * dx - 2 * sxy * dx * dy + sxx * dy * dy) / det : Infinity;
    return { dx, dy, dz, sxx, sxy, syy, szz, d2h };
  }

  /** Take the prediction as the state (a step with no measurement). */
  commitPrediction(): void {
    this.x.set(this.xp);
    this.P.set(this.Pp);
    copyEpoch(this.predicted, this.epoch);
  }

  /** Take the prediction and update it with `m` (three scalar updates: the axes' noises are independent). */
  commit(m: FixMeasurement): void {
    this.commitPrediction();
    const hh = m.correlated ? m.sigH : 0, hv = m.correlated ? m.sigV : 0;
    const rh = m.whiteVar + (m.correlated ? 0 : m.sigH * m.sigH);
    const rv = m.whiteVar + (m.correlated ? 0 : m.sigV * m.sigV);
    for (let axis = 0; axis < 3; axis++) {
      const h = axis < 2 ? hh : hv;
      this.scalarUpdate(I_P + axis, I_Z + axis, h, m.g[axis]!, axis < 2 ? rh : rv);
    }
  }

  /** Measurement y = x[i] + h x[j] + v, var(v) = r. */
  private scalarUpdate(i: number, j: number, h: number, y: number, r: number): void {
    const x = this.x, P = this.P, ph = this.ph;
    for (let k = 0; k < N; k++) ph[k] = P[k * N + i]! + h * P[k * N + j]!;
    const s = ph[i]! + h * ph[j]! + r;
    if (!(s > 0)) return;
    const nu = y - (x[i]! + h * x[j]!);
    for (let k = 0; k < N; k++) x[k] = x[k]! + (ph[k]! / s) * nu;
    for (let a = 0; a < N; a++) {
      const ka = ph[a]! / s;
      if (ka === 0) continue;
      for (let b = 0; b < N; b++) P[a * N + b] = P[a * N + b]! - ka * ph[b]!;
    }
    // Keep P symmetric against round-off.
    for (let a = 0; a < N; a++) {
      for (let b = a + 1; b < N; b++) {
        const v = 0.5 * (P[a * N + b]! + P[b * N + a]!);
        P[a * N + b] = v;
        P[b * N + a] = v;
      }
    }
  }

  /** Add variance to a state (an event the model does not otherwise explain: a bridged reset, a re-anchor). */
  inflate(i: number, variance: number): void {
    this.P[i * N + i] = this.P[i * N + i]! + variance;
  }

  /** Forget what is known about the receiver's current error (after a re-anchor on a persistent offset). */
  resetReceiverError(): void {
    for (let i = I_Z; i < I_Z + 3; i++) {
      this.x[i] = 0;
      for (let k = 0; k < N; k++) {
        this.P[i * N + k] = 0;
        this.P[k * N + i] = 0;
      }
      this.P[i * N + i] = 1;
    }
  }

  /** Re-express the state after the XR frame turned by φ about the vertical (yaw' = yaw − φ) and the epoch's VIO position moved. */
  reframe(phi: number, a: number[]): void {
    this.x[I_YAW] = this.x[I_YAW]! - phi;
    this.epoch.a[0] = a[0]!;
    this.epoch.a[1] = a[1]!;
    this.epoch.a[2] = a[2]!;
  }

  /** Finite state and a covariance with non-negative variances (round-off or absurd input can break both). */
  healthy(): boolean {
    for (let i = 0; i < N; i++) {
      if (!Number.isFinite(this.x[i]!) || !(this.P[i * N + i]! >= 0) || !Number.isFinite(this.P[i * N + i]!)) return false;
    }
    return true;
  }

  get yaw(): number {
    return this.x[I_YAW]!;
  }

  variance(i: number): number {
    return this.P[i * N + i]!;
  }

  covariance(i: number, j: number): number {
    return this.P[i * N + j]!;
  }
}

function copyEpoch(from: FilterEpoch, to: FilterEpoch): void {
  to.a[0] = from.a[0]!;
  to.a[1] = from.a[1]!;
  to.a[2] = from.a[2]!;
  to.s = from.s;
  to.t = from.t;
}
