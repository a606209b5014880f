/**
 * The `campata` estimator (the default): a robust, weighted 4-DoF alignment of the latency-matched
 * VIO track to the RTK fixes in exact WGS-84/ENU geometry over a window bounded by distance walked
 * finds the first registration; from then on the registration filter (./filter.ts: yaw, position,
 * VIO drift rate and the receiver's correlated error) carries it fix by fix. Around both: online
 * latency estimation, innovation gating of lying fixes, a VIO-only mode under outage, blended
 * corrections and bridged reference-space resets.
 *
 * Data flow per fix: gates (numbers, accuracy) -> ENU position (src/geo, exact) -> innovation against
 * the filter's prediction (catches receivers that report a small hAcc while off by metres; before the
 * first registration, the residual against the window solve) -> filter update (before it, the
 * window's iteratively reweighted solve) -> target transform. Per XR frame: the displayed transform
 * moves towards the target at a bounded rate (no visible hologram jump), and the pose is read out.
 *
 * Float, DGPS and single fixes count with `nonFixedAccScale` times their reported accuracy (those
 * converging back to RTK fixed after an outage report 5-10 cm while off by decimetres) and as white
 * noise, not through the receiver-error state of RTK fixed solutions.
 *
 * Uncertainties: heading, position and height sigmas from the filter's covariance at the latest fix
 * (before it, from the window solve's, each fix's information scaled down for time-correlated GNSS
 * errors); both grow with distance walked when no fix is usable.
 */
import type { FixRecord, ResetRecord, XrRecord } from '../../session/types.ts';
import type { FeedResult, RegistrationEstimator, RegistrationMode, RegistrationOutput, Indicator } from '../types.ts';
import { ACCEPTED, rejected } from '../types.ts';
import { DEG, crossSpread, viewerYawInXr_rad, wrapPi } from '../math.ts';
import { VioTrack } from '../track.ts';
import { EnuFrame } from '../../geo/wgs84.ts';
import { MAX_XR_EXTENT_M, StreamClock, UndulationTracker, gateFixAgainstXr, gateFixNumbers, gateXr, makeTransform, notYet, registeredOutput, viewerToEnu } from '../common.ts';
import { bridgeCorrection, bridgeFromMotion, bridgeFromRuntime, bridgesAgree, bridgeUncertainty, type GapSide, type XrRigid } from './bridge.ts';
import { LatencySearch } from './latency.ts';
import { WhiteNoiseEstimate } from './white-noise.ts';
import { allocDriftInput, solveAlignment, solveAlignmentDrift, type DriftAlignment, type DriftInput, type YawPrior } from './align.ts';
import { FilterBank, bankGrid } from './bank.ts';
import { I_D, I_K, I_P, I_YAW, type FilterEpoch, type FixMeasurement } from './filter.ts';

export interface CampataOptions {
  /** Fixes with a larger hAcc are not used (1-sigma, metres). Default 0.1. */
  maxHacc_m: number;
  /** A float, DGPS or single fix's hAcc and vAcc count this many times larger (its errors are biased over tens of seconds; the receiver's figure is optimistic). Default 3. */
  nonFixedAccScale: number;
  /** vAcc assumed when a fix gives none: this times hAcc. Default 1.7. */
  vaccOverHacc: number;
  /** Latency before it is estimated, seconds. Default 0.18 (the paper's measurement). */
  initialLatency_s: number;
  /** Latency search range upper bound, seconds (lower bound 0). Default 1. */
  maxLatency_s: number;
  /** Latency search step, seconds. Default 0.02. */
  latencyStep_s: number;
  /** Re-estimate the latency every this many seconds of accepted fixes (the same cost at 1 Hz and 5 Hz). Default 5. */
  latencyEvery_s: number;
  /** Search the whole latency range on every this many-th estimate (else around the current value). Default 6. */
  latencyCoarseEvery: number;
  /** Work of the latency search per fix, in fixes solved (candidates x window fixes). Default 600 (about 1 ms in Node on this machine class). */
  latencyWorkPerFix: number;
  /** Window bound by distance walked since a fix, metres. Default 100. */
  windowDistance_m: number;
  /** Window bound by count. Default 300. */
  windowMaxFixes: number;
  /** Window bound by age, seconds. Default 600. */
  windowMaxAge_s: number;
  /** VIO position drift, 1-sigma fraction of distance walked (the paper's 0.8 %). Default 0.008. */
  driftFraction: number;
  /** Vertical VIO drift prior, fraction of distance walked. Default 0.003. */
  driftVerticalFraction: number;
  /** Vertical weights fall off as if the vertical drift were this fraction of the distance walked since a fix. Default 0.003. */
  verticalWindowFraction: number;
  /** Distance over which the drift direction wanders by one radian squared, metres. Default 500. */
  driftDirectionLength_m: number;
  /** VIO yaw random walk, degrees per sqrt(metre walked). Default 0.02. */
  yawRandomWalk_deg_per_sqrt_m: number;
  /** VIO yaw random walk in time, degrees per sqrt(second) (gyro bias, standing still). Default 0.01. */
  yawRandomWalk_deg_per_sqrt_s: number;
  /** Factor between the filter bank's models (./bank.ts) in the yaw random walk's variance: models at
   * 1, f and f^2 times the configured figures (in time and per metre), weighed by their likelihood;
   * 1 keeps the configured figure. Default 3 (up to 0.06 deg/sqrt(m) from the configured 0.02). */
  noiseBankYawFactor: number;
  /** The same for the wander of the drift rate's variance (a drift that changes direction faster).
   * Default 8 (down to a 31 m correlation length at the configured 0.8 % drift). 1 and 1: the
   * configured model alone. */
  noiseBankDriftFactor: number;
  /** Prior 1-sigma of the VIO's scale error (it reports 1 + k times the distances moved). Default 0.01. */
  scaleErrorSd: number;
  /** Correlation length of the vertical VIO drift rate, metres walked. Default 200. */
  driftVerticalLength_m: number;
  /** White noise of each fix besides the receiver's correlated error (VIO frame noise, residual latency), metres per axis. Default 0.003. */
  fixWhiteNoise_m: number;
  /** Correlation time of GNSS errors as the window solve counts them before the first registration, seconds: fixes within it are not independent, so its sigmas count N_eff = 1 + span/τ of them. Default 20 (short: it only gates the first registration). */
  gnssCorrelation_s: number;
  /** Correlation time of RTK fixed errors in the filter's receiver-error state (first-order Gauss-Markov), seconds. Default 60. */
  receiverErrorCorrelation_s: number;
  /** Residual gate against the predicted track, in sigmas. Default 5. */
  outlierGate: number;
  /** Residual floor of the gate, metres (VIO frame noise, antenna offset). Default 0.05. */
  outlierFloor_m: number;
  /** Cauchy loss scale, in sigmas. Default 3. */
  cauchyScale: number;
  /** Consistent held-back fixes needed to re-anchor after an outage. Default 4. */
  reanchorFixes: number;
  /** Fixes refused by the residual gate re-anchor only when they agree with each other for this long, seconds (longer than a multipath episode). Default 30. */
  reanchorPersist_s: number;
  /** No usable fix for this long: VIO-only mode, seconds. Default 2.5. */
  outageTimeout_s: number;
  /** Heading sigma at which the first registration is declared, degrees. Default 0.65. */
  registerHeadingSigma_deg: number;
  /** Horizontal spread of the window needed to register, metres. Default 2.5. */
  minBaseline_m: number;
  /** Fixes needed to register. Default 5. */
  minFixes: number;
  /** Green only when the 95 % bound of the hologram error `hologramLever_m` ahead is under this, metres. Default 0.1. */
  greenHologramBound_m: number;
  /** Distance ahead of the viewer at which the hologram error is bounded for the status, metres. Default 10. */
  hologramLever_m: number;
  /** Red (though registered) when position sigma exceeds this, metres. Default 1. */
  redPosSigma_m: number;
  /** Time constant of the blend towards a new estimate, seconds. Default 0.4. */
  blendTime_s: number;
  /** Largest move of a hologram 10 m ahead per XR frame caused by a correction, metres. Default 0.003. */
  maxStepPerFrame_m: number;
  /** Lever arm for the step bound, metres. Default 10. */
  blendLever_m: number;
  /** An XR jump larger than this between consecutive frames is a tracking reset, metres. Default 0.75. */
  resetJump_m: number;
  /** The drift rate may change this far back along the walk (a kink of the piecewise-linear drift), metres. Default 25. */
  kinkDistance_m: number;
  /** Position uncertainty of a bridged reset, metres. Default 0.03 (the simulator's 0.5 s losses while walking: 2.6 cm RMS horizontally, 1.3 cm vertically, see ./bridge.ts). */
  bridgeSigma_m: number;
  /** New-space frames that refine a bridged reset (the viewer's velocity after the gap), seconds. Default 0.25. */
  bridgeRefine_s: number;
  /** Yaw uncertainty of a bridged reset, degrees. Default 0.08 (the IMU keeps the orientation through the loss; the head's unseen turn over the one-frame gap errs by about 0.07 deg). */
  bridgeYawSigma_deg: number;
}

