/**
 * The latency search: finds the minimum of the cost over the whole range (wide) or near the current
 * value (narrow), and gives the same answer however its candidates are spread over fixes.
 */
import { describe, expect, it } from 'vitest';
import { LatencySearch, type LatencyPlan } from './latency.ts';

const PLAN: LatencyPlan = { current: 0.18, wide: true, step_s: 0.02, max_s: 1 };

/** A quadratic cost with its minimum at `at` (the parabola refinement is exact on it). */
const bowl = (at: number) => (lag: number) => 100 * (lag - at) ** 2 + 3;

function runAll(plan: LatencyPlan, cost: (lag: number) => number, perCall: number): { calls: number; lags: number[]; search: LatencySearch } {
  const search = new LatencySearch(plan);
  const lags: number[] = [];
  let calls = 0;
  while (!search.advance((lag) => (lags.push(lag), cost(lag)), perCall)) {
    calls++;
    if (calls > 1000) throw new Error('search does not finish');
  }
  return { calls: calls + 1, lags, search };
}

describe('latency search', () => {
  it('finds a latency far from the current one on a wide search', () => {
    const { search, lags } = runAll(PLAN, bowl(0.437), 1000);
    const r = search.result!;
    expect(r.best).toBeCloseTo(0.437, 9);
    expect(r.currentCost).toBeCloseTo(bowl(0.437)(0.18), 12);
    expect(r.bestCost).toBeLessThan(r.currentCost);
    // The current value, 11 coarse values (0-1 s by 0.1 s), 11 fine values around the best coarse one.
    expect(lags.length).toBe(23);
    expect(lags[0]).toBe(0.18);
  });

  it('stays within three steps of the current value on a narrow search', () => {
    const { search, lags } = runAll({ ...PLAN, wide: false }, bowl(0.8), 1000);
    expect(lags.length).toBe(8);
    for (const lag of lags) expect(Math.abs(lag - 0.18)).toBeLessThanOrEqual(0.06 + 1e-9);
    // The edge of the fine grid, not refined past it.
    expect(search.result!.best).toBeCloseTo(0.24, 9);
  });

  it('gives the same answer one candidate per fix as all at once', () => {
    const cost = (lag: number) => Math.abs(Math.sin(7 * lag)) + (lag - 0.52) ** 2;
    const once = runAll(PLAN, cost, 1000);
    const spread = runAll(PLAN, cost, 1);
    expect(spread.lags).toEqual(once.lags);
    expect(spread.search.result).toEqual(once.search.result);
    expect(once.calls).toBe(1);
    // One candidate per call: as many calls as candidates.
    expect(spread.calls).toBe(spread.lags.length);
  });

  it('keeps the current latency when nothing is better', () => {
    const { search } = runAll(PLAN, bowl(0.18), 3);
    expect(search.result!.best).toBeCloseTo(0.18, 9);
    expect(search.result!.bestCost).toBeCloseTo(search.result!.currentCost, 12);
  });
});
