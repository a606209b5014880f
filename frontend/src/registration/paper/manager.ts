/**
 * The paper's registration method (section 3.2), faithfully, as the `paper` estimator: the baseline
 * the `campata` estimator is measured against. Fed XR poses and fixes in time order; gives the
 * device's geographic pose per XR frame.
 *
 * Method, in the paper's order:
 * 1. each fix is matched to the VIO position ΔT = 0.18 s earlier (section 3.2.4);
 * 2. from a start T_0, the distance travelled in both systems is summed (eq. 1; RTK positions
 *    projected with eq. 2); when the VIO chord reaches the alignment distance d* = 5 m (eq. 21) and
 *    the two distances agree within Δd = 0.12 m, one azimuth sample is taken: the great-circle
 *    bearing β of T_0 -> T_n (eq. 4) minus the VIO direction β'; T_0 then moves to T_n (on a
 *    mismatch too, as the paper says);
 * 3. the azimuth samples of the last T seconds (T >= 120 s, eq. 21) are averaged as unit vectors
 *    (section 3.2.1);
 * 4. each fix gives, through the current azimuth, the position of the local frame's origin
 *    (eqs. 5, 6, and 10 for the height); these are filtered by the weighted moving means of eqs.
 *    22-26;
 * 5. the state chart (Figure 6): RTK mode while the weighted mean accuracy is at most 3 cm, else VIO
 *    mode, where the origin stays at the last position computed from accurate samples;
 * 6. when the observer is farther than a threshold from the local frame's origin, the origin moves to
 *    the observer (reverse projection, eq. 3), so the equirectangular distortion stays small.
 *
 * Choices the paper leaves open, each taken in the reading most favourable to it:
 * - latency: the VIO position at exactly t_fix − ΔT, interpolated between frames (the paper matches
 *   to the last sample of a buffer);
 * - azimuth segments only between fixes of RTK-Fix accuracy (hAcc <= 3 cm); other fixes neither end
 *   nor break a segment;
 * - eq. 1 is summed over the latency-matched VIO positions at the fixes (not every 60 Hz frame, whose
 *   jitter would inflate the sum), and the RTK distance over the same epochs in 3D (eq. 2 plus the
 *   altitude difference), so like is compared with like;
 * - the position moving mean (eqs. 23-26) is taken over the origin implied by each fix, not over the
 *   raw fixes of a moving device (which would lag behind the walker), over a window of
 *   `positionWindow_s`; origins are recomputed with the current azimuth, so an azimuth update does not
 *   leave stale origins in the mean;
 * - the azimuth mean window is the last T seconds of samples, so standing still keeps the last mean
 *   instead of emptying the filter;
 * - in VIO mode the azimuth and the origin are frozen and holograms follow VIO alone;
 * - a tracking reset restarts the alignment (the paper has no answer to it).
 * The paper's equirectangular projection is used for every geographic step (src/registration/paper/equirect.ts).
 */
import type { FixRecord, ResetRecord, XrRecord } from '../../session/types.ts';
import type { FeedResult, RegistrationEstimator, RegistrationMode, RegistrationOutput } from '../types.ts';
import { ACCEPTED, rejected } from '../types.ts';
import { DEG, wrapPi, xrToLevel } from '../math.ts';
import { VioTrack } from '../track.ts';
import { StreamClock, UndulationTracker, gateFixAgainstXr, gateFixNumbers, gateXr, makeTransform, notYet, registeredOutput, viewerToEnu } from '../common.ts';
import { earthRadiusAt_m, greatCircleBearing_deg, originFromObserver, projectForward, projectReverse } from './equirect.ts';
import { HACC_MIN_M, accuracyWeight, weightedMean, weightedMeanLongitude_deg } from './filter.ts';
import { bearingUncertainty_deg } from './alignment.ts';

