/**
 * Runs inside the page under replay, installed by the harness before any page script (never part
 * of the product bundle). It gives the page:
 * - an emulated WebXR device (iwer) that answers `immersive-ar` with the viewer poses the harness
 *   sets, in a single (mono) phone-like view;
 * - the replayed clock: `performance.now()` returns the record time the harness sets, so XR frame
 *   times and receiver arrival times are the session's own;
 * - animation frames on demand: `requestAnimationFrame` callbacks run when the harness steps, as
 *   fast as the page can draw them, not at the display's 60 Hz;
 * - a session clock that holds while the page queries nearby models or loads them;
 * - a gate on the receiver's reads: once closed (`gateReads`), each read waits until `play` needs
 *   more bytes, and what it reads reaches the page only through `play`, record by record, each at its
 *   recorded time. The harness queues a whole session's values in the emulated receiver up front,
 *   several records to a read, and plays a stretch of the session in one call: no DevTools round trip
 *   per record, and the page still gets every receiver record as its own characteristicvaluechanged.
 */

import { XRDevice, metaQuest3 } from 'iwer';
import { PLAY_BLE, PLAY_XR } from './play-rows.ts';

export interface ReplayRuntime {
  device: XRDevice;
  /** While true, animation frames run only on `step()`. */
  manual: boolean;
  setTime(ms: number): void;
  /** Runs the queued animation-frame callbacks once at the current time; returns how many ran. */
  step(): number;
  recenter(): void;
  /** From now on, reads of this characteristic wait at the gate until `play` lets them through. */
  gateReads(uuid: string): void;
  /**
   * Plays a stretch of the session in file order (rows as `play-rows.ts` writes them):
   * - an XR record sets the pose (with `emulatedPosition` while tracking is lost) and the clock and
   *   runs one animation frame, once the page's background work is done (`backgroundSettled`); what the page reports then is returned, with `step_ms`, the wall time
   *   of the frame's callbacks (the page's work and its WebGL calls);
   * - a receiver record [kind, t_s, bytes]: the clock goes to its time and the page gets the next
   *   `bytes` bytes read from the receiver as one characteristicvaluechanged (when they are not read
   *   yet, one read passes the gate and play waits for it);
   * - a reset recenters the runtime, so the page sees a reference space reset in the next frame.
   * With draw 'last', only the stretch's last frame draws: the others do all the page's work, but
   * their WebGL draw and clear calls are dropped (the emulated GPU rasterizes in software, and the
   * page's synchronous WebGL calls wait for it), so the canvas shows the state the stretch ends in.
   * Returns the frames and the wall time spent on frames and on receiver values.
   */
  play(rows: number[][], frameProbe: string, limits: PlayLimits, draw: 'every' | 'last'): Promise<PlayResult>;
}

export interface PlayResult { frames: unknown[]; xr_ms: number; ble_ms: number }

/** How long `play` waits for a receiver value the page reads, and for the page's background work (ms). */
export interface PlayLimits { read_ms: number; background_ms: number }

declare global {
  interface Window { __campataReplay: ReplayRuntime }
}

const realNow = performance.now.bind(performance);
let virtualMs: number | null = null;
performance.now = () => (virtualMs === null ? realNow() : virtualMs);

const realRaf = window.requestAnimationFrame.bind(window);
let queue: FrameRequestCallback[] = [];
const device = new XRDevice(metaQuest3);
device.stereoEnabled = false;
device.fovy = (60 * Math.PI) / 180;
device.installRuntime({ forceInstall: true });

/** The receiver's characteristic whose reads wait at the gate, and whose values `play` hands out. */
let gatedUuid: string | null = null;
/** Reads waiting at the gate, and reads let through before any was waiting. */
const heldReads: (() => void)[] = [];
let readPermits = 0;
/** Values read through the gate and not yet begun; the one being handed out, piece by piece. */
const arrived: { characteristic: BluetoothRemoteGATTCharacteristic; bytes: Uint8Array }[] = [];
let arrival: (() => void) | null = null;
let current: { characteristic: BluetoothRemoteGATTCharacteristic; bytes: Uint8Array; offset: number } | null = null;

function releaseRead(): void {
  const next = heldReads.shift();
  if (next) next();
  else readPermits++;
}

