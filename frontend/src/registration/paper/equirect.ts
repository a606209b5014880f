/**
 * The paper's small-area geometry (section 3.2): the equirectangular projection and the distances
 * and bearings built on it. Each function cites its equation number in the paper ("An Automatic
 * Registration System Based on Augmented Reality to Enhance Civil Infrastructure Inspections").
 * Angles in degrees at the interface, radians inside the formulas; lengths in metres.
 *
 * This is the baseline's own method, kept apart from the exact geodesy in src/geo.
 */
import { WGS84_A_M, WGS84_E2 } from '../../geo/wgs84.ts';

const DEG = Math.PI / 180;

/**
 * "R as the radius of the Earth at the position to project" (text under eq. 3). The paper names a
 * single R; the reading most favourable to it is the Gaussian mean radius sqrt(M N) at that latitude
 * (M meridional, N prime-vertical radius of curvature), which halves the worst scale error of the
 * projection compared with any fixed global radius.
 */
export function earthRadiusAt_m(lat_deg: number): number {
  const s = Math.sin(lat_deg * DEG);
  const w2 = 1 - WGS84_E2 * s * s;
  const n = WGS84_A_M / Math.sqrt(w2);
  const m = (WGS84_A_M * (1 - WGS84_E2)) / (w2 * Math.sqrt(w2));
  return Math.sqrt(m * n);
}

/** Longitude difference wrapped to [-180, 180) degrees: the paper's antimeridian shift (eq. 24) applied to a difference. */
function dLon_deg(lon_deg: number, lon0_deg: number): number {
  return ((((lon_deg - lon0_deg + 180) % 360) + 360) % 360) - 180;
}

export interface PlaneXY {
  x_m: number;
  y_m: number;
}

/**
 * Eq. (2), forward projection (also eqs. 7, 8 for an object, with φ_st = φ_1):
 *   x = R (λ' − λ'_0) cos φ_1,  y = R (φ' − φ'_0).
 */
export function projectForward(lat_deg: number, lon_deg: number, lat0_deg: number, lon0_deg: number, lat1_deg: number, r_m: number): PlaneXY {
  return {
    x_m: r_m * dLon_deg(lon_deg, lon0_deg) * DEG * Math.cos(lat1_deg * DEG),
    y_m: r_m * (lat_deg - lat0_deg) * DEG,
  };
}

/**
 * Eq. (3), reverse projection:
 *   λ' = x / (R cos φ_1) + λ'_0,  φ' = y / R + φ'_0.
 * The longitude is wrapped back to [-180, 180).
 */
export function projectReverse(x_m: number, y_m: number, lat0_deg: number, lon0_deg: number, lat1_deg: number, r_m: number): { lat_deg: number; lon_deg: number } {
  const lon = x_m / (r_m * Math.cos(lat1_deg * DEG)) / DEG + lon0_deg;
  return { lat_deg: y_m / r_m / DEG + lat0_deg, lon_deg: dLon_deg(lon, 0) };
}

/**
 * Eqs. (5), (6): the geographic position of the local frame's origin from an observer whose global
 * (φ', λ') and local (x, y) coordinates are both known:
 *   λ'_0 = λ' − x / (R cos φ_1),  φ'_0 = φ' − y / R.
 */
export function originFromObserver(lat_deg: number, lon_deg: number, x_m: number, y_m: number, lat1_deg: number, r_m: number): { lat_deg: number; lon_deg: number } {
  const lon0 = lon_deg - x_m / (r_m * Math.cos(lat1_deg * DEG)) / DEG;
  return { lat_deg: lat_deg - y_m / r_m / DEG, lon_deg: dLon_deg(lon0, 0) };
}

/**
 * Eq. (10): the vertical coordinate of an object in the local frame, z = h'' − h'_0 + z_0, from its
 * altitude h'', the altitude h'_0 of the local frame's origin and that origin's height z_0 in local
 * coordinates.
 */
export function objectLocalHeight_m(hObject_m: number, hOrigin_m: number, zOrigin_m: number): number {
  return hObject_m - hOrigin_m + zOrigin_m;
}

/**
 * Eq. (9): distance between the user (φ', λ') and an object (φ'', λ'') through the forward
 * projection, d = R sqrt(((λ' − λ'') cos φ_st)^2 + (φ' − φ'')^2).
 */
export function projectedDistance_m(lat_deg: number, lon_deg: number, latObj_deg: number, lonObj_deg: number, latSt_deg: number, r_m: number): number {
  const dx = dLon_deg(lon_deg, lonObj_deg) * DEG * Math.cos(latSt_deg * DEG);
  const dy = (lat_deg - latObj_deg) * DEG;
  return r_m * Math.sqrt(dx * dx + dy * dy);
}

/**
 * Eq. (4): the great-circle initial bearing from P1 to P2, clockwise from North, in [0, 360):
 *   β = atan2(sin(Δλ) cos φ2, cos φ1 sin φ2 − sin φ1 cos φ2 cos Δλ).
 */
export function greatCircleBearing_deg(lat1_deg: number, lon1_deg: number, lat2_deg: number, lon2_deg: number): number {
  const p1 = lat1_deg * DEG;
  const p2 = lat2_deg * DEG;
  const dl = dLon_deg(lon2_deg, lon1_deg) * DEG;
  const b = Math.atan2(Math.sin(dl) * Math.cos(p2), Math.cos(p1) * Math.sin(p2) - Math.sin(p1) * Math.cos(p2) * Math.cos(dl)) / DEG;
  return ((b % 360) + 360) % 360;
}

/**
 * Eq. (1): the distance travelled from T_0 to T_n as the sum of the 3D distances between consecutive
 * samples, Σ sqrt((x_i − x_{i−1})^2 + (y_i − y_{i−1})^2 + (z_i − z_{i−1})^2). Points are [x, y, z].
 */
export function travelledDistance_m(points: readonly (readonly number[])[]): number {
  let d = 0;
  for (let i = 1; i < points.length; i++) {
    const a = points[i - 1]!;
    const b = points[i]!;
    d += Math.hypot(b[0]! - a[0]!, b[1]! - a[1]!, b[2]! - a[2]!);
  }
  return d;
}
