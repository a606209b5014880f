/**
 * Types shared by the registration estimators: what they are fed, what they return per XR frame,
 * and the reason codes of their gates. Pure data, no behaviour.
 *
 * Frames: XR is the WebXR reference space (right-handed, y up, -z forward); ENU is East-North-Up at
 * a stated origin. The XR->ENU rotation is a yaw about the vertical composed with the fixed axis
 * swap that takes XR's y-up to ENU's z-up (see math.ts).
 */
import type { FixRecord, Quat, ResetRecord, XrRecord } from '../session/types.ts';

export type { FixRecord, Quat, ResetRecord, XrRecord };

/** uninitialized -> aligning -> rtk <-> vio-only (and back to aligning after a reset without a bridge). */
export type RegistrationMode = 'uninitialized' | 'aligning' | 'rtk' | 'vio-only';

/** The traffic light shown to the inspector. */
export type Indicator = 'green' | 'yellow' | 'red';

/** Why a sample was not used. */
export type RejectReason =
  /** NaN, infinite, out of range, zero quaternion, missing accuracy. */
  | 'invalid'
  /** Earlier than the previous sample of the same stream. */
  | 'out-of-order'
  /** Older than the estimator's history (no VIO pose to match it to). */
  | 'stale'
  /** Reported accuracy worse than the gate (or a fix type that is not a position). */
  | 'too-inaccurate'
  /** No XR pose yet, so nothing to match the fix to. */
  | 'no-vio'
  /** The paper's travelled-distance check |d_g - d_l| > Δd (eq. 1 against eq. 2). */
  | 'distance-mismatch'
  /** Residual against the VIO-predicted track too large for the reported accuracy. */
  | 'residual-outlier'
  /** Held back until more fixes agree (after an outage, or while a suspected lie is tested). */
  | 'pending';

export interface FeedResult {
  accepted: boolean;
  reason?: RejectReason;
  detail?: string;
}

export const ACCEPTED: FeedResult = Object.freeze({ accepted: true });

export function rejected(reason: RejectReason, detail?: string): FeedResult {
  return detail === undefined ? { accepted: false, reason } : { accepted: false, reason, detail };
}

/** The transform from the XR reference space to ENU at `origin`. */
export interface XrToEnuTransform {
  /** ENU origin: WGS-84 degrees, metres above mean sea level (alt) and above the ellipsoid. */
  origin: { lat: number; lon: number; alt: number; alt_ellipsoid: number };
  /** Counter-clockwise rotation about ENU up applied after the axis swap, degrees. The XR -z axis then points at bearing -yaw (clockwise from North). */
  yaw_xrToEnu_deg: number;
  /** Rotation XR -> ENU as a quaternion (x, y, z, w). */
  q_xrToEnu: Quat;
  /** Position of the XR origin in ENU, metres. */
  t_xrOriginInEnu_m: [number, number, number];
  /** 4x4 column-major homogeneous matrix taking XR points to ENU points (three.js Matrix4.fromArray order). */
  matrix_xrToEnu: number[];
}

export interface GeoPose {
  lat: number;
  lon: number;
  /** Metres above mean sea level. */
  alt: number;
  /** Rotation from the viewer's space (WebXR viewer axes) to ENU at the viewer. */
  q_viewerToEnu: Quat;
}

/** Estimate for the latest XR frame. `pose` and `xrToEnu` are null until registered, never NaN. */
export interface RegistrationOutput {
  t: number;
  mode: RegistrationMode;
  registered: boolean;
  pose: GeoPose | null;
  xrToEnu: XrToEnuTransform | null;
  /** 1-sigma horizontal radial position uncertainty of the viewer, metres (same meaning as hAcc); null until registered. */
  sigma_pos_m: number | null;
  /** 1-sigma vertical uncertainty, metres; null until registered. */
  sigma_alt_m: number | null;
  /** 1-sigma heading (yaw) uncertainty, degrees; null until registered. */
  sigma_heading_deg: number | null;
  indicator: Indicator;
  /** Why the indicator has its colour (or why there is no estimate yet). */
  reason: string;
  /** Latency between the GNSS epoch and its arrival used for matching, seconds. */
  latency_s: number;
}

/** One manager per estimator; fed samples in time order, asked for the estimate at the latest XR frame. */
export interface RegistrationEstimator {
  readonly name: 'paper' | 'campata';
  readonly mode: RegistrationMode;
  feedXr(record: XrRecord): FeedResult;
  feedFix(record: FixRecord): FeedResult;
  feedReset(record: ResetRecord): FeedResult;
  /** The estimate at the latest accepted XR frame. */
  output(): RegistrationOutput;
}
