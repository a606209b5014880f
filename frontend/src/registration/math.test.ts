/** Small geometric helpers of the engine, against hand-worked values. */
import { describe, expect, it } from 'vitest';
import { crossSpread } from './math.ts';

describe('crossSpread', () => {
  it('is 0 on a line and 1 on a square, whatever their direction', () => {
    expect(crossSpread([0, 1, 2, 5], [0, 2, 4, 10])).toBeCloseTo(0, 12);
    expect(crossSpread([0, 1, 1, 0], [0, 0, 1, 1])).toBeCloseTo(1, 12);
    expect(crossSpread([1, 0, -1, 0], [0, 1, 0, -1])).toBeCloseTo(1, 12);
  });

  it('gives sqrt(minor / major) of an L, rotated or not', () => {
    // (0,0) (1,0) (2,0) (2,1): sxx 2.75, syy 0.75, sxy 0.75 -> principal 3 and 0.5.
    const x = [0, 1, 2, 2], y = [0, 0, 0, 1];
    expect(crossSpread(x, y)).toBeCloseTo(Math.sqrt(0.5 / 3), 12);
    const c = Math.cos(0.5), s = Math.sin(0.5);
    expect(crossSpread(x.map((v, i) => c * v - s * y[i]! + 7), x.map((v, i) => s * v + c * y[i]! - 3))).toBeCloseTo(Math.sqrt(0.5 / 3), 12);
  });

  it('is 0 without two distinct points', () => {
    expect(crossSpread([], [])).toBe(0);
    expect(crossSpread([3], [4])).toBe(0);
    expect(crossSpread([3, 3], [4, 4])).toBe(0);
  });
});
