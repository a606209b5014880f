/**
 * The recent VIO track: XR viewer positions by time, with linear interpolation at any time inside
 * the kept span and the horizontal distance walked (for drift models and distance-bounded windows).
 *
 * Storage is a growable ring of typed arrays; appending is O(1) amortised, lookup by time is a binary
 * search. Positions are kept in the XR frame of the current tracking session; `applyRigid` rewrites
 * them when a reference-space reset is bridged.
 */

/** Minimum horizontal step counted as walking, metres: frame noise below this does not add distance. */
const STEP_FOR_DISTANCE_M = 0.05;

export class VioTrack {
  private cap: number;
  private start = 0;
  private len = 0;
  private t: Float64Array;
  private x: Float64Array;
  private y: Float64Array;
  private z: Float64Array;
  /** Horizontal distance walked at each sample, metres. */
  private s: Float64Array;
  private lastCountedX = Number.NaN;
  private lastCountedZ = Number.NaN;
  private walked_m = 0;

  constructor(initialCapacity = 4096) {
    this.cap = initialCapacity;
    this.t = new Float64Array(this.cap);
    this.x = new Float64Array(this.cap);
    this.y = new Float64Array(this.cap);
    this.z = new Float64Array(this.cap);
    this.s = new Float64Array(this.cap);
  }

  get length(): number {
    return this.len;
  }

  /** Horizontal distance walked so far (in this and earlier bridged tracking sessions), metres. */
  get distance_m(): number {
    return this.walked_m;
  }

  get firstTime(): number {
    return this.len ? this.t[this.start]! : Number.NaN;
  }

  get lastTime(): number {
    return this.len ? this.t[(this.start + this.len - 1) % this.cap]! : Number.NaN;
  }

  private grow(): void {
    const n = this.cap * 2;
    const copy = (a: Float64Array): Float64Array => {
      const b = new Float64Array(n);
      for (let i = 0; i < this.len; i++) b[i] = a[(this.start + i) % this.cap]!;
      return b;
    };
    this.t = copy(this.t);
    this.x = copy(this.x);
    this.y = copy(this.y);
    this.z = copy(this.z);
    this.s = copy(this.s);
    this.start = 0;
    this.cap = n;
  }

  /** Append a sample (t must not decrease). */
  push(t: number, x: number, y: number, z: number): void {
    if (this.len === this.cap) this.grow();
    if (Number.isNaN(this.lastCountedX)) {
      this.lastCountedX = x;
      this.lastCountedZ = z;
    } else {
      const d = Math.hypot(x - this.lastCountedX, z - this.lastCountedZ);
      if (d >= STEP_FOR_DISTANCE_M) {
        this.walked_m += d;
        this.lastCountedX = x;
        this.lastCountedZ = z;
      }
    }
    const i = (this.start + this.len) % this.cap;
    this.t[i] = t;
    this.x[i] = x;
    this.y[i] = y;
    this.z[i] = z;
    this.s[i] = this.walked_m;
    this.len++;
  }

  /** Drop samples older than t_s (keeps one sample at or before it for interpolation). */
  trimBefore(t_s: number): void {
    while (this.len > 2 && this.t[(this.start + 1) % this.cap]! <= t_s) {
      this.start = (this.start + 1) % this.cap;
      this.len--;
    }
  }

  /** Index (0..len-1, logical) of the last sample with time <= t, or -1. */
  private indexAtOrBefore(t: number): number {
    let lo = 0;
    let hi = this.len - 1;
    if (this.len === 0 || this.t[this.start]! > t) return -1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (this.t[(this.start + mid) % this.cap]! <= t) lo = mid;
      else hi = mid - 1;
    }
    return lo;
  }

  /**
   * Position at time t by linear interpolation, written into out[0..2] (XR frame), and the walked
   * distance at t in out[3]. Returns false when t is outside the kept span (by more than
   * `tolerance_s` at the ends, where the end sample is used).
   */
  at(t: number, out: number[], tolerance_s = 0.05): boolean {
    if (this.len === 0) return false;
    const k = this.indexAtOrBefore(t);
    if (k < 0) {
      if (this.t[this.start]! - t > tolerance_s) return false;
      this.read(0, out);
      return true;
    }
    if (k === this.len - 1) {
      if (t - this.t[(this.start + k) % this.cap]! > tolerance_s) return false;
      this.read(k, out);
      return true;
    }
    const i = (this.start + k) % this.cap;
    const j = (this.start + k + 1) % this.cap;
    const t0 = this.t[i]!;
    const t1 = this.t[j]!;
    const u = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
    out[0] = this.x[i]! + u * (this.x[j]! - this.x[i]!);
    out[1] = this.y[i]! + u * (this.y[j]! - this.y[i]!);
    out[2] = this.z[i]! + u * (this.z[j]! - this.z[i]!);
    out[3] = this.s[i]! + u * (this.s[j]! - this.s[i]!);
    return true;
  }

  private read(k: number, out: number[]): void {
    const i = (this.start + k) % this.cap;
    out[0] = this.x[i]!;
    out[1] = this.y[i]!;
    out[2] = this.z[i]!;
    out[3] = this.s[i]!;
  }

  /**
   * Re-express every kept position in a new XR frame: p' = Ry(yaw) p + d (a rotation about the XR
   * vertical and a translation), used to bridge a reference-space reset.
   */
  applyRigid(yaw_rad: number, dx: number, dy: number, dz: number): void {
    const c = Math.cos(yaw_rad);
    const s = Math.sin(yaw_rad);
    for (let k = 0; k < this.len; k++) {
      const i = (this.start + k) % this.cap;
      const x = this.x[i]!;
      const z = this.z[i]!;
      // Ry(yaw): x' = c x + s z, z' = -s x + c z
      this.x[i] = c * x + s * z + dx;
      this.y[i] = this.y[i]! + dy;
      this.z[i] = -s * x + c * z + dz;
    }
    if (!Number.isNaN(this.lastCountedX)) {
      const x = this.lastCountedX;
      const z = this.lastCountedZ;
      this.lastCountedX = c * x + s * z + dx;
      this.lastCountedZ = -s * x + c * z + dz;
    }
  }

  /** Forget everything (a reset that cannot be bridged). Walked distance is kept. */
  clear(): void {
    this.start = 0;
    this.len = 0;
    this.lastCountedX = Number.NaN;
    this.lastCountedZ = Number.NaN;
  }
}