export const CAMPATA_DEFAULTS: Readonly<CampataOptions> = Object.freeze({
  maxHacc_m: 0.1,
  nonFixedAccScale: 3,
  vaccOverHacc: 1.7,
  initialLatency_s: 0.18,
  maxLatency_s: 1,
  latencyStep_s: 0.02,
  latencyEvery_s: 5,
  latencyCoarseEvery: 6,
  latencyWorkPerFix: 600,
  windowDistance_m: 100,
  windowMaxFixes: 300,
  windowMaxAge_s: 600,
  driftFraction: 0.008,
  driftVerticalFraction: 0.003,
  verticalWindowFraction: 0.003,
  driftDirectionLength_m: 500,
  yawRandomWalk_deg_per_sqrt_m: 0.02,
  yawRandomWalk_deg_per_sqrt_s: 0.01,
  noiseBankYawFactor: 3,
  noiseBankDriftFactor: 8,
  scaleErrorSd: 0.01,
  driftVerticalLength_m: 200,
  fixWhiteNoise_m: 0.003,
  gnssCorrelation_s: 20,
  receiverErrorCorrelation_s: 60,
  outlierGate: 5,
  outlierFloor_m: 0.05,
  cauchyScale: 3,
  reanchorFixes: 4,
  reanchorPersist_s: 30,
  outageTimeout_s: 2.5,
  registerHeadingSigma_deg: 0.65,
  minBaseline_m: 2.5,
  minFixes: 5,
  greenHologramBound_m: 0.1,
  hologramLever_m: 10,
  redPosSigma_m: 1,
  blendTime_s: 0.4,
  maxStepPerFrame_m: 0.003,
  blendLever_m: 10,
  resetJump_m: 0.75,
  kinkDistance_m: 25,
  bridgeSigma_m: 0.03,
  bridgeRefine_s: 0.25,
  bridgeYawSigma_deg: 0.08,
});

type FixState = 'accepted' | 'pending' | 'outlier';

interface WindowFix {
  tArrival: number;
  /** GNSS epoch in seconds (from gnss_time), or NaN. */
  gnss_s: number;
  lat: number;
  lon: number;
  hEll: number;
  enu: number[];
  hacc: number;
  vacc: number;
  /** RTK fixed (errors correlated in time) rather than float, DGPS or single. */
  fixed: boolean;
  /** The epoch on the device clock (GNSS time plus the clock offset, else arrival), seconds. */
  tEpoch: number;
  state: FixState;
  /** Held back by the residual gate (a suspected lie), not merely after an outage. */
  suspect: boolean;
  robust: number;
  /** Horizontal (per axis) variance added by bridged resets and re-anchors since this fix, m^2. */
  bridgeVar: number;
  /** The same, vertical, m^2. */
  bridgeVarV: number;
  /** Level-frame VIO position at the epoch for the current latency (NaN when not in the track). */
  a: number[];
  /** Distance walked at the epoch, metres. */
  s: number;
  /** Horizontal speed of the viewer at the epoch (VIO), m/s. */
  speed: number;
}

interface Transform4 {
  yaw: number;
  tx: number;
  ty: number;
  tz: number;
}

/**
 * The solved target: a transform plus the drift rate D (ENU, per metre walked) from walked distance
 * sRef, and the VIO's scale error k on the displacement from the level-frame point aRef: a level
 * point a at walked distance s is at R a + t + D span(s - sRef) - k R (a - aRef), where the drift
 * rate fades over its correlation length L (horizontal and vertical): span(Δs) = L (1 - e^(-Δs/L))
 * ahead of sRef, Δs behind it or for L = Infinity (the window solve's drift).
 */
interface Target extends Transform4 {
  dx: number;
  dy: number;
  dz: number;
  sRef: number;
  k: number;
  aRef: [number, number, number];
  lengthH_m: number;
  lengthV_m: number;
}

/** Distance over which a drift rate known at the target's reference acts by Δs metres walked from it. */
function driftSpan(length_m: number, ds: number): number {
  return ds > 0 && Number.isFinite(length_m) ? length_m * -Math.expm1(-ds / length_m) : ds;
}

/** The target's drift correction at walked distance s, into `out`. */
function driftCorrection(tg: Target, s: number, out: number[]): number[] {
  const h = driftSpan(tg.lengthH_m, s - tg.sRef), v = driftSpan(tg.lengthV_m, s - tg.sRef);
  out[0] = tg.dx * h;
  out[1] = tg.dy * h;
  out[2] = tg.dz * v;
  return out;
}

/** The target's scale correction -k R (a - aRef) of the level point (ax, ay, az), into `out`. */
function scaleCorrection(tg: Target, ax: number, ay: number, az: number, out: number[]): number[] {
  const c = Math.cos(tg.yaw), s = Math.sin(tg.yaw);
  const ux = ax - tg.aRef[0], uy = ay - tg.aRef[1];
  out[0] = -tg.k * (c * ux - s * uy);
  out[1] = -tg.k * (s * ux + c * uy);
  out[2] = -tg.k * (az - tg.aRef[2]);
  return out;
}

/** The accepted fixes lie along one line when their cross spread (math.ts) is below this: a straight walk. */
const STRAIGHT_WALK_SPREAD = 0.1;
/** An arrival-minus-GNSS offset this far from the running median, seconds, in this many fixes in a row, is a step of the receiver's clock. */
const CLOCK_STEP_S = 0.5;
const CLOCK_STEP_FIXES = 3;

/** Frames the yaw rate next to a bridged gap is taken over (the head's turn rate varies within a few frames). */
const RATE_FRAMES = 3;

/** The new space's side of a gap from its first tracked frames (the rates once two or more are seen). */
function newSide(first: XrRecord, frames: readonly XrRecord[]): GapSide {
  const side: GapSide = {
    t: first.t,
    yaw: viewerYawInXr_rad(first.orientation),
    tPos: first.t,
    position: [first.position.x, first.position.y, first.position.z],
    yawRate: null,
    velocity: null,
  };
  const k = Math.min(RATE_FRAMES, frames.length) - 1;
  if (k >= 1 && frames[k]!.t > first.t) side.yawRate = wrapPi(viewerYawInXr_rad(frames[k]!.orientation) - side.yaw) / (frames[k]!.t - first.t);
  const last = frames[frames.length - 1];
  if (last && last.t > first.t) {
    const dt = last.t - first.t;
    side.velocity = [(last.position.x - first.position.x) / dt, (last.position.y - first.position.y) / dt, (last.position.z - first.position.z) / dt];
  }
  return side;
}

/** Why a runtime reset transform cannot be used, or null when it is a rigid transform. */
function badTransform(tr: NonNullable<ResetRecord['transform']>): string | null {
  const p = tr.position, q = tr.orientation;
  if (!p || !q || ![p.x, p.y, p.z, q.x, q.y, q.z, q.w].every(Number.isFinite)) return 'not finite';
  if (Math.max(Math.abs(p.x), Math.abs(p.y), Math.abs(p.z)) > MAX_XR_EXTENT_M) return 'its origin is further than the XR space reaches';
  const n = Math.hypot(q.x, q.y, q.z, q.w);
  return Math.abs(n - 1) > 1e-3 ? `orientation is not a rotation (|q| = ${n.toFixed(3)})` : null;
}

/** A level-frame point (x, −z, y of XR) moved by the rigid XR transform p_new = Ry(φ) p_old + d. */
function levelRigid(b: XrRigid, a: readonly number[]): [number, number, number] {
  const xo = a[0]!, zo = -a[1]!;
  const c = Math.cos(b.phi), s = Math.sin(b.phi);
  return [c * xo + s * zo + b.dx, -(-s * xo + c * zo + b.dz), a[2]! + b.dy];
}

function levelOfXr(x: number, y: number, z: number, out: number[]): number[] {
  out[0] = x;
  out[1] = -z;
  out[2] = y;
  return out;
}

export class CampataRegistration implements RegistrationEstimator {
  readonly name = 'campata' as const;
  readonly options: Readonly<CampataOptions>;
  private track = new VioTrack();
  private undulation: UndulationTracker;
  private frame: EnuFrame | null = null;
  private window: WindowFix[] = [];
  private input: DriftInput;
  private lastXr: XrRecord | null = null;
  private readonly xrClock = new StreamClock('XR pose');
  private readonly fixClock = new StreamClock('fix', 3600);
  private latency_s: number;
  private clockOffset_s = Infinity;
  private readonly clockOffsets: number[] = [];
  /** Offsets in a row that disagree with the running median (a clock step in the making). */
  private readonly clockStep: number[] = [];
  private lastLatencySearchT = -Infinity;
  private solution: DriftAlignment | null = null;
  private target: Target | null = null;
  private shown: Transform4 | null = null;
  private registered = false;
  private _mode: RegistrationMode = 'uninitialized';
  private lastAcceptedT = -Infinity;
  private lastAcceptedS = 0;
  private sigmaHeadingAtFix_rad = Math.PI;
  private sigmaPosAtFix_m = Infinity;
  private sigmaAltAtFix_m = Infinity;
  private pendingResetBridge: { transform?: ResetRecord['transform'] } | null = null;
  private reason = 'waiting for XR tracking';
  /** The window's accepted fixes lie along one line (updated per accepted fix; see walkedStraight). */
  private straightWalk = false;
  private readonly s4 = [0, 0, 0, 0];
  private readonly l3 = [0, 0, 0];
  private readonly k3 = [0, 0, 0];
  private readonly d3 = [0, 0, 0];
  private readonly v4 = [0, 0, 0, 0];