export interface PaperOptions {
  /** RTK-to-VIO latency ΔT, seconds (section 3.2.4). Default 0.18. */
  latency_s: number;
  /** Alignment distance d*, metres (eq. 21). Default 5. */
  alignmentDistance_m: number;
  /** Distance tolerance Δd, metres (eq. 21). Default 0.12. */
  distanceTolerance_m: number;
  /** Azimuth filter window T, seconds (eq. 21 asks T >= 120; 180 measured best of 120/180/300 on the open-sky benchmark). Default 180. */
  azimuthWindow_s: number;
  /** RTK accuracy threshold on the weighted accuracy, metres (section 3.2). Default 0.03. */
  rtkThreshold_m: number;
  /** hAccMin of eq. 22, metres. Default 0.014. */
  hAccMin_m: number;
  /** Window of the position moving mean, seconds (open in the paper; 2 measured best of 1/2/3/10/30: GNSS errors are correlated for a minute, so a longer mean only adds VIO drift). Default 2. */
  positionWindow_s: number;
  /** Re-origin distance: the local frame moves to the observer beyond it, metres (open in the paper). Default 10. */
  reoriginDistance_m: number;
  /** VIO drift h% of distance travelled (section 3.2.1). Default 0.8. */
  driftPct: number;
  /** Azimuth samples for a green indicator ("n > 10", section 3.2.1). Default 10. */
  greenSamples: number;
}

export const PAPER_DEFAULTS: Readonly<PaperOptions> = Object.freeze({
  latency_s: 0.18,
  alignmentDistance_m: 5,
  distanceTolerance_m: 0.12,
  azimuthWindow_s: 180,
  rtkThreshold_m: 0.03,
  hAccMin_m: HACC_MIN_M,
  positionWindow_s: 2,
  reoriginDistance_m: 10,
  driftPct: 0.8,
  greenSamples: 10,
});

interface StoredFix {
  t: number;
  lat: number;
  lon: number;
  alt: number;
  hacc: number;
  w: number;
  /** Matched VIO position in the level frame (x, y horizontal, z up). */
  p: number[];
}

interface SegmentStart {
  fix: StoredFix;
  localSum_m: number;
  globalSum_m: number;
  lastLocal: number[];
  lastGlobal: number[];
}

interface AzimuthSample {
  t: number;
  /** ccw yaw of the level frame to ENU, radians. */
  yaw_rad: number;
  alpha_deg: number;
}

export class PaperRegistration implements RegistrationEstimator {
  readonly name = 'paper' as const;
  readonly options: Readonly<PaperOptions>;
  private track = new VioTrack();
  private undulation: UndulationTracker;
  private lastXr: XrRecord | null = null;
  private readonly xrClock = new StreamClock('XR pose');
  private readonly fixClock = new StreamClock('fix', 3600);
  private fixes: StoredFix[] = [];
  private segment: SegmentStart | null = null;
  private azimuths: AzimuthSample[] = [];
  private yaw_rad: number | null = null;
  /** Projection centre: geographic origin of the local frame and the level-frame point that maps to it. */
  private origin: { lat: number; lon: number; alt: number } | null = null;
  private centre: number[] = [0, 0, 0];
  private accuracy_m = Infinity;
  private _mode: RegistrationMode = 'uninitialized';
  private distAtLastAccurate_m = 0;
  private accuracyAtLastAccurate_m = 0;
  private readonly scratch = [0, 0, 0, 0];

  constructor(options: Partial<PaperOptions> = {}, geoidUndulation_m: number | null = null) {
    this.options = { ...PAPER_DEFAULTS, ...options };
    this.undulation = new UndulationTracker(geoidUndulation_m);
  }

  get mode(): RegistrationMode {
    return this._mode;
  }

  feedXr(r: XrRecord): FeedResult {
    const g = gateXr(r) ?? this.xrClock.take(r.t);
    if (g) return g;
    this.lastXr = r;
    this.track.push(r.t, r.position.x, r.position.y, r.position.z);
    this.track.trimBefore(r.t - 5);
    if (this.origin && this.yaw_rad !== null) this.maybeReorigin();
    return ACCEPTED;
  }

