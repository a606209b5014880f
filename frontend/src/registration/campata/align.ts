/**
 * Weighted 4-DoF alignment of a VIO track to ENU positions: a yaw about the vertical and a 3D
 * translation, in closed form. The horizontal part is the weighted 2D Procrustes/Umeyama solution
 * (Umeyama 1991, IEEE TPAMI 13(4), eqs. 34-41, restricted to rotations about z and unit scale):
 *   θ = atan2(Σ w (a'_x g'_y − a'_y g'_x), Σ w (a'_x g'_x + a'_y g'_y)),  t_h = ḡ − R(θ) ā,
 * with a', g' the weighted-centred points; the vertical offset is the weighted mean of g_z − a_z.
 *
 * Inputs are structure-of-arrays (Float64Array) so that one solve over hundreds of fixes allocates
 * nothing. Points `a` are in the level frame (XR after the fixed axis swap: x, y horizontal, z up).
 */

export interface AlignmentInput {
  n: number;
  ax: Float64Array;
  ay: Float64Array;
  az: Float64Array;
  gx: Float64Array;
  gy: Float64Array;
  gz: Float64Array;
  /** Horizontal weight per point (1 / per-axis variance, times the robust weight), 1/m^2. */
  wh: Float64Array;
  /** Vertical weight per point, 1/m^2. */
  wv: Float64Array;
}

export interface Alignment {
  yaw_rad: number;
  tx: number;
  ty: number;
  tz: number;
  /** Weighted centroid of the level-frame points, metres. */
  cax: number;
  cay: number;
  /** Σ wh: information on each horizontal translation component, 1/m^2. */
  sumWh: number;
  sumWv: number;
  /** Fisher information of the yaw, Σ wh |a'|^2 (per axis weights), 1/rad^2. */
  infoYaw: number;
  /** Weighted sum of squared normalised residuals (horizontal + vertical). */
  chi2: number;
}

export function allocAlignmentInput(capacity: number): AlignmentInput {
  return {
    n: 0,
    ax: new Float64Array(capacity),
    ay: new Float64Array(capacity),
    az: new Float64Array(capacity),
    gx: new Float64Array(capacity),
    gy: new Float64Array(capacity),
    gz: new Float64Array(capacity),
    wh: new Float64Array(capacity),
    wv: new Float64Array(capacity),
  };
}

/** Solve the weighted alignment. Returns null when the horizontal weights sum to zero. */
export function solveAlignment(inp: AlignmentInput): Alignment | null {
  const { n, ax, ay, az, gx, gy, gz, wh, wv } = inp;
  let sw = 0, sax = 0, say = 0, sgx = 0, sgy = 0;
  let swv = 0, sdz = 0;
  for (let i = 0; i < n; i++) {
    const w = wh[i]!;
    sw += w;
    sax += w * ax[i]!;
    say += w * ay[i]!;
    sgx += w * gx[i]!;
    sgy += w * gy[i]!;
    const v = wv[i]!;
    swv += v;
    sdz += v * (gz[i]! - az[i]!);
  }
  if (!(sw > 0)) return null;
  const cax = sax / sw, cay = say / sw, cgx = sgx / sw, cgy = sgy / sw;
  let sc = 0, ss = 0, info = 0;
  for (let i = 0; i < n; i++) {
    const w = wh[i]!;
    const px = ax[i]! - cax, py = ay[i]! - cay;
    const qx = gx[i]! - cgx, qy = gy[i]! - cgy;
    sc += w * (px * qx + py * qy);
    ss += w * (px * qy - py * qx);
    info += w * (px * px + py * py);
  }
  const yaw = info > 0 ? Math.atan2(ss, sc) : 0;
  const c = Math.cos(yaw), s = Math.sin(yaw);
  const tx = cgx - (c * cax - s * cay);
  const ty = cgy - (s * cax + c * cay);
  const tz = swv > 0 ? sdz / swv : 0;
  let chi2 = 0;
  for (let i = 0; i < n; i++) {
    const rx = gx[i]! - (c * ax[i]! - s * ay[i]! + tx);
    const ry = gy[i]! - (s * ax[i]! + c * ay[i]! + ty);
    const rz = gz[i]! - (az[i]! + tz);
    chi2 += wh[i]! * (rx * rx + ry * ry) + wv[i]! * rz * rz;
  }
  return { yaw_rad: yaw, tx, ty, tz, cax, cay, sumWh: sw, sumWv: swv, infoYaw: info, chi2 };
}