  constructor(options: Partial<CampataOptions> = {}, geoidUndulation_m: number | null = null) {
    this.options = { ...CAMPATA_DEFAULTS, ...options };
    this.undulation = new UndulationTracker(geoidUndulation_m);
    this.latency_s = this.options.initialLatency_s;
    this.input = allocDriftInput(this.options.windowMaxFixes + 8);
  }

  get mode(): RegistrationMode {
    return this._mode;
  }

  /** The latency currently used to match fixes to VIO, seconds. */
  get latency(): number {
    return this.latency_s;
  }

  // ---------------------------------------------------------------- XR

  feedXr(r: XrRecord): FeedResult {
    const g = gateXr(r) ?? this.xrClock.take(r.t);
    if (g) return g;
    const prev = this.lastXr;
    if (this.hold && (r.emulated_position || this.pendingResetBridge)) this.finishHold();
    if (this.pendingResetBridge && prev) {
      this.jumped = null;
      this.bridge(prev, r, this.pendingResetBridge.transform);
      this.pendingResetBridge = null;
    } else if (this.jumped && prev) {
      // The frame after a discontinuity with no reset record tells a one-frame glitch of the runtime
      // (this one carries on from the frame before it: the jumped frame is dropped) from a re-localisation
      // (this one carries on from the jumped frame: bridge there, then take both).
      const j = this.jumped;
      this.jumped = null;
      if (!this.breaks(prev, r, 2)) {
        // a glitch: nothing to do
      } else if (!this.breaks(j, r, 1)) {
        if (this.hold) this.finishHold();
        this.bridge(prev, j, undefined);
        this.takeFrame(j);
      } else {
        this.jumped = r;
        return rejected('invalid', 'XR pose discontinuous with the frames before it: held until the next frame tells a glitch from a re-localisation');
      }
    } else if (prev && this.breaks(prev, r, 1)) {
      this.jumped = r;
      return rejected('invalid', 'XR pose discontinuous with the frame before it: held until the next frame tells a glitch from a re-localisation');
    }
    this.takeFrame(r);
    return ACCEPTED;
  }

  /**
   * A discontinuity between tracked frames at most `frames` XR frames apart (< 0.1 s each): a jump
   * of the position by more than `resetJump_m`. A turn of the reported orientation while the
   * position carries on is not one: a relocalising runtime's orientation can jump for a few frames
   * and come back, and bridging it as two resets would rotate the track walked in between (an
   * unannounced turn of the whole space with the position unchanged would instead show as fixes that
   * disagree with the track, and re-anchor or register it again).
   */
  private breaks(a: XrRecord, b: XrRecord, frames: number): boolean {
    if (b.t - a.t >= 0.1 * frames || a.emulated_position || b.emulated_position) return false;
    const jump = Math.hypot(b.position.x - a.position.x, b.position.y - a.position.y, b.position.z - a.position.z);
    return jump > this.options.resetJump_m;
  }

  /** A frame taken: the latest pose, the yaw rate, the track (or a bridge's hold), the mode and the blend. */
  private takeFrame(r: XrRecord): void {
    this.lastXr = r;
    this.recentYaw.push([r.t, viewerYawInXr_rad(r.orientation)]);
    if (this.recentYaw.length > RATE_FRAMES) this.recentYaw.shift();
    // While tracking is lost the runtime holds the position (emulatedPosition): not a VIO measurement.
    if (!r.emulated_position) {
      if (this.hold) {
        this.hold.frames.push(r);
        if (r.t - this.hold.frames[0]!.t >= this.options.bridgeRefine_s) this.finishHold();
      } else {
        this.track.push(r.t, r.position.x, r.position.y, r.position.z);
        this.lastGood = r;
      }
    }
    this.updateMode(r.t);
    this.blend(r);
  }

  /** A frame that broke continuity with the one before it, waiting for the next to say which it was. */
  private jumped: XrRecord | null = null;

  feedReset(r: ResetRecord): FeedResult {
    if (!Number.isFinite(r.t)) return rejected('invalid', 'non-finite reset time');
    // Bridged on the first pose of the new space (./bridge.ts). The space was reset whatever its
    // transform says: one that is not a rigid transform is set aside and the motion bridges the reset.
    const bad = r.transform ? badTransform(r.transform) : null;
    this.pendingResetBridge = r.transform && !bad ? { transform: r.transform } : {};
    return bad ? { accepted: true, detail: `reset transform ignored (${bad}): bridged from the viewer's motion` } : ACCEPTED;
  }

  /**
   * Re-express everything kept in the old XR frame in the new one, so the alignment survives the
   * reset: from the reset's transform when the runtime gives it, else from the viewer's motion on both
   * sides of the gap (./bridge.ts). The motion after the gap is not known yet at its first frame: the
   * bridge from the old side is applied at once, and the new space's first frames are held out of the
   * track until `bridgeRefine_s` of them refine it ({@link finishHold}).
   */
  private bridge(prevOld: XrRecord, firstNew: XrRecord, transform: ResetRecord['transform'] | undefined): void {
    const old = this.oldSide(prevOld);
    const fromMotion = bridgeFromMotion(old, newSide(firstNew, []));
    // A runtime transform that contradicts the viewer's own motion across the gap is a runtime fault.
    let runtime = transform ? bridgeFromRuntime(transform) : null;
    if (runtime && !bridgesAgree(runtime, fromMotion, old.position, firstNew.t - old.tPos)) runtime = null;
    const applied = runtime ?? fromMotion;
    const o = this.options;
    // The uncertainty of a motion bridge grows with the head's turn across the gap (refined, with
    // the new side's rate and velocity, when the hold ends).
    const u = bridgeUncertainty(old, newSide(firstNew, []), o.bridgeYawSigma_deg * DEG, o.bridgeSigma_m);
    if (!runtime) this.hold = { old, applied, frames: [], yawVar: u.yaw_rad ** 2, posVar: u.pos_m ** 2 };
    this.recentYaw.length = 0;
    this.windowGeneration++;
    this.reexpress(applied, true);
    this.lastBridgeS = this.track.distance_m;
    // The runtime's own transform is exact: only a bridge estimated from the motion adds uncertainty.
    if (runtime) return;
    this.addBridgeUncertainty(firstNew, u.yaw_rad ** 2, u.pos_m ** 2);
  }

  /** A motion bridge's yaw and position variances go into the filter and the window's older fixes. */
  private addBridgeUncertainty(at: XrRecord, yawVar: number, posVar: number): void {
    if (yawVar <= 0 && posVar <= 0) return;
    if (this.filter) {
      this.filter.inflate(I_YAW, yawVar);
      for (let i = 0; i < 3; i++) this.filter.inflate(I_P + i, posVar);
      this.targetFromFilter();
    }
    // A bridge over lost tracking is good to a few centimetres and a fraction of a degree, and the
    // new tracking session drifts afresh: fixes from before it count for less.
    const here = levelOfXr(at.position.x, at.position.y, at.position.z, [0, 0, 0]);
    for (const f of this.window) {
      const lever = Math.hypot(f.a[0]! - here[0]!, f.a[1]! - here[1]!);
      f.bridgeVar += posVar + (Number.isFinite(lever) ? lever * lever * yawVar : 0);
      f.bridgeVarV += posVar;
    }
  }

  /** The old space's side of the gap, in its own coordinates (before the bridge rewrites the track). */
  private oldSide(prevOld: XrRecord): GapSide {
    const good = this.lastGood ?? prevOld;
    const v = this.s4;
    const w = this.options.bridgeRefine_s;
    let velocity: GapSide['velocity'] = null;
    if (this.track.length > 1 && good.t - w >= this.track.firstTime && this.track.at(good.t - w, v)) {
      velocity = [(good.position.x - v[0]!) / w, (good.position.y - v[1]!) / w, (good.position.z - v[2]!) / w];
    }
    return {
      t: prevOld.t,
      yaw: viewerYawInXr_rad(prevOld.orientation),
      tPos: good.t,
      position: [good.position.x, good.position.y, good.position.z],
      yawRate: this.recentYaw.length >= 2 ? this.yawRate_radps() : null,
      velocity,
    };
  }

  /**
   * End the hold of a bridged reset: refine the bridge with the new space's first frames, move what
   * was re-expressed by the first bridge by the difference (the displayed transform stays and blends
   * towards the corrected target, so the holograms do not jump), and let the held frames into the track.
   */
  private finishHold(): void {
    const h = this.hold;
    if (!h) return;
    this.hold = null;
    const first = h.frames[0];
    if (first && h.frames.length >= 2) {
      const fresh = newSide(first, h.frames);
      const better = bridgeFromMotion(h.old, fresh);
      this.windowGeneration++;
      this.reexpress(bridgeCorrection(h.applied, better), false);
      if (this.filter) this.targetFromFilter();
      // What the new side's rate and velocity show beyond what was added at the bridge.
      const o = this.options;
      const u = bridgeUncertainty(h.old, fresh, o.bridgeYawSigma_deg * DEG, o.bridgeSigma_m);
      this.addBridgeUncertainty(first, Math.max(0, u.yaw_rad ** 2 - h.yawVar), Math.max(0, u.pos_m ** 2 - h.posVar));
    }
    for (const r of h.frames) {
      this.track.push(r.t, r.position.x, r.position.y, r.position.z);
      this.lastGood = r;
    }
  }

