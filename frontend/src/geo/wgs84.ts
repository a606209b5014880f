/**
 * WGS-84 geodetic <-> ECEF <-> local ENU conversions.
 *
 * The registration engine works in a local East-North-Up frame tangent to the ellipsoid at a stated
 * origin; these functions take it to and from WGS-84 latitude/longitude/ellipsoidal height exactly
 * (no small-area approximation). Shared test vectors (tests/vectors/geodesy.json, from PROJ) pin the
 * results to those of the Python platform.
 *
 * Angles in degrees, lengths in metres, heights above the WGS-84 ellipsoid.
 */

/** WGS-84 semi-major axis, metres (NIMA TR8350.2, table 3.1). */
export const WGS84_A_M = 6378137.0;
/** WGS-84 flattening (NIMA TR8350.2, table 3.1). */
export const WGS84_F = 1 / 298.257223563;
/** First eccentricity squared, e^2 = f (2 - f). */
export const WGS84_E2 = WGS84_F * (2 - WGS84_F);
/** Semi-minor axis b = a (1 - f), metres. */
export const WGS84_B_M = WGS84_A_M * (1 - WGS84_F);
/** Second eccentricity squared, e'^2 = e^2 / (1 - e^2). */
const EP2 = WGS84_E2 / (1 - WGS84_E2);

const DEG = Math.PI / 180;

export interface Geodetic {
  lat_deg: number;
  lon_deg: number;
  h_ellipsoid_m: number;
}

/** Wrap a longitude to [-180, 180). */
export function wrapLongitude_deg(lon_deg: number): number {
  const w = ((((lon_deg + 180) % 360) + 360) % 360) - 180;
  return w;
}

/**
 * Geodetic to Earth-centred Earth-fixed coordinates.
 * x = (N + h) cos(lat) cos(lon), y = (N + h) cos(lat) sin(lon), z = (N (1 - e^2) + h) sin(lat),
 * with N = a / sqrt(1 - e^2 sin^2 lat) the prime-vertical radius (Hofmann-Wellenhof et al., GNSS, eq. 5.5).
 */
export function geodeticToEcef(lat_deg: number, lon_deg: number, h_ellipsoid_m: number, out: number[] = [0, 0, 0]): number[] {
  const phi = lat_deg * DEG;
  const lam = lon_deg * DEG;
  const sPhi = Math.sin(phi);
  const cPhi = Math.cos(phi);
  const n = WGS84_A_M / Math.sqrt(1 - WGS84_E2 * sPhi * sPhi);
  out[0] = (n + h_ellipsoid_m) * cPhi * Math.cos(lam);
  out[1] = (n + h_ellipsoid_m) * cPhi * Math.sin(lam);
  out[2] = (n * (1 - WGS84_E2) + h_ellipsoid_m) * sPhi;
  return out;
}

/**
 * ECEF to geodetic by Bowring's iteration on the parametric latitude (Bowring 1976, Survey Review
 * 23(181)), iterated to convergence (two or three steps reach 1e-12 rad anywhere on Earth); the height
 * uses h = p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2 lat), well conditioned at the poles too.
 */
export function ecefToGeodetic(x: number, y: number, z: number): Geodetic {
  const p = Math.hypot(x, y);
  const lam = Math.atan2(y, x);
  let beta = Math.atan2(z, (1 - WGS84_F) * p);
  let phi = 0;
  for (let i = 0; i < 6; i++) {
    const sB = Math.sin(beta);
    const cB = Math.cos(beta);
    phi = Math.atan2(z + EP2 * WGS84_B_M * sB * sB * sB, p - WGS84_E2 * WGS84_A_M * cB * cB * cB);
    const next = Math.atan2((1 - WGS84_F) * Math.sin(phi), Math.cos(phi));
    if (Math.abs(next - beta) < 1e-14) {
      beta = next;
      break;
    }
    beta = next;
  }
  const sPhi = Math.sin(phi);
  const h = p * Math.cos(phi) + z * sPhi - WGS84_A_M * Math.sqrt(1 - WGS84_E2 * sPhi * sPhi);
  return { lat_deg: phi / DEG, lon_deg: lam / DEG, h_ellipsoid_m: h };
}

