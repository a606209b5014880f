/**
 * Pieces both estimators share: sample gates for XR poses and fixes, the time gate of each stream,
 * the geoid-undulation tracker
 * (fixes carry MSL and ellipsoidal heights; ENU frames need the latter), and the builder of the
 * per-frame output from a yaw and a translation.
 */
import type { FixRecord, Quat, XrRecord } from '../session/types.ts';
import type { FeedResult, GeoPose, Indicator, RegistrationMode, RegistrationOutput, XrToEnuTransform } from './types.ts';
import { rejected } from './types.ts';
import { matrixFromQuatTranslation, qMul, qNormalize, qXrToEnu } from './math.ts';

/** XR reference spaces are local: a pose further than this from the origin is corrupt, metres. */
export const MAX_XR_EXTENT_M = 1e5;
/** Heights a fix can have (the Dead Sea shore to above airliners; geoid and ellipsoid differ by ±110 m), metres. */
const MIN_HEIGHT_M = -1000;
const MAX_HEIGHT_M = 20000;

function finite(...v: number[]): boolean {
  for (const x of v) if (!Number.isFinite(x)) return false;
  return true;
}

/** Gate an XR pose: finite, unit-able quaternion (its time is the stream clock's, {@link StreamClock}). */
export function gateXr(r: XrRecord): FeedResult | null {
  const p = r.position;
  const q = r.orientation;
  if (!p || !q || !finite(r.t, p.x, p.y, p.z, q.x, q.y, q.z, q.w)) return rejected('invalid', 'non-finite XR pose');
  if (Math.max(Math.abs(p.x), Math.abs(p.y), Math.abs(p.z)) > MAX_XR_EXTENT_M) return rejected('invalid', `XR position ${Math.hypot(p.x, p.y, p.z).toExponential(2)} m from the origin`);
  const n = Math.hypot(q.x, q.y, q.z, q.w);
  if (n < 0.5 || n > 1.5) return rejected('invalid', `orientation is not a rotation (|q| = ${n.toFixed(3)})`);
  return null;
}

/**
 * The time gate of one sample stream (XR poses, or fixes). A sample earlier than the stream's latest
 * is refused. A jump ahead by more than `maxJump_s` is taken only once `confirm` samples in a row
 * carry on from it (as after the page was paused); until then it is refused as a corrupt timestamp.
 * A refused sample does not move the clock, so one bad timestamp cannot lock the stream out.
 */
export class StreamClock {
  private t = -Infinity;
  private jumped = 0;
  private jumpedT = -Infinity;

  constructor(
    private readonly what: string,
    private readonly maxJump_s = 10,
    private readonly confirm = 5,
  ) {}

  /** Time of the latest sample taken, seconds (−Infinity before the first). */
  get last(): number {
    return this.t;
  }

  /** Take a sample at `t` (null: the clock is now at `t`), or say why not. */
  take(t: number): FeedResult | null {
    if (t < this.t) return rejected('out-of-order', `${this.what} at t=${t} s before the previous one at ${this.t} s`);
    if (Number.isFinite(this.t) && t - this.t > this.maxJump_s) {
      this.jumped = this.jumped > 0 && t >= this.jumpedT ? this.jumped + 1 : 1;
      this.jumpedT = t;
      if (this.jumped < this.confirm) {
        return rejected('invalid', `${this.what} at t=${t} s, ${(t - this.t).toFixed(1)} s after the previous one: taken once ${this.confirm} in a row carry on from it`);
      }
    }
    this.jumped = 0;
    this.t = t;
    return null;
  }
}

/**
 * Gate a fix against the XR clock it shares: a fix needs XR poses to be matched to, and one that
 * arrives more than `maxAhead_s` after the latest pose has none (or a corrupt timestamp).
 */
export function gateFixAgainstXr(r: FixRecord, lastXrT: number, maxAhead_s = 5): FeedResult | null {
  if (!Number.isFinite(lastXrT)) return rejected('no-vio', 'no XR pose yet');
  if (r.t - lastXrT > maxAhead_s) return rejected('no-vio', `fix at t=${r.t} s, ${(r.t - lastXrT).toFixed(1)} s after the latest XR pose`);
  return null;
}