  /**
   * Apply p_new = Ry(φ) p_old + d to everything kept in XR coordinates: the track, the fixes' VIO
   * positions, the filter's epoch, the target and, when `withShown`, the displayed transform.
   */
  private reexpress(b: XrRigid, withShown: boolean): void {
    const { phi, dx, dy, dz } = b;
    this.track.applyRigid(phi, dx, dy, dz);
    // Transforms: E = Rz(θ) A p_old + t with p_old = Ry(−φ)(p_new − d) gives θ' = θ − φ, t' = t − Rz(θ') A d.
    const fixT = <T extends Transform4>(tr: T | null): T | null => {
      if (!tr) return null;
      const yaw = tr.yaw - phi;
      const c = Math.cos(yaw), s = Math.sin(yaw);
      // A d = (dx, −dz, dy)
      const lx = dx, ly = -dz, lz = dy;
      return { ...tr, yaw, tx: tr.tx - (c * lx - s * ly), ty: tr.ty - (s * lx + c * ly), tz: tr.tz - lz };
    };
    this.target = fixT(this.target);
    if (this.target) this.target.aRef = levelRigid(b, this.target.aRef);
    if (withShown) this.shown = fixT(this.shown);
    if (this.yawPrior) this.yawPrior.yaw -= phi;
    if (this.solution && this.target) {
      this.solution = { ...this.solution, yaw_rad: this.target.yaw, tx: this.target.tx, ty: this.target.ty, tz: this.target.tz };
    }
    this.refreshVio();
    if (this.filter) {
      // The filter's epoch VIO position, moved by the same rigid transform as the track (level frame
      // (x, -z, y) of p_new = Ry(φ) p_old + d).
      this.filter.reframe(phi, levelRigid(b, this.filter.epoch.a));
    }
  }

  // ---------------------------------------------------------------- fixes

  feedFix(r: FixRecord): FeedResult {
    const o = this.options;
    const g = gateFixNumbers(r) ?? gateFixAgainstXr(r, this.xrClock.last) ?? this.fixClock.take(r.t);
    if (g) return g;
    // A fix is matched against the track: a bridge still waiting for its new frames settles first.
    if (this.hold) this.finishHold();
    this.undulation.update(r);
    // A fix with no type is taken at its word; a float/DGPS/single one's accuracy is scaled up, so the
    // float fixes converging back to RTK fixed (hAcc 5-10 cm, off by decimetres) do not anchor the track.
    const accScale = r.fix !== undefined && r.fix !== null && r.fix !== 'fixed' ? o.nonFixedAccScale : 1;
    const hacc = (r.hacc as number) * accScale;
    if (hacc > o.maxHacc_m) return rejected('too-inaccurate', `hAcc ${hacc.toFixed(3)} m > ${o.maxHacc_m} m`);
    let hEll: number;
    if (r.alt_ellipsoid !== null && r.alt_ellipsoid !== undefined) hEll = r.alt_ellipsoid;
    else if (r.alt !== null) hEll = r.alt + this.undulation.undulation_m;
    else return rejected('invalid', 'fix without altitude');
    if (this.track.length === 0) return rejected('no-vio', 'no XR pose yet');

    let gnss_s = Number.NaN;
    if (typeof r.gnss_time === 'string') {
      const ms = Date.parse(r.gnss_time);
      if (Number.isFinite(ms)) {
        gnss_s = ms / 1000;
        this.followClockOffset(r.t - gnss_s);
      }
    }
    if (!this.frame) this.frame = new EnuFrame(r.lat, r.lon, hEll);
    const enu = this.frame.fromGeodetic(r.lat, r.lon, hEll);
    const vacc = r.vacc !== null && r.vacc !== undefined && r.vacc > 0 ? r.vacc * accScale : hacc * o.vaccOverHacc;
    const f: WindowFix = {
      tArrival: r.t,
      gnss_s,
      lat: r.lat,
      lon: r.lon,
      hEll,
      enu,
      hacc: Math.max(hacc, 0.005),
      vacc: Math.max(vacc, 0.008),
      fixed: accScale === 1,
      tEpoch: r.t,
      state: 'accepted',
      suspect: false,
      robust: 1,
      bridgeVar: 0,
      bridgeVarV: 0,
      a: [Number.NaN, Number.NaN, Number.NaN],
      s: 0,
      speed: 0,
    };
    if (!this.vioAt(f)) return rejected('stale', 'no VIO pose at the fix epoch');

    // Residual against the VIO-predicted track.
    let verdict: FeedResult = ACCEPTED;
    const sol = this.target;
    if (sol && this.registered) {
      // Horizontal: residual and gate; vertical: the same for the height (a receiver can lie in height alone).
      let res: number, gate: number, resV: number, gateV: number, afterOutage: boolean;
      const fl = o.outlierFloor_m * o.outlierFloor_m;
      const inn = this.filter ? this.filter.predict(this.epochOf(f), this.measurementOf(f)) : null;
      if (inn) {
        // Mahalanobis distance of the innovation, its covariance widened by the residual floor.
        const sxx = inn.sxx + fl, syy = inn.syy + fl;
        const det = sxx * syy - inn.sxy * inn.sxy;
        const d2 = (syy * inn.dx * inn.dx - 2 * inn.sxy * inn.dx * inn.dy + sxx * inn.dy * inn.dy) / det;
        res = Math.hypot(inn.dx, inn.dy);
        gate = res * (o.outlierGate / Math.sqrt(Math.max(d2, 1e-12)));
        resV = Math.abs(inn.dz);
        gateV = o.outlierGate * Math.sqrt(inn.szz + fl);
        afterOutage = Math.sqrt(Math.max(0, inn.sxx + inn.syy - f.hacc * f.hacc)) > 0.1;
      } else {
        const c = Math.cos(sol.yaw), s = Math.sin(sol.yaw);
        const k = scaleCorrection(sol, f.a[0]!, f.a[1]!, f.a[2]!, this.l3);
        const d = driftCorrection(sol, f.s, this.d3);
        const px = c * f.a[0]! - s * f.a[1]! + sol.tx + d[0]! + k[0]!;
        const py = s * f.a[0]! + c * f.a[1]! + sol.ty + d[1]! + k[1]!;
        res = Math.hypot(f.enu[0]! - px, f.enu[1]! - py);
        const sPred = this.predictedSigmaPos(f.s);
        gate = o.outlierGate * Math.hypot(f.hacc, sPred, o.outlierFloor_m);
        resV = Math.abs(f.enu[2]! - (f.a[2]! + sol.tz + d[2]! + k[2]!));
        gateV = o.outlierGate * Math.hypot(f.vacc, this.sigmaAltAtFix_m, o.driftFraction * Math.max(0, f.s - this.lastAcceptedS), o.outlierFloor_m);
        afterOutage = sPred > 0.1;
      }
      const lying = res > gate || resV > gateV;
      if (lying || afterOutage) {
        f.state = 'pending';
        f.suspect = lying;
        const why = res > gate || !lying
          ? `residual ${res.toFixed(3)} m against the VIO-predicted track (gate ${gate.toFixed(3)} m)`
          : `height residual ${resV.toFixed(3)} m against the VIO-predicted track (gate ${gateV.toFixed(3)} m)`;
        verdict = rejected(lying ? 'residual-outlier' : 'pending', why);
      }
    }
    this.window.push(f);
    this.trimWindow();
    if (f.state === 'pending' && this.tryReanchor()) verdict = ACCEPTED;
    if (f.state === 'accepted') {
      this.onAccepted(f);
    }
    return verdict;
  }

  /**
   * Arrival minus GNSS epoch = clock offset + latency + jitter: its running median removes the jitter
   * (each fix is then matched at its own epoch, on the device clock, plus the mean latency). A late
   * fix does not move the median; a step of the receiver's clock (a restart, a time correction) shows
   * as offsets that agree with each other but not with it: after `CLOCK_STEP_FIXES` of them the
   * median starts again from them, and the fixes already held are re-timed by the step so that their
   * epochs stay where they were.
   */
  private followClockOffset(offset_s: number): void {
    const step = this.clockStep;
    if (Number.isFinite(this.clockOffset_s) && Math.abs(offset_s - this.clockOffset_s) > CLOCK_STEP_S) step.push(offset_s);
    else step.length = 0;
    if (step.length >= CLOCK_STEP_FIXES && Math.max(...step) - Math.min(...step) < CLOCK_STEP_S) {
      const delta = median(step) - this.clockOffset_s;
      for (const f of this.window) if (Number.isFinite(f.gnss_s)) f.gnss_s -= delta;
      this.clockOffsets.length = 0;
      this.clockOffsets.push(...step);
      step.length = 0;
    } else {
      this.clockOffsets.push(offset_s);
      if (this.clockOffsets.length > 61) this.clockOffsets.shift();
    }
    this.clockOffset_s = median(this.clockOffsets);
    // The latency's jitter, from the offsets' spread about their median (1.4826 MAD: robust to late fixes).
    if (this.clockOffsets.length >= 5) {
      const m = this.clockOffset_s;
      this.jitterSd_s = 1.4826 * median(this.clockOffsets.map((x) => Math.abs(x - m)));
    }
  }
  /** The white part of the RTK fixed solutions' error, learnt from their second differences. */
  private readonly whiteNoise = new WhiteNoiseEstimate();
  /** Jitter of the fixes' latency, 1-sigma seconds (0 until five fixes carried GNSS time). */
  private jitterSd_s = 0;

