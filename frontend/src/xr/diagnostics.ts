/**
 * What the AR page shows, frame by frame, readable from outside the page: the latest engine
 * output and each model's model->XR matrix. Field support reads it in the browser's console
 * (`campataAr.frame`), and the replay harness reads it after every replayed frame to compare the
 * page with `campata-replay` on the same session. It keeps only the latest frame.
 */

import type { RegistrationOutput } from '../registration/types.ts';
import type { ResetRecord, XrRecord } from '../session/types.ts';
import type { Holograms } from './holograms.ts';
import { backgroundWorkInFlight } from './background-work.ts';

export interface FrameState {
  t: number;
  /** The viewer pose the runtime gave this frame, as fed to the engine (null while tracking is lost). */
  xr: XrRecord | null;
  /** A reference-space reset the runtime reported just before this frame, as fed to the engine. */
  reset: ResetRecord | null;
  mode: RegistrationOutput['mode'];
  indicator: RegistrationOutput['indicator'];
  reason: string;
  sigma_pos_m: number | null;
  sigma_heading_deg: number | null;
  matrix_xrToEnu: number[] | null;
  /** The ENU origin of matrix_xrToEnu (MSL and ellipsoidal heights). */
  origin: { lat: number; lon: number; alt: number; alt_ellipsoid: number } | null;
  /** Model id -> float64 geometry->XR matrix (column-major), null while not placed. */
  models: Record<string, number[] | null>;
}

export class ArDiagnostics {
  frame: FrameState | null = null;
  frames = 0;
  /** Main-thread cost of the latest frames' work (engine, placement, HUD), ms; a ring of the last 4096. */
  readonly frameCost_ms = new Float64Array(4096);
  costs = 0;

  recordCost(cost_ms: number | null): void {
    if (cost_ms === null) return;
    this.frameCost_ms[this.costs % this.frameCost_ms.length] = cost_ms;
    this.costs++;
  }

  private pendingReset: ResetRecord | null = null;

  recordReset(reset: ResetRecord): void {
    this.pendingReset = reset;
  }

  record(out: RegistrationOutput, xr: XrRecord | null, holograms: Holograms): void {
    const models: Record<string, number[] | null> = {};
    for (const id of holograms.ids) models[id] = holograms.get(id)!.matrix;
    this.frame = {
      t: out.t, xr, reset: this.pendingReset, mode: out.mode, indicator: out.indicator, reason: out.reason,
      sigma_pos_m: out.sigma_pos_m, sigma_heading_deg: out.sigma_heading_deg,
      matrix_xrToEnu: out.xrToEnu ? out.xrToEnu.matrix_xrToEnu : null, origin: out.xrToEnu ? out.xrToEnu.origin : null, models,
    };
    this.pendingReset = null;
    this.frames++;
  }

  /** Nearby queries and model loads in flight (see `background-work.ts`). */
  get backgroundWork(): number {
    return backgroundWorkInFlight();
  }

  /** Makes it readable as `window.campataAr`, with `extra`'s properties (getters stay live). */
  expose(extra: Record<string, unknown> = {}): void {
    Object.defineProperties(this, Object.getOwnPropertyDescriptors(extra));
    Object.assign(window, { campataAr: this });
  }
}