  feedReset(r: ResetRecord): FeedResult {
    if (!Number.isFinite(r.t)) return rejected('invalid', 'non-finite reset time');
    // The paper has no answer to a tracking reset: start the alignment again.
    this.track.clear();
    this.fixes = [];
    this.segment = null;
    this.azimuths = [];
    this.yaw_rad = null;
    this.origin = null;
    this.lastXr = null;
    this._mode = 'aligning';
    return ACCEPTED;
  }

  feedFix(r: FixRecord): FeedResult {
    const g = gateFixNumbers(r) ?? gateFixAgainstXr(r, this.xrClock.last) ?? this.fixClock.take(r.t);
    if (g) return g;
    this.undulation.update(r);
    const alt = this.undulation.mslOf(r);
    if (alt === null) return rejected('invalid', 'fix without altitude');
    if (this.track.length === 0) return rejected('no-vio', 'no XR pose yet');
    // Section 3.2.4: match the fix to the VIO sample ΔT earlier.
    const s = this.scratch;
    if (!this.track.at(r.t - this.options.latency_s, s)) return rejected('stale', 'no VIO pose at the fix epoch');
    const p = xrToLevel({ x: s[0]!, y: s[1]!, z: s[2]! });
    const hacc = r.hacc as number;
    const fix: StoredFix = { t: r.t, lat: r.lat, lon: r.lon, alt, hacc, w: accuracyWeight(hacc, this.options.hAccMin_m), p };
    if (this._mode === 'uninitialized') this._mode = 'aligning';
    this.fixes.push(fix);
    while (this.fixes.length && this.fixes[0]!.t < r.t - this.options.positionWindow_s) this.fixes.shift();

    let result: FeedResult = ACCEPTED;
    if (hacc <= this.options.rtkThreshold_m) result = this.azimuthStep(fix);
    this.updateState();
    return result;
  }

  /** Section 3.2 steps (i)-(iii): distances in both systems, the Δd check, one azimuth sample per d*. */
  private azimuthStep(fix: StoredFix): FeedResult {
    const o = this.options;
    const seg = this.segment;
    const g = this.globalPoint(fix, seg ? seg.fix : fix);
    if (!seg) {
      this.segment = { fix, localSum_m: 0, globalSum_m: 0, lastLocal: fix.p, lastGlobal: g };
      return ACCEPTED;
    }
    // Eq. (1) in both systems over the matched epochs.
    seg.localSum_m += Math.hypot(fix.p[0]! - seg.lastLocal[0]!, fix.p[1]! - seg.lastLocal[1]!, fix.p[2]! - seg.lastLocal[2]!);
    seg.globalSum_m += Math.hypot(g[0]! - seg.lastGlobal[0]!, g[1]! - seg.lastGlobal[1]!, g[2]! - seg.lastGlobal[2]!);
    seg.lastLocal = fix.p;
    seg.lastGlobal = g;
    const chord = Math.hypot(fix.p[0]! - seg.fix.p[0]!, fix.p[1]! - seg.fix.p[1]!);
    if (chord < o.alignmentDistance_m) return ACCEPTED;
    const mismatch = Math.abs(seg.globalSum_m - seg.localSum_m);
    this.segment = { fix, localSum_m: 0, globalSum_m: 0, lastLocal: fix.p, lastGlobal: this.globalPoint(fix, fix) };
    if (mismatch > o.distanceTolerance_m) {
      return rejected('distance-mismatch', `|d_g - d_l| = ${mismatch.toFixed(3)} m > Δd = ${o.distanceTolerance_m} m`);
    }
    // Eq. (4): bearing β of T_0 -> T_n; β' of the same segment in the local frame (clockwise from its y axis).
    const beta = greatCircleBearing_deg(seg.fix.lat, seg.fix.lon, fix.lat, fix.lon) * DEG;
    const betaLocal = Math.atan2(fix.p[0]! - seg.fix.p[0]!, fix.p[1]! - seg.fix.p[1]!);
    // Rotating the local frame by β − β' clockwise (bearings) is a counter-clockwise yaw of β' − β.
    const yaw = wrapPi(betaLocal - beta);
    // Eqs. (11), (13): α = atan((a + b) / d) with b = a + d h%/100.
    const a = Math.max(seg.fix.hacc, fix.hacc);
    const alpha = bearingUncertainty_deg(chord, a, a + (chord * o.driftPct) / 100);
    this.azimuths.push({ t: fix.t, yaw_rad: yaw, alpha_deg: alpha });
    const newest = fix.t;
    while (this.azimuths.length && this.azimuths[0]!.t < newest - o.azimuthWindow_s) this.azimuths.shift();
    // Section 3.2.1: moving mean of the azimuth as a vector sum.
    let sx = 0;
    let sy = 0;
    for (const s of this.azimuths) {
      sx += Math.cos(s.yaw_rad);
      sy += Math.sin(s.yaw_rad);
    }
    this.yaw_rad = Math.atan2(sy, sx);
    return ACCEPTED;
  }