  /** Fill f.a / f.s from the track at the fix epoch for the current latency. */
  private vioAt(f: WindowFix): boolean {
    const tBase = Number.isFinite(f.gnss_s) && Number.isFinite(this.clockOffset_s) ? f.gnss_s + this.clockOffset_s : f.tArrival;
    f.tEpoch = tBase;
    const s = this.s4;
    if (!this.track.at(tBase - this.latency_s, s)) {
      f.a[0] = f.a[1] = f.a[2] = Number.NaN;
      return false;
    }
    levelOfXr(s[0]!, s[1]!, s[2]!, f.a);
    f.s = s[3]!;
    // The viewer's horizontal speed over the half second before the epoch (0 where the track has none).
    const v = this.v4;
    f.speed = this.track.at(tBase - this.latency_s - 0.5, v, 0) ? Math.hypot(s[0]! - v[0]!, s[2]! - v[2]!) / 0.5 : 0;
    return true;
  }

  private refreshVio(): void {
    for (const f of this.window) this.vioAt(f);
  }

  private trimWindow(): void {
    const o = this.options;
    const last = this.window[this.window.length - 1]!;
    let drop = 0;
    while (
      drop < this.window.length - 1 &&
      (this.window.length - drop > o.windowMaxFixes ||
        last.tArrival - this.window[drop]!.tArrival > o.windowMaxAge_s ||
        last.s - this.window[drop]!.s > o.windowDistance_m)
    ) drop++;
    if (drop) this.window.splice(0, drop);
    // A running latency search still needs the VIO at its own fixes' epochs.
    const oldest = Math.min(this.window[0]!.tArrival, this.latencySearch?.fixes[0]!.tArrival ?? Infinity);
    this.track.trimBefore(oldest - o.maxLatency_s - 2);
  }

  /**
   * Held-back fixes that agree with each other (their implied translations within a few sigmas) and
   * outnumber `reanchorFixes` win: the track, not the receiver, was wrong (after an outage the VIO
   * drifted; or an earlier lie had been taken). Accepted fixes older than them stop counting.
   */
  private tryReanchor(): boolean {
    const o = this.options;
    const sol = this.target;
    if (!sol) return false;
    const pend: WindowFix[] = [];
    for (let i = this.window.length - 1; i >= 0; i--) {
      const f = this.window[i]!;
      if (f.state !== 'pending') break;
      pend.push(f);
    }
    if (pend.length < o.reanchorFixes) return false;
    const suspect = pend.some((f) => f.suspect);
    if (suspect && pend[0]!.tArrival - pend[pend.length - 1]!.tArrival < o.reanchorPersist_s) return false;
    const c = Math.cos(sol.yaw), s = Math.sin(sol.yaw);
    const tx: number[] = [], ty: number[] = [];
    const dzs: number[] = [];
    for (const f of pend) {
      const k = scaleCorrection(sol, f.a[0]!, f.a[1]!, f.a[2]!, this.l3);
      const d = driftCorrection(sol, f.s, this.d3);
      tx.push(f.enu[0]! - (c * f.a[0]! - s * f.a[1]!) - d[0]! - k[0]!);
      ty.push(f.enu[1]! - (s * f.a[0]! + c * f.a[1]!) - d[1]! - k[1]!);
      // The height the held-back fixes imply for the track.
      dzs.push(f.enu[2]! - f.a[2]! - d[2]! - k[2]!);
    }
    const mx = median(tx), my = median(ty);
    const mz = median(dzs);
    // Consistent with each other up to the fixes' accuracy plus the heading lever over their span.
    for (let i = 0; i < pend.length; i++) {
      const f = pend[i]!;
      const tol = 3 * Math.hypot(f.hacc, o.outlierFloor_m) + this.sigmaHeadingAtFix_rad * Math.hypot(f.a[0]! - pend[0]!.a[0]!, f.a[1]! - pend[0]!.a[1]!);
      const agrees = Math.hypot(tx[i]! - mx, ty[i]! - my) <= tol && Math.abs(dzs[i]! - mz) <= 3 * Math.hypot(f.vacc, o.outlierFloor_m);
      // No single shift explains them: after a multipath episode's length the registration itself is in doubt.
      if (!agrees) return suspect && this.reregister(pend);
    }
    const firstPending = pend[pend.length - 1]!;
    // After an outage (not a suspected lie) the heading the older fixes gave is kept as a prior, its
    // variance growing with the VIO yaw random walk (yawPriorNow): the first fixes back out would
    // otherwise set it alone on a short baseline.
    if (!suspect) this.yawPrior = { yaw: sol.yaw, var: this.sigmaHeadingAtFix_rad ** 2, s: this.lastAcceptedS };
    // The older accepted fixes disagree with these by more than their drift explains: stop using them for translation.
    const shift = Math.hypot(mx - sol.tx, my - sol.ty);
    // Vertical: the shift the held-back fixes imply for the height (often none: VIO keeps the height well).
    const shiftV = mz - sol.tz;
    for (const f of this.window) {
      if (f === firstPending) break;
      if (f.state === 'accepted') {
        f.bridgeVar += shift * shift;
        f.bridgeVarV += shiftV * shiftV;
      } else f.state = 'outlier';
    }
    for (const f of pend) f.state = 'accepted';
    this.windowGeneration++;
    if (this.filter) {
      if (suspect) {
        // The track, not the receiver, was wrong for longer than a multipath episode lasts.
        for (let i = 0; i < 3; i++) this.filter.inflate(I_P + i, i < 2 ? shift * shift : shiftV * shiftV);
        this.filter.resetReceiverError();
      }
      for (let i = pend.length - 1; i > 0; i--) this.filterUpdate(pend[i]!);
    }
    this.onAccepted(pend[0]!);
    return true;
  }

  /**
   * The fixes held back for longer than a multipath episode lasts disagree with the registration in
   * a way no shift explains (its yaw is wrong: a receiver that drifted while it reported centimetres
   * before the first registration): register again from them alone, if they agree among themselves.
   * The holograms move to the new registration at once: the old one was off by decimetres or more.
   */
  private reregister(pend: WindowFix[]): boolean {
    const last = pend[0]!;
    const states = this.window.map((f) => f.state);
    for (const f of this.window) if (f.state === 'accepted') f.state = 'outlier';
    for (const f of pend) f.state = 'accepted';
    const sol = this.solveRobust(true, last);
    if (!sol || this.worstUnexplained(sol, last)) {
      this.window.forEach((f, i) => (f.state = states[i]!));
      return false;
    }
    this.filter = null;
    this.filterFix = null;
    this.yawPrior = null;
    this.registered = false;
    this.shown = null;
    this._mode = 'aligning';
    this.windowGeneration++;
    // As for a first registration: the window solve registers (its gate permitting), the filter starts from it.
    this.onAccepted(last);
    return true;
  }

  private onAccepted(f: WindowFix): void {
    if (this._mode === 'uninitialized') this._mode = 'aligning';
    if (f.fixed && this.target && Number.isFinite(f.a[0]!)) {
      this.whiteNoise.push(f.tEpoch, f.enu[0]!, f.enu[1]!, f.a[0]!, f.a[1]!, this.target.yaw, this.windowGeneration);
    }
    this.lastAcceptedT = f.tArrival;
    this.lastAcceptedS = f.s;
    if (!this.latencySearch && f.tArrival - this.lastLatencySearchT >= this.options.latencyEvery_s - 1e-6 && this.startLatencySearch()) {
      this.lastLatencySearchT = f.tArrival;
    }
    this.advanceLatencySearch();
    if (this.filter) {
      this.filterUpdate(f);
    } else {
      this.solve(true);
      if (this.registered) this.startFilter();
    }
    this.updateMode(this.xrClock.last);
    this.straightWalk = this.walkedStraight();
  }

  /**
   * Have the window's accepted fixes been walked along one line? Then VIO drift across the walk and
   * a heading error look alike, and the heading stays as uncertain as the drift prior makes it until
   * the walk turns (the status says so).
   */
  private walkedStraight(): boolean {
    const xs: number[] = [], ys: number[] = [];
    for (const f of this.window) {
      if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
      xs.push(f.a[0]!);
      ys.push(f.a[1]!);
    }
    return xs.length >= 2 && crossSpread(xs, ys) < STRAIGHT_WALK_SPREAD;
  }

  // ---------------------------------------------------------------- filter

  private filter: FilterBank | null = null;
  /** The fix the filter's state is at (its VIO position follows latency changes and resets). */
  private filterFix: WindowFix | null = null;

  private epochOf(f: WindowFix): FilterEpoch {
    return { a: f.a, s: f.s, t: f.tEpoch };
  }

  private measurementOf(f: WindowFix): FixMeasurement {
    return {
      g: f.enu,
      sigH: f.hacc / Math.SQRT2,
      sigV: f.vacc,
      correlated: f.fixed,
      // Besides the configured white noise, the jitter of the fix's latency moves it along the walk:
      // (speed x jitter SD)^2, shared between the two horizontal axes.
      // The white noise learnt from the fixes (./white-noise.ts) includes both when it is larger.
      whiteVar: Math.max(this.options.fixWhiteNoise_m ** 2 + 0.5 * (f.speed * this.jitterSd_s) ** 2, this.whiteNoise.variance),
    };
  }

