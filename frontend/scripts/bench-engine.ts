/**
 * Engine cost per XR frame in Node: a deterministic 10-minute walk at 60 Hz with 1 Hz fixes, and the
 * same with a 5 Hz receiver, fed to each estimator; a frame's cost is the time to feed the fixes that arrived since the previous
 * frame, the frame itself, and to read the estimate out. Prints µs/frame p50/p95/p99/max/mean
 * (target: under 50 µs per frame) and how many frames took over 4 ms (a quarter of a 60 Hz frame: a
 * stall the page would show; garbage collection of the benchmark's own records can cause a few) and
 * writes JSON to bench/out/engine.json beside the repository's
 * other benchmark figures.
 *
 * Run: cd frontend && npx tsx scripts/bench-engine.ts [--minutes 10]
 */
import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createEstimator, ESTIMATORS } from '../src/registration/index.ts';
import { makeWalk } from '../src/registration/testing/walk.ts';

const args = process.argv.slice(2);
const mi = args.indexOf('--minutes');
const minutes = mi >= 0 ? Number(args[mi + 1]) : 10;

const walkAt = (fixHz: number) => makeWalk({
  seed: 1, duration_s: minutes * 60, xrHz: 60, yaw_xrToEnu_deg: 37, latency_s: 0.18, hacc_m: 0.018,
  origin: { lat: 40.86919, lon: 14.25741, h: 148.5 }, reset_s: minutes * 30, fixHz,
});

function pct(sorted: Float64Array, p: number): number {
  return sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))]!;
}

const results: Record<string, Record<string, unknown>> = {};
for (const fixHz of [1, 5]) {
  const walk = walkAt(fixHz);
  for (const name of ESTIMATORS) {
    for (let warm = 0; warm < 2; warm++) {
      const est = createEstimator(name, {}, 46);
      const costs: number[] = [];
      let t0 = process.hrtime.bigint();
      let sink = 0;
      for (const r of walk.records) {
        if (r.type === 'fix') est.feedFix(r);
        else if (r.type === 'reset') est.feedReset(r);
        else {
          est.feedXr(r);
          const o = est.output();
          sink += o.pose ? o.pose.lat : 0;
          const t1 = process.hrtime.bigint();
          costs.push(Number(t1 - t0) / 1000);
          t0 = process.hrtime.bigint();
        }
      }
      if (warm === 0) continue; // first pass warms the JIT
      const sorted = Float64Array.from(costs).sort();
      const mean = costs.reduce((a, b) => a + b, 0) / costs.length;
      const row = {
        frames: costs.length,
        p50_us: pct(sorted, 0.5),
        p95_us: pct(sorted, 0.95),
        p99_us: pct(sorted, 0.99),
        max_us: sorted[sorted.length - 1]!,
        mean_us: mean,
        frames_over_4ms: costs.filter((c) => c > 4000).length,
        target_us: 50,
      };
      (results[name] ??= {})[`${fixHz}hz`] = row;
      console.log(
        `${name.padEnd(8)} ${row.frames} frames (${minutes} min at 60 Hz, ${fixHz} Hz fixes, one reset): ` +
          `p50 ${row.p50_us.toFixed(1)} µs  p95 ${row.p95_us.toFixed(1)} µs  p99 ${row.p99_us.toFixed(1)} µs  ` +
          `max ${row.max_us.toFixed(0)} µs  mean ${row.mean_us.toFixed(1)} µs per frame (target < 50); ${row.frames_over_4ms} frames over 4 ms` + (sink === 0.5 ? ' ' : ''),
      );
    }
  }
}
const out = resolve(dirname(fileURLToPath(import.meta.url)), '../../bench/out/engine.json');
mkdirSync(dirname(out), { recursive: true });
writeFileSync(out, JSON.stringify({ benchmark: 'engine', node: process.version, minutes, estimators: results }, null, 1) + '\n');
console.log(`wrote ${out}`);