/**
 * A local East-North-Up frame tangent to the ellipsoid at an origin. The rotation from ECEF to ENU is
 * the standard one (Hofmann-Wellenhof et al., GNSS, eq. 5.12):
 *   e = -sin(lon) dx + cos(lon) dy
 *   n = -sin(lat) cos(lon) dx - sin(lat) sin(lon) dy + cos(lat) dz
 *   u =  cos(lat) cos(lon) dx + cos(lat) sin(lon) dy + sin(lat) dz
 * Construction precomputes the origin and the rotation; conversions allocate nothing when given `out`.
 */
export class EnuFrame {
  readonly origin: Readonly<Geodetic>;
  private readonly o: number[];
  private readonly r: Float64Array;

  constructor(lat_deg: number, lon_deg: number, h_ellipsoid_m: number) {
    if (!Number.isFinite(lat_deg) || !Number.isFinite(lon_deg) || !Number.isFinite(h_ellipsoid_m) || Math.abs(lat_deg) > 90) {
      throw new RangeError(`invalid ENU origin (${lat_deg}, ${lon_deg}, ${h_ellipsoid_m})`);
    }
    this.origin = { lat_deg, lon_deg, h_ellipsoid_m };
    this.o = geodeticToEcef(lat_deg, lon_deg, h_ellipsoid_m);
    const sPhi = Math.sin(lat_deg * DEG);
    const cPhi = Math.cos(lat_deg * DEG);
    const sLam = Math.sin(lon_deg * DEG);
    const cLam = Math.cos(lon_deg * DEG);
    // Row-major rows: east, north, up.
    this.r = new Float64Array([-sLam, cLam, 0, -sPhi * cLam, -sPhi * sLam, cPhi, cPhi * cLam, cPhi * sLam, sPhi]);
  }

  /** Geodetic point to ENU metres in this frame. */
  fromGeodetic(lat_deg: number, lon_deg: number, h_ellipsoid_m: number, out: number[] = [0, 0, 0]): number[] {
    const ecef = geodeticToEcef(lat_deg, lon_deg, h_ellipsoid_m, out);
    const dx = ecef[0]! - this.o[0]!;
    const dy = ecef[1]! - this.o[1]!;
    const dz = ecef[2]! - this.o[2]!;
    const r = this.r;
    out[0] = r[0]! * dx + r[1]! * dy + r[2]! * dz;
    out[1] = r[3]! * dx + r[4]! * dy + r[5]! * dz;
    out[2] = r[6]! * dx + r[7]! * dy + r[8]! * dz;
    return out;
  }

  /** ENU metres in this frame to a geodetic point (exact inverse of fromGeodetic). */
  toGeodetic(e_m: number, n_m: number, u_m: number): Geodetic {
    const r = this.r;
    // ECEF offset = R^T [e n u].
    const dx = r[0]! * e_m + r[3]! * n_m + r[6]! * u_m;
    const dy = r[1]! * e_m + r[4]! * n_m + r[7]! * u_m;
    const dz = r[2]! * e_m + r[5]! * n_m + r[8]! * u_m;
    return ecefToGeodetic(this.o[0]! + dx, this.o[1]! + dy, this.o[2]! + dz);
  }
}

/** One-shot conversion of a geodetic point to ENU at an origin. */
export function geodeticToEnu(origin: Geodetic, point: Geodetic): number[] {
  return new EnuFrame(origin.lat_deg, origin.lon_deg, origin.h_ellipsoid_m).fromGeodetic(point.lat_deg, point.lon_deg, point.h_ellipsoid_m);
}

/** One-shot conversion of ENU metres at an origin to a geodetic point. */
export function enuToGeodetic(origin: Geodetic, enu_m: readonly number[]): Geodetic {
  return new EnuFrame(origin.lat_deg, origin.lon_deg, origin.h_ellipsoid_m).toGeodetic(enu_m[0]!, enu_m[1]!, enu_m[2]!);
}