  /**
   * Registered by the window solve: run the filter from the window's first accepted fix, its yaw
   * linearised at the solve's and its position, drift and receiver error from their priors.
   */
  private startFilter(): void {
    const o = this.options;
    const sol = this.solution;
    if (!sol) return;
    const acc = this.window.filter((f) => f.state === 'accepted' && Number.isFinite(f.a[0]!));
    if (!acc.length) return;
    const grid = bankGrid(o.noiseBankYawFactor, o.noiseBankDriftFactor);
    const filter = new FilterBank({
      yawPerSqrtS_rad: o.yawRandomWalk_deg_per_sqrt_s * DEG,
      yawPerSqrtM_rad: o.yawRandomWalk_deg_per_sqrt_m * DEG,
      driftRateVarPerM: (o.driftFraction * o.driftFraction) / (2 * o.driftDirectionLength_m),
      // The drift's magnitude is the prior's (h per metre, h^2 / 2 per axis); its direction fades.
      driftHorizontalSd: o.driftFraction / Math.SQRT2,
      driftVerticalSd: o.driftVerticalFraction,
      driftVerticalLength_m: o.driftVerticalLength_m,
      gnssCorrelation_s: o.receiverErrorCorrelation_s,
      // White VIO position noise between fixes, 1 mm per sqrt(metre): the frame noise and hand
      // motion the drift rate does not describe (the fixes' own white part is fixWhiteNoise_m).
      stepVarPerM: 1e-6,
      stepVarPerS: 0,
      // The scale error is nearly constant: it may change by a tenth of its prior over 100 m.
      scaleVarPerM: (0.1 * o.scaleErrorSd) ** 2 / 100,
    }, grid.models, grid.prior);
    const first = acc[0]!;
    filter.init(sol.yaw_rad, Math.max(sol.cov[0]! * 4, (1 * DEG) ** 2), first.enu, 1, (o.driftFraction * o.driftFraction) / 2, this.epochOf(first), o.scaleErrorSd ** 2);
    for (const f of acc) {
      const m = this.measurementOf(f);
      filter.predict(this.epochOf(f), m);
      filter.commit(m);
    }
    if (!filter.healthy()) return;
    this.filter = filter;
    this.filterFix = acc[acc.length - 1]!;
    this.targetFromFilter();
  }

  /** The latency changed: the filter's epoch takes its fix's VIO position at the new latency (kept when the track no longer reaches it). */
  private filterFollowsLatency(): void {
    const ff = this.filterFix;
    if (!this.filter || !ff || !this.vioAt(ff)) return;
    this.filter.reframe(0, ff.a);
  }

  private filterUpdate(f: WindowFix): void {
    const filter = this.filter!;
    const m = this.measurementOf(f);
    filter.predict(this.epochOf(f), m);
    filter.commit(m);
    if (!filter.healthy()) {
      // Never seen on real or simulated sessions; if it happens, start again from the window.
      this.filter = null;
      this.filterFix = null;
      this.solve(true);
      this.startFilter();
      return;
    }
    this.filterFix = f;
    this.targetFromFilter();
  }

  /** The target transform and the sigmas at the filter's epoch. */
  private targetFromFilter(): void {
    const filter = this.filter!;
    const x = filter.x;
    const e = filter.epoch;
    const yaw = x[I_YAW]!;
    const c = Math.cos(yaw), s = Math.sin(yaw);
    // The drift and scale corrections carried forward from the epoch, each shrunk by how well it is
    // known (x^2 / (x^2 + var)): one the filter is unsure of would, walked on without fixes, err
    // more than the raw VIO it corrects (the estimate is never worse than no correction, on average).
    const shrunk = (i: number): number => {
      const v = x[i]!, q = Math.max(0, filter.variance(i));
      return v * v + q > 0 ? (v * v * v) / (v * v + q) : 0;
    };
    this.target = {
      yaw,
      tx: x[I_P]! - (c * e.a[0]! - s * e.a[1]!),
      ty: x[I_P + 1]! - (s * e.a[0]! + c * e.a[1]!),
      tz: x[I_P + 2]! - e.a[2]!,
      dx: -shrunk(I_D),
      dy: -shrunk(I_D + 1),
      dz: -shrunk(I_D + 2),
      sRef: e.s,
      k: shrunk(I_K),
      aRef: [e.a[0]!, e.a[1]!, e.a[2]!],
      lengthH_m: filter.driftLength_m,
      lengthV_m: this.options.driftVerticalLength_m,
    };
    this.sigmaHeadingAtFix_rad = Math.min(Math.PI, Math.sqrt(Math.max(0, filter.variance(I_YAW))));
    this.sigmaPosAtFix_m = Math.sqrt(Math.max(0, filter.variance(I_P) + filter.variance(I_P + 1)));
    this.sigmaAltAtFix_m = Math.sqrt(Math.max(0, filter.variance(I_P + 2)));
  }

  // ---------------------------------------------------------------- solve

  /**
   * Per-axis variance of a window fix for the solve: its own accuracy, the wander of the drift rate
   * over the distance walked since (an integrated random walk of the drift direction: variance
   * h^2 |Δs|^3 / (3 L)), the yaw random walk at its lever arm, and what bridged resets add.
   */
  private varianceH(f: WindowFix, last: WindowFix): number {
    const o = this.options;
    const ds = Math.abs(last.s - f.s);
    const wander = (o.driftFraction * o.driftFraction * ds * ds * ds) / (3 * o.driftDirectionLength_m) / 2;
    const rw = o.yawRandomWalk_deg_per_sqrt_m * DEG;
    const lever = Number.isFinite(f.a[0]!) && Number.isFinite(last.a[0]!) ? Math.hypot(f.a[0]! - last.a[0]!, f.a[1]! - last.a[1]!) : 0;
    return (f.hacc * f.hacc) / 2 + wander + rw * rw * ds * lever * lever + f.bridgeVar;
  }

  /** Yaw carried across the latest outage (target yaw then, its variance, distance walked then). */
  private yawPrior: { yaw: number; var: number; s: number } | null = null;

  /** The carried yaw with the VIO yaw random walk since added to its variance, at the newest fix. */
  private yawPriorNow(): YawPrior | null {
    const yp = this.yawPrior;
    if (!yp || !this.window.length) return null;
    const last = this.window[this.window.length - 1]!;
    const rw = this.options.yawRandomWalk_deg_per_sqrt_m * DEG;
    return { yaw_rad: yp.yaw, var_rad2: yp.var + rw * rw * Math.max(0, last.s - yp.s) };
  }

  /** Walked distance of the drift kink: the latest bridged reset if within reach, else `kinkDistance_m` back. */
  private kinkS(sRef: number): number {
    const back = sRef - this.options.kinkDistance_m;
    return this.lastBridgeS !== null && this.lastBridgeS > back ? Math.min(this.lastBridgeS, sRef) : back;
  }

  /** Build the solver input from accepted window fixes with the current robust weights. */
  private fillInput(forSigmas = false, fixes: readonly WindowFix[] = this.window): number {
    const inp = this.input;
    const last = fixes[fixes.length - 1]!;
    // Time-correlated GNSS errors: the window holds about 1 + span/τ independent samples, so for the
    // uncertainties each fix carries N_eff/N of its nominal information (the drift prior keeps its
    // own weight). The estimate itself uses the nominal weights (the best linear estimate either way).
    let count = 0;
    let first = Number.NaN;
    for (const f of fixes) {
      if (f.state !== 'accepted') continue;
      if (!count) first = f.tArrival;
      count++;
    }
    const span = count > 1 ? last.tArrival - first : 0;
    const nEff = Math.max(1, Math.min(count, 1 + span / this.options.gnssCorrelation_s));
    const scale = forSigmas && count ? nEff / count : 1;
    let n = 0;
    for (const f of fixes) {
      if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
      const varH = this.varianceH(f, last);
      // Vertical: the fix's vAcc, the wander of the vertical drift rate, and the bridges.
      const dsv = Math.abs(last.s - f.s);
      const varV = f.vacc * f.vacc + (this.options.verticalWindowFraction * dsv) ** 2 + f.bridgeVarV;
      inp.ax[n] = f.a[0]!;
      inp.ay[n] = f.a[1]!;
      inp.az[n] = f.a[2]!;
      inp.gx[n] = f.enu[0]!;
      inp.gy[n] = f.enu[1]!;
      inp.gz[n] = f.enu[2]!;
      inp.wh[n] = (scale * f.robust) / varH;
      inp.wv[n] = (scale * f.robust) / varV;
      const sk = this.kinkS(last.s);
      inp.ds[n] = Math.max(f.s, sk) - last.s;
      inp.dsOld[n] = Math.min(f.s - sk, 0);
      n++;
    }
    inp.n = n;
    return n;
  }

  /** Closed-form start, then the drift-aware Gauss-Newton solve. */
  private solveOnce(forSigmas = false, withCovariance = true, fixes: readonly WindowFix[] = this.window): DriftAlignment | null {
    if (this.fillInput(forSigmas, fixes) === 0) return null;
    const start = solveAlignment(this.input);
    if (!start) return null;
    return solveAlignmentDrift(this.input, start, this.options.driftFraction, this.options.driftVerticalFraction, withCovariance, this.yawPriorNow());
  }

