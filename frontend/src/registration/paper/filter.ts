/**
 * The paper's accuracy weight and weighted moving means (sections 3.2.2 and 3.2.3, eqs. 22-26).
 * Latitudes/longitudes in degrees, altitudes and accuracies in metres.
 */

/** The smallest hAcc of the receiver in RTK Fix (section 3.2.2): 14 mm. */
export const HACC_MIN_M = 0.014;

/** Eq. (22): w_i = (hAccMin / max(a_i, hAccMin))^2. */
export function accuracyWeight(a_m: number, hAccMin_m = HACC_MIN_M): number {
  const r = hAccMin_m / Math.max(a_m, hAccMin_m);
  return r * r;
}

/** Eq. (23) (and (26) for altitudes): the weighted mean Σ w_i v_i / Σ w_i. */
export function weightedMean(values: readonly number[], weights: readonly number[]): number {
  let sw = 0;
  let swv = 0;
  for (let i = 0; i < values.length; i++) {
    sw += weights[i]!;
    swv += weights[i]! * values[i]!;
  }
  return swv / sw;
}

/** The shift of eq. (24): λ' = (λ + 360) % 360 − 180, which moves the antimeridian to 0. */
export function shiftLongitude_deg(lon_deg: number): number {
  return ((lon_deg + 360) % 360) - 180;
}

/**
 * Eqs. (24), (25): the weighted mean longitude. When the newest sample is in the Pacific hemisphere
 * (|λ_n| >= 90), every longitude is shifted first and the mean shifted back, so the discontinuity
 * at 180 degrees stays far away.
 */
export function weightedMeanLongitude_deg(lons_deg: readonly number[], weights: readonly number[]): number {
  const n = lons_deg.length;
  const pacific = Math.abs(lons_deg[n - 1]!) >= 90;
  if (!pacific) return weightedMean(lons_deg, weights);
  const shifted = lons_deg.map(shiftLongitude_deg);
  return shiftLongitude_deg(weightedMean(shifted, weights));
}
