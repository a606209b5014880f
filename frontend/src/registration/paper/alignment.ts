/**
 * The paper's azimuth-accuracy analysis (section 3.2.1, eqs. 11-21): the angle uncertainty of a
 * bearing between two uncertain positions, the alignment distance it needs, and the optimal
 * alignment distance of the moving-mean azimuth filter. Percentages are plain numbers (0.8 means
 * 0.8 %), lengths metres, speeds m/s, times seconds, angles degrees.
 */

const DEG = Math.PI / 180;

/**
 * Eq. (11): the angle uncertainty ±α of a bearing from two points d apart with accuracy radii a and b.
 * The paper prints α = atan(d / (a + b)); its Table 1 and eq. (12) (tan α = e / D) use the
 * reciprocal, α = atan((a + b) / d), which is what is implemented.
 */
export function bearingUncertainty_deg(d_m: number, a_m: number, b_m: number): number {
  return Math.atan((a_m + b_m) / d_m) / DEG;
}

/** Eq. (12): the minimum GNSS-only alignment distance for an alignment error e at distance D: d_gps = D (a + b) / e. */
export function minAlignmentDistanceGnss_m(D_m: number, e_m: number, a_m: number, b_m: number): number {
  return (D_m * (a_m + b_m)) / e_m;
}

/**
 * Eq. (13), with the VIO drift added at the far end (b = a + d h%/100):
 *   d = 2a / ((e% − h%) / 100); negative when e% <= h% (no distance achieves that accuracy).
 */
export function alignmentDistance_m(a_m: number, ePct: number, hPct: number): number {
  return (2 * a_m) / ((ePct - hPct) / 100);
}

/** Eq. (13), the other way: the relative alignment error of one bearing over d, e% = (200 a + d h%) / d. */
export function alignmentErrorPct(d_m: number, a_m: number, hPct: number): number {
  return (200 * a_m + d_m * hPct) / d_m;
}

/** Eq. (14): the error of the moving mean of n = vT/d bearings, ē% = (200 a + d h%) / sqrt(d v T). */
export function meanAlignmentErrorPct(d_m: number, a_m: number, hPct: number, v_mps: number, T_s: number): number {
  return (200 * a_m + d_m * hPct) / Math.sqrt(d_m * v_mps * T_s);
}

/** Eq. (17): ∂ē%/∂d = h% / sqrt(vTd) − (200a + d h%) vT / (2 sqrt(vTd)^3). */
export function meanAlignmentErrorSlope(d_m: number, a_m: number, hPct: number, v_mps: number, T_s: number): number {
  const s = Math.sqrt(v_mps * T_s * d_m);
  return hPct / s - ((200 * a_m + d_m * hPct) * v_mps * T_s) / (2 * s * s * s);
}

/** Eqs. (15), (18), (19): the alignment distance that minimises ē%, d* = 200 a / h%. */
export function optimalAlignmentDistance_m(a_m: number, hPct: number): number {
  return (200 * a_m) / hPct;
}

/** Eqs. (16), (20): the minimum mean error ē*% = 100 · 4a / sqrt(v T d*). */
export function optimalMeanAlignmentErrorPct(a_m: number, v_mps: number, T_s: number, dStar_m: number): number {
  return (100 * 4 * a_m) / Math.sqrt(v_mps * T_s * dStar_m);
}

/**
 * Section 3.2.1 (before eq. 21): the distance tolerance Δd = 2 (a + h) with the drift h = h% d* / 100
 * over the alignment distance.
 */
export function distanceTolerance_m(a_m: number, hPct: number, dStar_m: number): number {
  return 2 * (a_m + (hPct * dStar_m) / 100);
}