/**
 * Input extension for the drift-aware solve. The drift is piecewise linear in distance walked with
 * one kink at s_k (the latest bridged reset in the window, else a fixed distance back, which also
 * absorbs the slow wander of the drift direction): `ds` = max(s_i, s_k) − s_ref (<= 0) and
 * `dsOld` = min(s_i − s_k, 0), metres.
 */
export interface DriftInput extends AlignmentInput {
  ds: Float64Array;
  dsOld: Float64Array;
}

export function allocDriftInput(capacity: number): DriftInput {
  return { ...allocAlignmentInput(capacity), ds: new Float64Array(capacity), dsOld: new Float64Array(capacity) };
}

export interface DriftAlignment {
  yaw_rad: number;
  tx: number;
  ty: number;
  tz: number;
  /** VIO drift rate in ENU since the kink (metres of error per metre walked). */
  dx: number;
  dy: number;
  dz: number;
  /** Covariance of (yaw, tx, ty, dx, dy, dxOld, dyOld), row-major 7x7 (zeros when not asked for). */
  cov: Float64Array;
  varTz: number;
  varDz: number;
  covTzDz: number;
  chi2: number;
}

/** Number of horizontal parameters: yaw, tx, ty, drift rate after and before the kink. */
export const NP = 7;

/** Solve the n x n system H x = b in place (Gaussian elimination, partial pivoting). False when singular. */
function solveLinear(h: Float64Array, b: Float64Array, n: number): boolean {
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let r = c + 1; r < n; r++) if (Math.abs(h[r * n + c]!) > Math.abs(h[p * n + c]!)) p = r;
    const piv = h[p * n + c]!;
    if (!(Math.abs(piv) > 1e-300)) return false;
    if (p !== c) {
      for (let k = 0; k < n; k++) {
        const t = h[c * n + k]!;
        h[c * n + k] = h[p * n + k]!;
        h[p * n + k] = t;
      }
      const t = b[c]!;
      b[c] = b[p]!;
      b[p] = t;
    }
    for (let r = c + 1; r < n; r++) {
      const f = h[r * n + c]! / piv;
      if (f === 0) continue;
      for (let k = c; k < n; k++) h[r * n + k] = h[r * n + k]! - f * h[c * n + k]!;
      b[r] = b[r]! - f * b[c]!;
    }
  }
  for (let r = n - 1; r >= 0; r--) {
    let s = b[r]!;
    for (let k = r + 1; k < n; k++) s -= h[r * n + k]! * b[k]!;
    b[r] = s / h[r * n + r]!;
  }
  return true;
}

const HN = new Float64Array(NP * NP);
const HW = new Float64Array(NP * NP);
const BN = new Float64Array(NP);
const EN = new Float64Array(NP);

/** Non-zero Jacobian columns of an east row (yaw, tx, D_e, D_old_e) and of a north row (yaw, ty, D_n, D_old_n). */
const IX = [0, 1, 3, 5];
const IY = [0, 2, 4, 6];

/** H += w e e^T and b += w e r for a Jacobian row e whose non-zero columns are `idx` (values in EN). */
function accumulate(idx: readonly number[], w: number, r: number): void {
  for (let a = 0; a < 4; a++) {
    const ia = idx[a]!;
    const wa = w * EN[ia]!;
    BN[ia] = BN[ia]! + wa * r;
    for (let b = 0; b < 4; b++) {
      const ib = idx[b]!;
      HN[ia * NP + ib] = HN[ia * NP + ib]! + wa * EN[ib]!;
    }
  }
}

/**
 * A Gaussian prior on the yaw from fixes that are no longer in the window (VIO continuity across an
 * outage): without it the first fixes after an outage set the heading alone, on a short baseline
 * where the drift rate and a rotation are not separable.
 */
export interface YawPrior {
  yaw_rad: number;
  var_rad2: number;
}

/**
 * The alignment with a VIO drift term: g_i = R(θ) a_i + t + D ds_i + D_old dsOld_i, with D, D_old
 * the drift rates (error per metre walked, ENU) after and before the kink, each with a zero-mean
 * Gaussian prior of SD `priorDriftH` per axis (vertical: one rate, prior `priorDriftV`). Gauss-Newton
 * from the closed-form yaw (three steps: the model is linear in t and D, nearly linear in θ near the
 * Procrustes solution). A phone's VIO drifts in a direction that wanders slowly (metres of error per
 * hundred metres walked); without D that drift reads as a rotation of the track on straight legs and
 * biases the heading by up to the drift rate in radians. `yawPrior`, when given, adds
 * (θ − θ_p)^2 / σ_p^2 to the cost.
 */
