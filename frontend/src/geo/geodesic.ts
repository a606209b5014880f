/**
 * Geodesic distance and bearing on the WGS-84 ellipsoid (Karney 2013, "Algorithms for geodesics",
 * J. Geodesy 87:43-55), through GeographicLib's own JavaScript port (`geographiclib-geodesic`).
 * Used for proximity (which models are near the inspector) and for checks against the paper's
 * spherical bearing (eq. 4).
 */
import geographiclib from 'geographiclib-geodesic';

const wgs84 = geographiclib.Geodesic.WGS84;

export interface GeodesicInverse {
  /** Ellipsoidal distance, metres. */
  distance_m: number;
  /** Azimuth at the first point, degrees clockwise from true North in [0, 360). */
  initialBearing_deg: number;
  /** Azimuth at the second point, degrees clockwise from true North in [0, 360). */
  finalBearing_deg: number;
}

function normBearing(azi_deg: number): number {
  const b = ((azi_deg % 360) + 360) % 360;
  return b === 360 ? 0 : b;
}

/** Solve the inverse geodesic problem between two points (degrees). */
export function geodesicInverse(lat1_deg: number, lon1_deg: number, lat2_deg: number, lon2_deg: number): GeodesicInverse {
  for (const v of [lat1_deg, lon1_deg, lat2_deg, lon2_deg]) {
    if (!Number.isFinite(v)) throw new RangeError('geodesicInverse: non-finite coordinate');
  }
  const r = wgs84.Inverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg);
  return {
    distance_m: r.s12 ?? Number.NaN,
    initialBearing_deg: normBearing(r.azi1 ?? Number.NaN),
    finalBearing_deg: normBearing(r.azi2 ?? Number.NaN),
  };
}

/** Ellipsoidal distance between two points, metres. */
export function geodesicDistance_m(lat1_deg: number, lon1_deg: number, lat2_deg: number, lon2_deg: number): number {
  return geodesicInverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg).distance_m;
}

/** Initial bearing from the first point to the second, degrees clockwise from true North in [0, 360). */
export function geodesicBearing_deg(lat1_deg: number, lon1_deg: number, lat2_deg: number, lon2_deg: number): number {
  return geodesicInverse(lat1_deg, lon1_deg, lat2_deg, lon2_deg).initialBearing_deg;
}
