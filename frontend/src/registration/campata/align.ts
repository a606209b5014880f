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

/** Input extension for the drift-aware solve: σ_i = s_i − s_ref, distance walked relative to the reference fix (<= 0), metres. */
export interface DriftInput extends AlignmentInput {
  ds: Float64Array;
}

export function allocDriftInput(capacity: number): DriftInput {
  return { ...allocAlignmentInput(capacity), ds: new Float64Array(capacity) };
}

export interface DriftAlignment {
  yaw_rad: number;
  tx: number;
  ty: number;
  tz: number;
  /** VIO drift rate in ENU (metres of error per metre walked). */
  dx: number;
  dy: number;
  dz: number;
  /** Covariance of (yaw, tx, ty, dx, dy), row-major 5x5 (zeros when not asked for). */
  cov: Float64Array;
  /** Variances of (tz, dz) and their covariance. */
  varTz: number;
  varDz: number;
  covTzDz: number;
  chi2: number;
}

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

const H5 = new Float64Array(25);
const HW = new Float64Array(25);
const B5 = new Float64Array(5);
const E5 = new Float64Array(5);

/**
 * The alignment with a linear VIO drift term: g_i = R(θ) a_i + t + D σ_i, D the drift rate (error
 * per metre walked, ENU) with a zero-mean Gaussian prior of SD `priorDriftH` / `priorDriftV`.
 * Gauss-Newton from the closed-form yaw (three steps: the model is linear in t and D, nearly linear
 * in θ near the Procrustes solution). The VIO of a phone drifts in a direction that wanders slowly
 * (metres of error per hundred metres walked); without D that drift reads as a rotation of the
 * track on straight legs and biases the heading by up to the drift rate in radians.
 */
export function solveAlignmentDrift(inp: DriftInput, start: Alignment, priorDriftH: number, priorDriftV: number, withCovariance = true): DriftAlignment | null {
  const { n, ax, ay, az, gx, gy, gz, wh, wv, ds } = inp;
  let yaw = start.yaw_rad, tx = start.tx, ty = start.ty, dx = 0, dy = 0;
  const pH = 1 / (priorDriftH * priorDriftH);
  for (let it = 0; it < 3; it++) {
    H5.fill(0);
    B5.fill(0);
    const c = Math.cos(yaw), s = Math.sin(yaw);
    for (let i = 0; i < n; i++) {
      const w = wh[i]!;
      if (w === 0) continue;
      const bx = c * ax[i]! - s * ay[i]!;
      const by = s * ax[i]! + c * ay[i]!;
      const si = ds[i]!;
      const rx = gx[i]! - (bx + tx + dx * si);
      const ry = gy[i]! - (by + ty + dy * si);
      // Rows of the Jacobian of the model: x: [-by, 1, 0, si, 0], y: [bx, 0, 1, 0, si].
      E5[0] = -by; E5[1] = 1; E5[2] = 0; E5[3] = si; E5[4] = 0;
      for (let a = 0; a < 5; a++) {
        const ea = E5[a]!;
        if (ea === 0) continue;
        B5[a] = B5[a]! + w * ea * rx;
        for (let b = 0; b < 5; b++) H5[a * 5 + b] = H5[a * 5 + b]! + w * ea * E5[b]!;
      }
      E5[0] = bx; E5[1] = 0; E5[2] = 1; E5[3] = 0; E5[4] = si;
      for (let a = 0; a < 5; a++) {
        const ea = E5[a]!;
        if (ea === 0) continue;
        B5[a] = B5[a]! + w * ea * ry;
        for (let b = 0; b < 5; b++) H5[a * 5 + b] = H5[a * 5 + b]! + w * ea * E5[b]!;
      }
    }
    H5[18] = H5[18]! + pH;
    H5[24] = H5[24]! + pH;
    B5[3] = B5[3]! - pH * dx;
    B5[4] = B5[4]! - pH * dy;
    HW.set(H5);
    if (!solveLinear(HW, B5, 5)) return null;
    yaw += B5[0]!;
    tx += B5[1]!;
    ty += B5[2]!;
    dx += B5[3]!;
    dy += B5[4]!;
  }
  // Covariance = H^-1 at the solution (H from the last step is close enough).
  const cov = new Float64Array(25);
  for (let k = 0; k < (withCovariance ? 5 : 0); k++) {
    HW.set(H5);
    B5.fill(0);
    B5[k] = 1;
    if (!solveLinear(HW, B5, 5)) return null;
    for (let r = 0; r < 5; r++) cov[r * 5 + k] = B5[r]!;
  }
  // Vertical: (tz, dz) by weighted linear least squares with the prior on dz.
  let s00 = 0, s01 = 0, s11 = 1 / (priorDriftV * priorDriftV), r0 = 0, r1 = 0;
  for (let i = 0; i < n; i++) {
    const w = wv[i]!;
    const si = ds[i]!;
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
  const c = Math.cos(yaw), s = Math.sin(yaw);
  let chi2 = 0;
  for (let i = 0; i < n; i++) {
    const si = ds[i]!;
    const rx = gx[i]! - (c * ax[i]! - s * ay[i]! + tx + dx * si);
    const ry = gy[i]! - (s * ax[i]! + c * ay[i]! + ty + dy * si);
    const rz = gz[i]! - (az[i]! + tz + dz * si);
    chi2 += wh[i]! * (rx * rx + ry * ry) + wv[i]! * rz * rz;
  }
  return { yaw_rad: yaw, tx, ty, tz, dx, dy, dz, cov, varTz, varDz, covTzDz, chi2 };
}