export function solveAlignmentDrift(
  inp: DriftInput,
  start: Alignment,
  priorDriftH: number,
  priorDriftV: number,
  withCovariance = true,
  yawPrior: YawPrior | null = null,
): DriftAlignment | null {
  const { n, ax, ay, az, gx, gy, gz, wh, wv, ds, dsOld } = inp;
  const x = [start.yaw_rad, start.tx, start.ty, 0, 0, 0, 0];
  const pH = 1 / (priorDriftH * priorDriftH);
  for (let it = 0; it < 3; it++) {
    HN.fill(0);
    BN.fill(0);
    const c = Math.cos(x[0]!), s = Math.sin(x[0]!);
    for (let i = 0; i < n; i++) {
      const w = wh[i]!;
      if (w === 0) continue;
      const bx = c * ax[i]! - s * ay[i]!;
      const by = s * ax[i]! + c * ay[i]!;
      const si = ds[i]!, so = dsOld[i]!;
      const rx = gx[i]! - (bx + x[1]! + x[3]! * si + x[5]! * so);
      const ry = gy[i]! - (by + x[2]! + x[4]! * si + x[6]! * so);
      // Jacobian rows of the model: x: [-by, 1, 0, si, 0, so, 0], y: [bx, 0, 1, 0, si, 0, so].
      EN[0] = -by; EN[1] = 1; EN[2] = 0; EN[3] = si; EN[4] = 0; EN[5] = so; EN[6] = 0;
      accumulate(IX, w, rx);
      EN[0] = bx; EN[1] = 0; EN[2] = 1; EN[3] = 0; EN[4] = si; EN[5] = 0; EN[6] = so;
      accumulate(IY, w, ry);
    }
    if (yawPrior && yawPrior.var_rad2 > 0) {
      const py = 1 / yawPrior.var_rad2;
      HN[0] = HN[0]! + py;
      BN[0] = BN[0]! + py * Math.atan2(Math.sin(yawPrior.yaw_rad - x[0]!), Math.cos(yawPrior.yaw_rad - x[0]!));
    }
    for (let k = 3; k < NP; k++) {
      HN[k * NP + k] = HN[k * NP + k]! + pH;
      BN[k] = BN[k]! - pH * x[k]!;
    }
    HW.set(HN);
    if (!solveLinear(HW, BN, NP)) return null;
    for (let k = 0; k < NP; k++) x[k] = x[k]! + BN[k]!;
  }
  const cov = new Float64Array(NP * NP);
  for (let k = 0; k < (withCovariance ? NP : 0); k++) {
    HW.set(HN);
    BN.fill(0);
    BN[k] = 1;
    if (!solveLinear(HW, BN, NP)) return null;
    for (let r = 0; r < NP; r++) cov[r * NP + k] = BN[r]!;
  }
  // Vertical: (tz, dz) by weighted linear least squares with the prior on dz.
  let s00 = 0, s01 = 0, s11 = 1 / (priorDriftV * priorDriftV), r0 = 0, r1 = 0;
  for (let i = 0; i < n; i++) {
    const w = wv[i]!;
    const si = ds[i]! + dsOld[i]!;
    const v = gz[i]! - az[i]!;
    s00 += w;
    s01 += w * si;
    s11 += w * si * si;
    r0 += w * v;
    r1 += w * si * v;
  }
  const det = s00 * s11 - s01 * s01;
  let tz = start.tz, dz = 0, varTz = Infinity, varDz = Infinity, covTzDz = 0;
  if (det > 0) {
    tz = (s11 * r0 - s01 * r1) / det;
    dz = (s00 * r1 - s01 * r0) / det;
    varTz = s11 / det;
    varDz = s00 / det;
    covTzDz = -s01 / det;
  }
  const [yaw, tx, ty, dx, dy, ox, oy] = x as [number, number, number, number, number, number, number];
  const c = Math.cos(yaw), s = Math.sin(yaw);
  let chi2 = 0;
  for (let i = 0; i < n; i++) {
    const si = ds[i]!, so = dsOld[i]!;
    const rx = gx[i]! - (c * ax[i]! - s * ay[i]! + tx + dx * si + ox * so);
    const ry = gy[i]! - (s * ax[i]! + c * ay[i]! + ty + dy * si + oy * so);
    const rz = gz[i]! - (az[i]! + tz + dz * (si + so));
    chi2 += wh[i]! * (rx * rx + ry * ry) + wv[i]! * rz * rz;
  }
  return { yaw_rad: yaw, tx, ty, tz, dx, dy, dz, cov, varTz, varDz, covTzDz, chi2 };
}