/** The next value read through the gate (letting one read through if none has come yet). */
async function nextValue(timeout_ms: number, t: number): Promise<{ characteristic: BluetoothRemoteGATTCharacteristic; bytes: Uint8Array }> {
  if (!arrived.length) {
    releaseRead();
    await new Promise<void>((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`the page did not read the receiver value due at t=${t} s`)), timeout_ms);
      arrival = () => { clearTimeout(timer); resolve(); };
    });
  }
  return arrived.shift()!;
}

/** Hands the page the next `length` bytes of what was read, at session time t, as one characteristicvaluechanged. */
async function deliver(t: number, length: number, timeout_ms: number): Promise<void> {
  if (!current || current.offset >= current.bytes.length) current = { ...(await nextValue(timeout_ms, t)), offset: 0 };
  const { characteristic, bytes, offset } = current;
  if (bytes.length - offset < length) throw new Error(`the receiver value read for t=${t} s is shorter than its records`);
  const value = new DataView(bytes.buffer, bytes.byteOffset + offset, length);
  current.offset += length;
  runtime.setTime(t * 1000);
  Object.defineProperty(characteristic, 'value', { configurable: true, get: () => value });
  characteristic.dispatchEvent(new Event('characteristicvaluechanged', { bubbles: true }));
}

// iwer always reports a tracked position; a logged frame of lost tracking says `emulatedPosition`.
let emulatedPosition = false;
const frameClass = (window as unknown as { XRFrame?: { prototype: XRFrame } }).XRFrame;
if (frameClass) {
  const getViewerPose = frameClass.prototype.getViewerPose;
  frameClass.prototype.getViewerPose = function (this: XRFrame, space: XRReferenceSpace) {
    const pose = getViewerPose.call(this, space);
    if (pose && emulatedPosition) Object.defineProperty(pose, 'emulatedPosition', { value: true });
    return pose;
  };
}

const runtime: ReplayRuntime = {
  device,
  manual: false,
  setTime(ms) {
    virtualMs = ms;
  },
  step() {
    const callbacks = queue;
    queue = [];
    for (const cb of callbacks) cb(performance.now());
    return callbacks.length;
  },
  recenter() {
    device.recenter();
  },
  gateReads(uuid) {
    gatedUuid = uuid;
  },
  async play(rows, frameProbe, limits, draw) {
    const probe = new Function(`return (${frameProbe});`) as () => unknown;
    const result: PlayResult = { frames: [], xr_ms: 0, ble_ms: 0 };
    let lastXr = -1;
    rows.forEach((row, i) => { if (row[0] === PLAY_XR) lastXr = i; });
    for (const [i, row] of rows.entries()) {
      if (row[0] === PLAY_XR) {
        await backgroundSettled(limits.background_ms, row[1]!);
        drawing = draw === 'every' || i === lastXr;
        const f = frame(row, probe);
        drawing = true;
        result.xr_ms += f.step_ms;
        result.frames.push(f);
      } else if (row[0] === PLAY_BLE) {
        const started = realNow();
        await deliver(row[1]!, row[2]!, limits.read_ms);
        result.ble_ms += realNow() - started;
      } else {
        device.recenter();
      }
    }
    return result;
  },
};

/**
 * Waits while the page has nearby queries or model loads in flight (`campataAr.backgroundWork`):
 * the session clock holds still meanwhile, so models appear at the same session time however fast
 * the machine replays.
 */
async function backgroundSettled(timeout_ms: number, t: number): Promise<void> {
  const work = () => (window as unknown as { campataAr?: { backgroundWork?: number } }).campataAr?.backgroundWork ?? 0;
  if (work() === 0) return;
  const deadline = realNow() + timeout_ms;
  while (work() > 0) {
    if (realNow() > deadline) throw new Error(`the page's nearby query or model loads did not finish in ${timeout_ms / 1000} s (at t=${t} s)`);
    await new Promise((resolve) => setTimeout(resolve, 2));
  }
}

/** One animation frame of an XR row; what the page reports, and the frame's wall time. */
function frame(r: number[], probe: () => unknown): { step_ms: number } {
  emulatedPosition = r[9] === 1;
  device.position.set(r[2]!, r[3]!, r[4]!);
  device.quaternion.set(r[5]!, r[6]!, r[7]!, r[8]!);
  runtime.setTime(r[1]! * 1000);
  const started = realNow();
  runtime.step();
  const step_ms = realNow() - started;
  return { ...(probe() as object), step_ms };
}

window.requestAnimationFrame = (callback: FrameRequestCallback): number => {
  if (!runtime.manual) return realRaf(callback);
  queue.push(callback);
  return queue.length;
};

