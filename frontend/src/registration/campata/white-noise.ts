/**
 * The white part of the fixes' error, learnt from the fixes themselves: what the registration
 * filter (./filter.ts) cannot take as the receiver's slowly varying error or as VIO drift.
 *
 * The filter models an RTK fixed solution's error as correlated over a minute. A receiver (or the
 * latency jitter, or hand motion between the fix and the VIO pose it is matched to) can also add
 * noise that is white from fix to fix; unmodelled, it shows as innovations the filter explains with
 * VIO noise it does not have (a yaw or drift that wanders), and the bank (./bank.ts) would move to
 * its noisiest models. Over three consecutive fixes the second difference of the residual
 * r = g − R(θ) a (fix minus the VIO position it is matched to, turned by the registration's yaw) cancels what varies slowly: the
 * receiver's correlated error, a drift rate and a latency that are constant over a few seconds, a
 * small yaw error times a steady walk. Of white noise of variance σ² per axis it keeps
 * 1² + 2² + 1² = 6 σ². The estimate is robust (1.4826 × the median absolute second difference,
 * squared, over 6), so a multipath jump or a turn does not inflate it.
 */

/** Second differences kept per axis. */
const KEEP = 60;
/** Second differences needed before the estimate is used. */
const MIN_SAMPLES = 10;
/** Consecutive fixes whose intervals differ by more than this ratio are not differenced (a gap). */
const MAX_INTERVAL_RATIO = 1.5;

export class WhiteNoiseEstimate {
  private readonly last: { t: number; gx: number; gy: number; ax: number; ay: number; frame: number }[] = [];
  private readonly d2: number[] = [];
  private cached: number | null = null;

  /**
   * A fix at device time t: its ENU position (gx, gy) and the level-frame VIO position it is matched
   * to (ax, ay), under the registration's yaw; `frame` counts the events that re-express the VIO
   * positions (a reset's bridge): fixes of different frames are not differenced.
   */
  push(t: number, gx: number, gy: number, ax: number, ay: number, yaw: number, frame: number): void {
    const l = this.last;
    if (l.length && (!(t > l[l.length - 1]!.t) || l[l.length - 1]!.frame !== frame)) l.length = 0;
    l.push({ t, gx, gy, ax, ay, frame });
    if (l.length > 3) l.shift();
    if (l.length < 3) return;
    const [a, b, c] = l as [typeof l[0], typeof l[0], typeof l[0]];
    const h1 = b.t - a.t, h2 = c.t - b.t;
    if (Math.max(h1, h2) > MAX_INTERVAL_RATIO * Math.min(h1, h2) || Math.max(h1, h2) > 3) return;
    // One yaw for the three: the second difference of R a is R times that of a.
    const cs = Math.cos(yaw), sn = Math.sin(yaw);
    const vx = c.ax - 2 * b.ax + a.ax, vy = c.ay - 2 * b.ay + a.ay;
    this.d2.push(
      Math.abs(c.gx - 2 * b.gx + a.gx - (cs * vx - sn * vy)),
      Math.abs(c.gy - 2 * b.gy + a.gy - (sn * vx + cs * vy)),
    );
    while (this.d2.length > 2 * KEEP) this.d2.shift();
    this.cached = null;
  }

  /** Variance per axis of the white part, m^2 (0 until enough differences). */
  get variance(): number {
    if (this.d2.length < MIN_SAMPLES) return 0;
    if (this.cached === null) {
      const s = this.d2.slice().sort((x, y) => x - y);
      const m = s.length >> 1;
      const med = s.length % 2 ? s[m]! : 0.5 * (s[m - 1]! + s[m]!);
      this.cached = (1.4826 * med) ** 2 / 6;
    }
    return this.cached;
  }
}