  /** A fix in the plane of eq. (2) centred on `ref`, with its altitude as the third coordinate. */
  private globalPoint(fix: StoredFix, ref: StoredFix): number[] {
    const r = earthRadiusAt_m(ref.lat);
    const xy = projectForward(fix.lat, fix.lon, ref.lat, ref.lon, ref.lat, r);
    return [xy.x_m, xy.y_m, fix.alt - ref.alt];
  }

  /** Rotate a level-frame vector by the current yaw into the north-aligned local frame. */
  private rotate(v: readonly number[]): number[] {
    const c = Math.cos(this.yaw_rad ?? 0);
    const s = Math.sin(this.yaw_rad ?? 0);
    return [c * v[0]! - s * v[1]!, s * v[0]! + c * v[1]!, v[2]!];
  }

  /** Eqs. (5), (6), (10) per fix, then eqs. (22)-(26), and the state chart. */
  private updateState(): void {
    if (this.yaw_rad === null || this.fixes.length === 0) return;
    const o = this.options;
    const newest = this.fixes[this.fixes.length - 1]!;
    if (!this.origin) {
      this.centre = newest.p.slice();
      this.origin = { lat: newest.lat, lon: newest.lon, alt: newest.alt };
    }
    const lat1 = this.origin.lat;
    const r = earthRadiusAt_m(lat1);
    const lats: number[] = [];
    const lons: number[] = [];
    const alts: number[] = [];
    const ws: number[] = [];
    const accs: number[] = [];
    for (const f of this.fixes) {
      const local = this.rotate([f.p[0]! - this.centre[0]!, f.p[1]! - this.centre[1]!, f.p[2]! - this.centre[2]!]);
      const o0 = originFromObserver(f.lat, f.lon, local[0]!, local[1]!, lat1, r);
      lats.push(o0.lat_deg);
      lons.push(o0.lon_deg);
      // Eq. (10) solved for the origin height: h'_0 = h' − (z − z_0).
      alts.push(f.alt - local[2]!);
      ws.push(f.w);
      accs.push(f.hacc);
    }
    // Section 3.2: the weighted average of the accuracies against the 3 cm threshold.
    this.accuracy_m = weightedMean(accs, ws);
    if (this.accuracy_m <= o.rtkThreshold_m) {
      this.origin = { lat: weightedMean(lats, ws), lon: weightedMeanLongitude_deg(lons, ws), alt: weightedMean(alts, ws) };
      this._mode = 'rtk';
      this.distAtLastAccurate_m = this.track.distance_m;
      this.accuracyAtLastAccurate_m = this.accuracy_m;
    } else if (this._mode === 'rtk') {
      this._mode = 'vio-only';
    } else if (this._mode === 'aligning') {
      // Never had an accurate origin: take the one implied by the newest fix but stay unregistered.
    }
  }