// The gate: reads of the receiver's characteristic wait until `play` lets one through, and what they
// read is kept from the page (Web Bluetooth §5.6.4 fires characteristicvaluechanged for a read's
// value before its promise settles: a listener put ahead of the page's stops it) until `play` hands
// it out in its recorded pieces. The first listener on each characteristic is this one.
const characteristicClass = (window as unknown as { BluetoothRemoteGATTCharacteristic?: { prototype: BluetoothRemoteGATTCharacteristic } }).BluetoothRemoteGATTCharacteristic;
if (characteristicClass) {
  const proto = characteristicClass.prototype;
  const readValue = proto.readValue;
  proto.readValue = async function (this: BluetoothRemoteGATTCharacteristic) {
    if (gatedUuid !== null && this.uuid === gatedUuid) {
      if (readPermits > 0) readPermits--;
      else await new Promise<void>((resolve) => heldReads.push(resolve));
    }
    return readValue.call(this);
  };
  const readValueAttribute = Object.getOwnPropertyDescriptor(proto, 'value')!.get!;
  const addEventListener = proto.addEventListener;
  const kept = new WeakSet<BluetoothRemoteGATTCharacteristic>();
  proto.addEventListener = function (this: BluetoothRemoteGATTCharacteristic, ...args: Parameters<typeof addEventListener>) {
    if (args[0] === 'characteristicvaluechanged' && !kept.has(this)) {
      kept.add(this);
      addEventListener.call(this, 'characteristicvaluechanged', (event: Event) => {
        if (!event.isTrusted || this.uuid !== gatedUuid) return;
        event.stopImmediatePropagation();
        const view = readValueAttribute.call(this) as DataView;
        arrived.push({ characteristic: this, bytes: new Uint8Array(view.buffer.slice(view.byteOffset, view.byteOffset + view.byteLength)) });
        arrival?.();
        arrival = null;
      });
    }
    addEventListener.apply(this, args);
  };
}

// Frames that do not draw: their draw and clear calls are dropped (see `play`).
let drawing = true;
// The emulated device saves and restores the clear values around its clear every frame; each
// getParameter of them waits for the GPU process. The values the page set are known here (a context
// starts with zeros and a depth of 1), so they are answered without asking the GPU.
const clearValues = new WeakMap<object, { color: Float32Array; depth: number; stencil: number }>();
for (const name of ['WebGLRenderingContext', 'WebGL2RenderingContext'] as const) {
  const proto = (window as unknown as Record<string, { prototype: Record<string, unknown> } | undefined>)[name]?.prototype;
  if (!proto) continue;
  type Method = (...a: unknown[]) => unknown;
  for (const method of ['clear', 'drawArrays', 'drawElements', 'drawArraysInstanced', 'drawElementsInstanced', 'drawRangeElements', 'blitFramebuffer']) {
    const real = proto[method] as Method | undefined;
    if (typeof real !== 'function') continue;
    proto[method] = function (this: unknown, ...args: unknown[]) {
      if (drawing) return real.apply(this, args);
    };
  }
  const state = (gl: object) => {
    let s = clearValues.get(gl);
    if (!s) clearValues.set(gl, (s = { color: new Float32Array(4), depth: 1, stencil: 0 }));
    return s;
  };
  const clearColor = proto.clearColor as Method, clearDepth = proto.clearDepth as Method, clearStencil = proto.clearStencil as Method;
  const getParameter = proto.getParameter as Method;
  proto.clearColor = function (this: object, r: number, g: number, b: number, a: number) {
    state(this).color.set([r, g, b, a].map((v) => Math.min(1, Math.max(0, v))));
    return clearColor.call(this, r, g, b, a);
  };
  proto.clearDepth = function (this: object, depth: number) {
    state(this).depth = Math.min(1, Math.max(0, depth));
    return clearDepth.call(this, depth);
  };
  proto.clearStencil = function (this: object, stencil: number) {
    state(this).stencil = stencil;
    return clearStencil.call(this, stencil);
  };
  proto.getParameter = function (this: WebGLRenderingContext, pname: number) {
    if (pname === this.COLOR_CLEAR_VALUE) return new Float32Array(state(this).color);
    if (pname === this.DEPTH_CLEAR_VALUE) return state(this).depth;
    if (pname === this.STENCIL_CLEAR_VALUE) return state(this).stencil;
    return getParameter.call(this, pname);
  };
}

window.__campataReplay = runtime;