/** Gate a fix's numbers: finite latitude/longitude in range, finite or absent heights and accuracies. */
export function gateFixNumbers(r: FixRecord): FeedResult | null {
  if (!finite(r.t, r.lat, r.lon) || Math.abs(r.lat) > 90 || Math.abs(r.lon) > 180) return rejected('invalid', 'latitude/longitude missing or out of range');
  for (const [k, v] of [['alt', r.alt], ['alt_ellipsoid', r.alt_ellipsoid], ['hacc', r.hacc], ['vacc', r.vacc]] as const) {
    if (v !== null && v !== undefined && !Number.isFinite(v)) return rejected('invalid', `${k} is not a finite number`);
  }
  for (const [k, v] of [['alt', r.alt], ['alt_ellipsoid', r.alt_ellipsoid]] as const) {
    if (v !== null && v !== undefined && (v < MIN_HEIGHT_M || v > MAX_HEIGHT_M)) return rejected('invalid', `${k} ${v} m is not a height on Earth`);
  }
  if (r.hacc !== null && r.hacc !== undefined && r.hacc < 0) return rejected('invalid', 'negative hacc');
  if (r.fix === 'none') return rejected('too-inaccurate', 'receiver reports no fix');
  if (r.hacc === null || r.hacc === undefined) return rejected('too-inaccurate', 'fix without horizontal accuracy');
  return null;
}

/** Geoid undulation N = h_ellipsoid − h_msl from the fixes that carry both (constant over a site). */
export class UndulationTracker {
  private n_m: number | null;
  constructor(initial_m: number | null = null) {
    this.n_m = initial_m;
  }
  update(r: FixRecord): void {
    if (r.alt !== null && r.alt_ellipsoid !== null && r.alt_ellipsoid !== undefined && Number.isFinite(r.alt) && Number.isFinite(r.alt_ellipsoid)) {
      this.n_m = r.alt_ellipsoid - r.alt;
    }
  }
  get undulation_m(): number {
    return this.n_m ?? 0;
  }
  /** MSL altitude of a fix, derived from the ellipsoidal one when only that is given. */
  mslOf(r: FixRecord): number | null {
    if (r.alt !== null && Number.isFinite(r.alt)) return r.alt;
    if (r.alt_ellipsoid !== null && r.alt_ellipsoid !== undefined && Number.isFinite(r.alt_ellipsoid)) return r.alt_ellipsoid - this.undulation_m;
    return null;
  }
}

/** Build the XR->ENU transform record from an origin, yaw (ccw about up, deg) and the XR origin's ENU position. */
export function makeTransform(
  origin: { lat: number; lon: number; alt: number; alt_ellipsoid: number },
  yaw_xrToEnu_deg: number,
  t_xrOriginInEnu_m: [number, number, number],
): XrToEnuTransform {
  const q = qXrToEnu(yaw_xrToEnu_deg);
  return {
    origin,
    yaw_xrToEnu_deg,
    q_xrToEnu: q,
    t_xrOriginInEnu_m,
    matrix_xrToEnu: matrixFromQuatTranslation(q, t_xrOriginInEnu_m),
  };
}

/** q_viewerToEnu = q_xrToEnu(yaw) * q_viewerToXr. */
export function viewerToEnu(yaw_xrToEnu_deg: number, q_viewerToXr: Quat): Quat {
  return qNormalize(qMul(qXrToEnu(yaw_xrToEnu_deg), q_viewerToXr));
}

/** The output before registration: no pose, a reason, red. */
export function notYet(t: number, mode: RegistrationMode, reason: string, latency_s: number): RegistrationOutput {
  return {
    t,
    mode,
    registered: false,
    pose: null,
    xrToEnu: null,
    sigma_pos_m: null,
    sigma_alt_m: null,
    sigma_heading_deg: null,
    indicator: 'red',
    reason,
    latency_s,
  };
}

export function registeredOutput(
  t: number,
  mode: RegistrationMode,
  pose: GeoPose,
  xrToEnu: XrToEnuTransform,
  sigma_pos_m: number,
  sigma_alt_m: number,
  sigma_heading_deg: number,
  indicator: Indicator,
  reason: string,
  latency_s: number,
): RegistrationOutput {
  return { t, mode, registered: true, pose, xrToEnu, sigma_pos_m, sigma_alt_m, sigma_heading_deg, indicator, reason, latency_s };
}