  /** Section 3.2 (after eq. 8): move the local frame to the observer once beyond the threshold. */
  private maybeReorigin(): void {
    const xr = this.lastXr;
    if (!xr || !this.origin) return;
    const p = xrToLevel(xr.position);
    const dx = p[0]! - this.centre[0]!;
    const dy = p[1]! - this.centre[1]!;
    if (Math.hypot(dx, dy) <= this.options.reoriginDistance_m) return;
    const local = this.rotate([dx, dy, p[2]! - this.centre[2]!]);
    const r = earthRadiusAt_m(this.origin.lat);
    // Eq. (3): the observer's geographic position becomes the new origin.
    const g = projectReverse(local[0]!, local[1]!, this.origin.lat, this.origin.lon, this.origin.lat, r);
    this.origin = { lat: g.lat_deg, lon: g.lon_deg, alt: this.origin.alt + local[2]! };
    this.centre = p;
  }

  output(): RegistrationOutput {
    const xr = this.lastXr;
    const t = xr ? xr.t : this.xrClock.last;
    const latency = this.options.latency_s;
    if (!xr) return notYet(Number.isFinite(t) ? t : 0, this._mode, 'waiting for XR tracking', latency);
    if (this.yaw_rad === null) {
      const walked = this.segment ? Math.hypot(xrToLevel(xr.position)[0]! - this.segment.fix.p[0]!, xrToLevel(xr.position)[1]! - this.segment.fix.p[1]!) : 0;
      return notYet(t, this._mode, this.fixes.length ? `aligning: walk ${Math.max(0, this.options.alignmentDistance_m - walked).toFixed(1)} m more in a straight line` : 'waiting for RTK fixes', latency);
    }
    if (!this.origin || this._mode === 'aligning') return notYet(t, this._mode, 'waiting for an RTK-Fix-accurate position', latency);
    const o = this.options;
    const p = xrToLevel(xr.position);
    const local = this.rotate([p[0]! - this.centre[0]!, p[1]! - this.centre[1]!, p[2]! - this.centre[2]!]);
    const lat1 = this.origin.lat;
    const r = earthRadiusAt_m(lat1);
    // Eq. (3): the observer's local coordinates back to geographic ones.
    const g = projectReverse(local[0]!, local[1]!, this.origin.lat, this.origin.lon, lat1, r);
    const alt = this.origin.alt + local[2]!;
    const yaw_deg = this.yaw_rad / DEG;
    // Transform: the origin of the local frame is the projection centre; the XR origin sits at -R c.
    const n = this.undulation.undulation_m;
    const c = this.rotate(this.centre);
    const transform = makeTransform({ lat: this.origin.lat, lon: this.origin.lon, alt: this.origin.alt, alt_ellipsoid: this.origin.alt + n }, yaw_deg, [-c[0]!, -c[1]!, -c[2]!]);
    const pose = { lat: g.lat_deg, lon: g.lon_deg, alt, q_viewerToEnu: viewerToEnu(yaw_deg, xr.orientation) };
    // Section 3.2.1: the mean of n samples has the confidence α / sqrt(n).
    const nAz = this.azimuths.length;
    const meanAlpha = nAz ? this.azimuths.reduce((s, a) => s + a.alpha_deg, 0) / nAz : 90;
    const sigmaHeading = meanAlpha / Math.sqrt(Math.max(nAz, 1));
    let sigmaPos = this.accuracyAtLastAccurate_m;
    if (this._mode === 'vio-only') sigmaPos = Math.hypot(sigmaPos, ((this.track.distance_m - this.distAtLastAccurate_m) * o.driftPct) / 100);
    const green = this._mode === 'rtk' && nAz >= o.greenSamples;
    const reason = this._mode === 'vio-only' ? 'VIO mode: RTK accuracy above the threshold' : green ? 'RTK mode' : `RTK mode, azimuth filter filling (${nAz}/${o.greenSamples})`;
    return registeredOutput(t, this._mode, pose, transform, sigmaPos, 2 * sigmaPos, sigmaHeading, green ? 'green' : 'yellow', reason, latency);
  }
}