  /** Iteratively reweighted solve of the window's accepted fixes (Cauchy loss, four passes when robust). */
  private solveRobust(robust: boolean, last: WindowFix): DriftAlignment | null {
    const o = this.options;
    for (const f of this.window) if (f.state === 'accepted') f.robust = 1;
    let sol: DriftAlignment | null = null;
    const iters = robust ? 4 : 1;
    for (let it = 0; it < iters; it++) {
      sol = this.solveOnce(false, false);
      if (!sol) return null;
      if (it === iters - 1) break;
      const c = Math.cos(sol.yaw_rad), s = Math.sin(sol.yaw_rad);
      for (const f of this.window) {
        if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
        const ds = f.s - last.s;
        const rx = f.enu[0]! - (c * f.a[0]! - s * f.a[1]! + sol.tx + sol.dx * ds);
        const ry = f.enu[1]! - (s * f.a[0]! + c * f.a[1]! + sol.ty + sol.dy * ds);
        const sig = Math.sqrt(2 * this.varianceH(f, last));
        const u = Math.hypot(rx, ry) / sig / o.cauchyScale;
        f.robust = 1 / (1 + u * u);
      }
    }
    return sol;
  }

  /** The accepted fix furthest outside the outlier gate of `sol` (in plan or in height), or null. */
  private worstUnexplained(sol: DriftAlignment, last: WindowFix): WindowFix | null {
    const o = this.options;
    const c = Math.cos(sol.yaw_rad), s = Math.sin(sol.yaw_rad);
    let worst: WindowFix | null = null;
    let worstRatio = 1;
    for (const f of this.window) {
      if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
      const ds = f.s - last.s;
      const rx = f.enu[0]! - (c * f.a[0]! - s * f.a[1]! + sol.tx + sol.dx * ds);
      const ry = f.enu[1]! - (s * f.a[0]! + c * f.a[1]! + sol.ty + sol.dy * ds);
      const rz = f.enu[2]! - (f.a[2]! + sol.tz + sol.dz * ds);
      const gateH = o.outlierGate * Math.hypot(Math.sqrt(2 * this.varianceH(f, last)), o.outlierFloor_m);
      const gateV = o.outlierGate * Math.hypot(f.vacc, Math.sqrt(f.bridgeVarV), o.outlierFloor_m);
      const ratio = Math.max(Math.hypot(rx, ry) / gateH, Math.abs(rz) / gateV);
      if (ratio > worstRatio) {
        worstRatio = ratio;
        worst = f;
      }
    }
    return worst;
  }

  /** Iteratively reweighted solve (Cauchy loss); updates the target transform and sigmas. */
  private solve(robust: boolean): void {
    const o = this.options;
    let sol: DriftAlignment | null = null;
    const last = this.window[this.window.length - 1]!;
    // A gross error pulls the closed-form start so far that the Cauchy weights alone cannot undo it:
    // a fix the solve cannot explain within the outlier gate is dropped, worst first, and the window
    // solved again (at most a quarter of it, in case the model rather than a fix is wrong).
    const accepted = this.window.reduce((k, f) => k + (f.state === 'accepted' ? 1 : 0), 0);
    for (let dropped = 0; ; dropped++) {
      sol = this.solveRobust(robust, last);
      if (!sol || !robust || dropped >= Math.floor(accepted / 4)) break;
      const worst = this.worstUnexplained(sol, last);
      if (!worst) break;
      worst.state = 'outlier';
    }
    if (!sol) return;
    this.solution = sol;
    this.target = { yaw: sol.yaw_rad, tx: sol.tx, ty: sol.ty, tz: sol.tz, dx: sol.dx, dy: sol.dy, dz: sol.dz, sRef: last.s, k: 0, aRef: [0, 0, 0], lengthH_m: Infinity, lengthV_m: Infinity };
    const acc = this.window.filter((f) => f.state === 'accepted');
    const C = (this.solveOnce(true) ?? sol).cov;
    this.sigmaHeadingAtFix_rad = Math.min(Math.PI, Math.sqrt(Math.max(0, C[0]!)));
    // Position at the newest fix: J C J^T with J = [[-by, 1, 0, 0...], [bx, 0, 1, 0...]].
    let varPos = Infinity;
    if (Number.isFinite(last.a[0]!)) {
      const c = Math.cos(sol.yaw_rad), s = Math.sin(sol.yaw_rad);
      const bx = c * last.a[0]! - s * last.a[1]!;
      const by = s * last.a[0]! + c * last.a[1]!;
      // C is 7x7 row-major: (0,0) yaw, (1,1) tx, (2,2) ty.
      const vx = by * by * C[0]! - 2 * by * C[1]! + C[8]!;
      const vy = bx * bx * C[0]! + 2 * bx * C[2]! + C[16]!;
      varPos = vx + vy;
    }
    this.sigmaPosAtFix_m = Math.sqrt(Math.max(0, varPos));
    this.sigmaAltAtFix_m = Math.sqrt(Math.max(0, sol.varTz));
    if (!this.registered) {
      const spread = this.windowSpread();
      if (
        acc.length >= o.minFixes &&
        spread >= o.minBaseline_m &&
        this.sigmaHeadingAtFix_rad <= o.registerHeadingSigma_deg * DEG
      ) {
        this.registered = true;
        this.shown = { yaw: this.target.yaw, tx: this.target.tx, ty: this.target.ty, tz: this.target.tz };
      } else {
        this.reason = spread < o.minBaseline_m ? `aligning: walk ${(o.minBaseline_m - spread).toFixed(1)} m more` : `aligning: heading sigma ${(this.sigmaHeadingAtFix_rad / DEG).toFixed(2)} deg`;
      }
    }
  }

  /** Largest horizontal distance of an accepted window point from their centroid, metres. */
  private windowSpread(): number {
    let n = 0, cx = 0, cy = 0;
    for (const f of this.window) {
      if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
      cx += f.a[0]!;
      cy += f.a[1]!;
      n++;
    }
    if (!n) return 0;
    cx /= n;
    cy /= n;
    let m = 0;
    for (const f of this.window) {
      if (f.state !== 'accepted' || !Number.isFinite(f.a[0]!)) continue;
      m = Math.max(m, Math.hypot(f.a[0]! - cx, f.a[1]! - cy));
    }
    return 2 * m;
  }

  /**
   * Online latency: the lag in [0, maxLatency] that minimises the weighted residual of the
   * alignment, adopted when it lowers the chi-square by more than 4 (two sigmas of one parameter)
   * after allowing for correlated errors. The coarse grid over the whole range runs on the first
   * `latencyCoarseEvery` searches and on every `latencyCoarseEvery`-th after them; the others refine
   * within three steps of the current value, where a converged latency stays. A search runs on the
   * accepted fixes of its start, a bounded amount of work per fix (./latency.ts), and is dropped
   * when a bridge or a re-anchor changes those fixes.
   */
  private latencySearches = 0;
  private latencySearch: { search: LatencySearch; fixes: WindowFix[]; generation: number } | null = null;
  /** Counts the events that re-express or re-judge the window's fixes (a running latency search restarts). */
  private windowGeneration = 0;

  /** Start a latency search on the window's accepted fixes; false when the window is too short yet. */
  private startLatencySearch(): boolean {
    const o = this.options;
    const fixes = this.window.filter((f) => f.state === 'accepted');
    if (fixes.length < 8) return false;
    const wide = this.latencySearches < o.latencyCoarseEvery || this.latencySearches % o.latencyCoarseEvery === 0;
    this.latencySearches++;
    this.latencySearch = {
      search: new LatencySearch({ current: this.latency_s, wide, step_s: o.latencyStep_s, max_s: o.maxLatency_s }),
      fixes,
      generation: this.windowGeneration,
    };
    return true;
  }

  /** Evaluate the running search's next candidates; adopt its result when it completes. */
  private advanceLatencySearch(): void {
    const run = this.latencySearch;
    if (!run) return;
    if (run.generation !== this.windowGeneration || run.fixes.some((f) => f.state !== 'accepted')) {
      this.latencySearch = null;
      return;
    }
    const o = this.options;
    const current = this.latency_s;
    const costAt = (lag: number): number => {
      this.latency_s = lag;
      for (const f of run.fixes) this.vioAt(f);
      const s = this.solveOnce(false, false, run.fixes);
      return s && this.input.n >= 3 ? s.chi2 : Infinity;
    };
    const done = run.search.advance(costAt, Math.max(1, Math.floor(o.latencyWorkPerFix / run.fixes.length)));
    this.latency_s = current;
    for (const f of run.fixes) this.vioAt(f);
    const res = run.search.result;
    if (!done || !res) return;
    this.latencySearch = null;
    // Correlated errors: the chi-square difference counts N/N_eff times too much.
    const acc = run.fixes;
    const span = acc[acc.length - 1]!.tArrival - acc[0]!.tArrival;
    const nEff = Math.max(1, Math.min(acc.length, 1 + span / o.gnssCorrelation_s));
    const improvement = ((res.currentCost - res.bestCost) * nEff) / acc.length;
    // A jump needs two sigmas; a refinement within three steps needs one, so that an early estimate
    // from a few fixes is refined as the window grows instead of staying for the whole session.
    const adopt = improvement > 4 || (improvement > 1 && Math.abs(res.best - current) <= 3 * o.latencyStep_s);
    if (!adopt) return;
    this.latency_s = Math.min(o.maxLatency_s, Math.max(0, res.best));
    this.refreshVio();
    if (this.filter && this.latency_s !== current) {
      this.filterFollowsLatency();
      this.targetFromFilter();
    }
  }

