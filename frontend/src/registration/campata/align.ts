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
