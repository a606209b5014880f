/**
 * The search for the receiver's latency, run a few candidates at a time so that no fix stalls the
 * page: a full search solves the alignment some twenty times over up to 300 fixes (20-30 ms in one
 * go, two dropped XR frames), spread over consecutive fixes it costs a bounded amount per fix.
 *
 * The search itself: the cost at the current latency; on a wide search a coarse grid over
 * [0, maxLatency]; then the fine grid around the best coarse value (or, on a narrow search, around
 * the current one); then a parabola through the best fine value and its neighbours. The caller
 * evaluates every candidate on the same fixes, so the costs compare.
 */

export interface LatencyPlan {
  /** Latency in use, seconds. */
  current: number;
  /** Search the whole range (else only within three fine steps of the current value). */
  wide: boolean;
  /** Fine step, seconds; the coarse step is max(step, 0.1). */
  step_s: number;
  max_s: number;
}

export interface LatencyResult {
  /** Lowest-cost latency (parabola-refined), seconds. */
  best: number;
  bestCost: number;
  /** Cost at the plan's current latency. */
  currentCost: number;
}

export class LatencySearch {
  private readonly queue: number[];
  private phase: 'coarse' | 'fine' | 'done' = 'coarse';
  private currentCost = Number.NaN;
  private best: number;
  private bestCost = Infinity;
  private coarseBest: number;
  private coarseCost = Infinity;
  private readonly fine: [number, number][] = [];
  private outcome: LatencyResult | null = null;

  constructor(private readonly plan: LatencyPlan) {
    this.best = plan.current;
    this.coarseBest = plan.current;
    this.queue = [plan.current];
    if (plan.wide) for (let lag = 0; lag <= plan.max_s + 1e-9; lag += this.coarseStep) this.queue.push(lag);
  }

  private get coarseStep(): number {
    return Math.max(this.plan.step_s, 0.1);
  }

  /** The finished search's result, or null while candidates remain. */
  get result(): LatencyResult | null {
    return this.outcome;
  }

  /** Evaluate up to `n` candidates with `cost`; true once the search is complete. */
  advance(cost: (lag_s: number) => number, n: number): boolean {
    for (let k = 0; k < n && this.phase !== 'done'; k++) {
      const lag = this.queue.shift();
      if (lag === undefined) {
        this.nextPhase();
        k--;
        continue;
      }
      const c = cost(lag);
      if (this.phase === 'coarse') {
        if (Number.isNaN(this.currentCost)) {
          this.currentCost = c;
          this.bestCost = c;
          this.coarseCost = c;
        } else if (c < this.coarseCost) {
          this.coarseCost = c;
          this.coarseBest = lag;
        }
      } else {
        this.fine.push([lag, c]);
      }
      if (c < this.bestCost) {
        this.bestCost = c;
        this.best = lag;
      }
    }
    // The last fine candidate done: finish now, so the result is there without another call.
    if (this.phase === 'fine' && this.queue.length === 0) this.nextPhase();
    return this.phase === 'done';
  }

  private nextPhase(): void {
    const p = this.plan;
    if (this.phase === 'coarse') {
      this.phase = 'fine';
      const half = p.wide ? this.coarseStep : 3 * p.step_s;
      const lo = Math.max(0, this.coarseBest - half);
      for (let lag = lo; lag <= Math.min(p.max_s, this.coarseBest + half) + 1e-9; lag += p.step_s) this.queue.push(lag);
      return;
    }
    this.phase = 'done';
    let best = this.best;
    const k = this.fine.findIndex(([lag]) => lag === best);
    if (k > 0 && k < this.fine.length - 1) {
      const cm = this.fine[k - 1]![1], c1 = this.fine[k]![1], cp = this.fine[k + 1]![1];
      const den = cm - 2 * c1 + cp;
      if (den > 0) best += (0.5 * (cm - cp) * p.step_s) / den;
    }
    this.outcome = { best, bestCost: this.bestCost, currentCost: this.currentCost };
  }
}