  // ---------------------------------------------------------------- per frame

  /**
   * Position sigma predicted at walked distance s (since the last accepted fix), metres: the
   * uncertainty of the drift rate the filter corrects for, applied over the distance walked since,
   * plus the wander of the drift direction at the pace the models' probabilities say (before the
   * filter runs: the drift prior).
   */
  private predictedSigmaPos(s_m: number): number {
    const o = this.options;
    const ds = Math.max(0, s_m - this.lastAcceptedS);
    const f = this.filter;
    if (!f) return Math.hypot(this.sigmaPosAtFix_m, o.driftFraction * ds);
    // Never below the drift prior's growth: the filter's drift rate is learnt from fixes whose
    // errors are correlated, and the drift direction wanders under an outage.
    const varD = Math.max(o.driftFraction * o.driftFraction, f.variance(I_D) + f.variance(I_D + 1) + f.variance(I_K));
    const wander = 2 * f.driftWanderVariance(ds);
    return Math.sqrt(this.sigmaPosAtFix_m * this.sigmaPosAtFix_m + varD * ds * ds + wander);
  }

  /** Heading sigma predicted at walked distance s: the yaw random walk since the last fix, at the models' pace. */
  private predictedSigmaHeading(s_m: number): number {
    const o = this.options;
    const ds = Math.max(0, s_m - this.lastAcceptedS);
    const rw = o.yawRandomWalk_deg_per_sqrt_m * DEG;
    const k = this.filter ? this.filter.yawNoiseScale : 1;
    return Math.sqrt(this.sigmaHeadingAtFix_rad * this.sigmaHeadingAtFix_rad + k * rw * rw * ds);
  }

  private updateMode(t: number): void {
    if (!this.registered) return;
    this._mode = t - this.lastAcceptedT > this.options.outageTimeout_s ? 'vio-only' : 'rtk';
  }

  /** Move the displayed transform towards the target, bounded per frame at the lever arm. */
  private blend(r: XrRecord): void {
    const tg = this.target;
    const sh = this.shown;
    if (!tg || !sh || !this.registered) return;
    const o = this.options;
    const dt = Math.max(0, Math.min(0.2, r.t - (this.prevBlendT ?? r.t)));
    this.prevBlendT = r.t;
    const alpha = dt > 0 ? 1 - Math.exp(-dt / o.blendTime_s) : 0;
    const p = levelOfXr(r.position.x, r.position.y, r.position.z, this.l3);
    // Device position under both transforms.
    const ct = Math.cos(tg.yaw), st = Math.sin(tg.yaw);
    const cs = Math.cos(sh.yaw), ss = Math.sin(sh.yaw);
    // The target carries the drift correction walked since its reference fix.
    const d = driftCorrection(tg, this.track.distance_m, this.d3);
    const k = scaleCorrection(tg, p[0]!, p[1]!, p[2]!, this.k3);
    const ex = ct * p[0]! - st * p[1]! + tg.tx + d[0]! + k[0]! - (cs * p[0]! - ss * p[1]! + sh.tx);
    const ey = st * p[0]! + ct * p[1]! + tg.ty + d[1]! + k[1]! - (ss * p[0]! + cs * p[1]! + sh.ty);
    const ez = tg.tz + d[2]! + k[2]! - sh.tz;
    const dyaw = wrapPi(tg.yaw - sh.yaw);
    let mx = alpha * ex, my = alpha * ey, mz = alpha * ez, my_aw = alpha * dyaw;
    // Budget: half for the rotation at the lever arm, half for the translation.
    const budget = o.maxStepPerFrame_m;
    const rotStep = Math.abs(my_aw) * o.blendLever_m;
    if (rotStep > budget / 2) my_aw *= budget / 2 / rotStep;
    const posStep = Math.hypot(mx, my, mz);
    if (posStep > budget / 2) {
      const k = budget / 2 / posStep;
      mx *= k;
      my *= k;
      mz *= k;
    }
    // New displayed transform keeps the device's displayed position moved by (mx, my, mz).
    const devX = cs * p[0]! - ss * p[1]! + sh.tx + mx;
    const devY = ss * p[0]! + cs * p[1]! + sh.ty + my;
    const yaw = sh.yaw + my_aw;
    const c = Math.cos(yaw), s = Math.sin(yaw);
    sh.yaw = yaw;
    sh.tx = devX - (c * p[0]! - s * p[1]!);
    sh.ty = devY - (s * p[0]! + c * p[1]!);
    sh.tz += mz;
  }
  private prevBlendT: number | null = null;
  private lastGood: XrRecord | null = null;
  private lastBridgeS: number | null = null;
  /** (t, viewer yaw in XR) of the latest frames, for the yaw rate at a bridge. */
  private recentYaw: [number, number][] = [];
  /** A bridged reset whose new frames are held back until they refine the bridge. */
  private hold: { old: GapSide; applied: XrRigid; frames: XrRecord[]; yawVar: number; posVar: number } | null = null;

  /** Viewer yaw rate about the XR vertical over the latest frames, rad/s (0 when unknown). */
  private yawRate_radps(): number {
    const n = this.recentYaw.length;
    if (n < 2) return 0;
    const [t0, y0] = this.recentYaw[0]!;
    const [t1, y1] = this.recentYaw[n - 1]!;
    return t1 > t0 ? wrapPi(y1 - y0) / (t1 - t0) : 0;
  }

  output(): RegistrationOutput {
    const xr = this.lastXr;
    const lat = this.latency_s;
    if (!xr) return notYet(Number.isFinite(this.xrClock.last) ? this.xrClock.last : 0, this._mode, 'waiting for XR tracking', lat);
    if (!this.registered || !this.shown || !this.frame) {
      const why = this.window.length === 0 ? 'waiting for RTK fixes' : this.reason;
      return notYet(xr.t, this._mode, why, lat);
    }
    const o = this.options;
    const sh = this.shown;
    const p = levelOfXr(xr.position.x, xr.position.y, xr.position.z, this.l3);
    const c = Math.cos(sh.yaw), s = Math.sin(sh.yaw);
    const e = c * p[0]! - s * p[1]! + sh.tx;
    const n = s * p[0]! + c * p[1]! + sh.ty;
    const u = p[2]! + sh.tz;
    const geo = this.frame.toGeodetic(e, n, u);
    const N = this.undulation.undulation_m;
    const yaw_deg = sh.yaw / DEG;
    const org = this.frame.origin;
    const transform = makeTransform({ lat: org.lat_deg, lon: org.lon_deg, alt: org.h_ellipsoid_m - N, alt_ellipsoid: org.h_ellipsoid_m }, yaw_deg, [sh.tx, sh.ty, sh.tz]);
    const pose = { lat: geo.lat_deg, lon: geo.lon_deg, alt: geo.h_ellipsoid_m - N, q_viewerToEnu: viewerToEnu(yaw_deg, xr.orientation) };
    const sNow = this.track.distance_m;
    const sigPos = this.predictedSigmaPos(sNow);
    const sigHead = this.predictedSigmaHeading(sNow) / DEG;
    const ds = Math.max(0, sNow - this.lastAcceptedS);
    const sigAlt = Math.hypot(this.sigmaAltAtFix_m, o.driftFraction * ds);
    // The hologram `hologramLever_m` ahead errs by the position error plus the heading error at the
    // lever arm, and the height error: 2 sqrt(sum of the variances) bounds 95 % of it whatever the
    // shares (all in one axis: 95.4 %; spread evenly over three: 99.3 %).
    const lever = o.hologramLever_m * sigHead * DEG;
    const bound95 = 2 * Math.sqrt(sigPos * sigPos + lever * lever + sigAlt * sigAlt);
    let indicator: Indicator;
    let reason: string;
    if (sigPos > o.redPosSigma_m) {
      indicator = 'red';
      reason = `position uncertain (${sigPos.toFixed(2)} m): walk into open sky`;
    } else if (this._mode === 'vio-only') {
      indicator = 'yellow';
      reason = `no RTK for ${(xr.t - this.lastAcceptedT).toFixed(0)} s: following VIO (${ds.toFixed(0)} m walked)`;
    } else if (bound95 > o.greenHologramBound_m) {
      indicator = 'yellow';
      const at = `holograms ${o.hologramLever_m.toFixed(0)} m ahead within ${(bound95 * 100).toFixed(0)} cm (95 %)`;
      reason = lever >= Math.max(sigPos, sigAlt)
        ? (this.straightWalk
          ? `${at}: turn once (on a straight walk VIO drift looks like a heading error)`
          : `${at}: heading settling (${sigHead.toFixed(2)} deg), keep walking`)
        : `${at}: ${sigPos >= sigAlt ? 'position' : 'height'} settling`;
    } else {
      indicator = 'green';
      reason = `RTK fixed and aligned: holograms ${o.hologramLever_m.toFixed(0)} m ahead within ${(bound95 * 100).toFixed(0)} cm (95 %)`;
    }
    return registeredOutput(xr.t, this._mode, pose, transform, sigPos, sigAlt, sigHead, indicator, reason, lat);
  }
}

function median(v: number[]): number {
  const s = v.slice().sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m]! : (s[m - 1]! + s[m]!) / 2;
}

