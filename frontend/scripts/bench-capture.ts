/**
 * Photo capture benchmark (headless Chromium on this machine, Chromium's fake camera behind
 * getUserMedia): prints measured figures, asserts nothing. Against a real platform (`campata demo`,
 * the built client) on loopback, through the replay harness: an open-sky session over the demo
 * viaduct replayed until the page is registered, then the shutter pressed in the page.
 *
 * - Shutter to upload acknowledged (the platform's 201 and the photo out of the queue), wall time,
 *   p50/p95 over --shots presses, one after the other.
 * - Main-thread cost of a capture, from a Chrome trace of the presses (main-thread-tasks.ts): the
 *   longest main-thread task of each capture in wall time and the most CPU time one task took,
 *   p50/p95/max, and the tasks over 50 ms. (A ping loop in the page, as for the 12 MP figure below,
 *   keeps a core busy itself and on this 2-core machine makes the tasks it measures longer.)
 * - The encoder worker on a 12 MP frame (4000 x 3000, drawn in the page): the worker's encode +
 *   pose + hash time and the page's longest event-loop stall meanwhile.
 * - Session recording per XR frame: the cost of appending one viewer pose to the page's recorder
 *   (its sorting and IndexedDB chunk writes included, when they fall on that frame), p50/p95/max over
 *   --frames frames at 60 Hz of record time.
 *
 *     cd frontend && npx tsx scripts/bench-capture.ts [--shots 20]
 */

import { percentile } from '../e2e/replay/truth.ts';
import { cpu_ms, postedBy, TRACE_CATEGORIES, tasksAfterMarks, wall_ms } from './main-thread-tasks.ts';
import { openRegisteredArPage } from './registered-ar-page.ts';

const arg = (name: string, fallback: number) => {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? Number(process.argv[i + 1]) : fallback;
};
const SHOTS = arg('shots', 20);
const FRAMES = arg('frames', 36_000);

/** In the page: the longest event-loop stall (ms) while `work` runs, and the Long Tasks seen. */
const MEASURE_IN_PAGE = `
window.__campataStall = async (work) => {
  let last = Date.now(), worst = 0, running = true, longTasks = 0;
  const channel = new MessageChannel();
  channel.port1.onmessage = () => { const now = Date.now(); worst = Math.max(worst, now - last); last = now; if (running) channel.port2.postMessage(0); };
  channel.port2.postMessage(0);
  const observer = new PerformanceObserver((list) => { longTasks += list.getEntries().length; });
  try { observer.observe({ type: 'longtask', buffered: false }); } catch {}
  const started = Date.now();
  const value = await work();
  const elapsed_ms = Date.now() - started;
  running = false;
  observer.disconnect();
  return { value, elapsed_ms, stall_ms: worst, longTasks };
};`;

async function main(): Promise<void> {
  const { browser, replay, close } = await openRegisteredArPage();
  try {
    const page = replay.page;
    await page.evaluate(MEASURE_IN_PAGE);
    const mode = await page.evaluate(() => (window as unknown as { campataAr: { frame: { mode: string } } }).campataAr.frame.mode);

    const shots: { elapsed_ms: number; width: number; height: number; encode_ms: number }[] = [];
    await browser.startTracing(page, { categories: TRACE_CATEGORIES });
    for (let k = 0; k < SHOTS; k++) {
      shots.push(await page.evaluate(async (k) => {
        type Ar = { capture: { taken: number; last: { width: number; height: number; encode_ms: number } }; uploads: { current: { waiting: number; uploaded: number } } };
        const ar = (window as unknown as { campataAr: Ar }).campataAr;
        const before = ar.uploads.current.uploaded;
        performance.mark(`campata:shot:${k}`);
        const started = Date.now();
        (document.querySelector('#shutter') as HTMLButtonElement).click();
        while (ar.uploads.current.uploaded === before) await new Promise((resolve) => setTimeout(resolve, 1));
        return { elapsed_ms: Date.now() - started, width: ar.capture.last.width, height: ar.capture.last.height, encode_ms: ar.capture.last.encode_ms };
      }, k));
    }
    const { marks } = tasksAfterMarks(await browser.stopTracing(), 'campata:shot:');

    // 12 MP through the page's encoder worker (the fake camera gives less), with a pose to write.
    const big: { stall_ms: number; elapsed_ms: number; encode_ms: number; bytes: number }[] = [];
    for (let k = 0; k < 5; k++) {
      big.push(await page.evaluate(async () => {
        const canvas = new OffscreenCanvas(4000, 3000);
        const g = canvas.getContext('2d')!;
        for (let y = 0; y < 3000; y += 50) for (let x = 0; x < 4000; x += 50) { g.fillStyle = `rgb(${(x * 7) % 255},${(y * 3) % 255},${(x + y) % 255})`; g.fillRect(x, y, 50, 50); }
        const bitmap = await createImageBitmap(canvas);
        type Encoder = { encode(b: ImageBitmap, pose: unknown): Promise<{ encode_ms: number; jpeg: Blob }> };
        const encoder = (window as unknown as { campataAr: { encoder: Encoder } }).campataAr.encoder;
        const stall = (window as unknown as { __campataStall: (w: () => Promise<{ encode_ms: number; jpeg: Blob }>) => Promise<{ value: { encode_ms: number; jpeg: Blob }; elapsed_ms: number; stall_ms: number }> }).__campataStall;
        const pose = {
          latitudeDeg: 40.86919, longitudeDeg: 14.25741, altitudeMslM: 20, q_cameraToEnu: { x: 0.5, y: 0.5, z: 0.5, w: 0.5 },
          intrinsics: { widthPx: 4000, heightPx: 3000, fxPx: 3000, fyPx: 3000, cxPx: 2000, cyPx: 1500 },
          registrationMode: 'rtk', positionUncertaintyM: 0.02, headingUncertaintyDeg: 0.1, captureTimeMs: Date.now(),
        };
        const r = await stall(() => encoder.encode(bitmap, pose));
        return { stall_ms: r.stall_ms, elapsed_ms: r.elapsed_ms, encode_ms: r.value.encode_ms, bytes: r.value.jpeg.size };
      }));
    }

    const elapsed = shots.map((s) => s.elapsed_ms);
    const longest = marks.map((m) => wall_ms(m.longest)), busiest = marks.map((m) => cpu_ms(m.busiest));
    const encode = shots.map((s) => s.encode_ms);
    console.log(`capture benchmark: ${SHOTS} shots, fake camera ${shots[0]?.width}x${shots[0]?.height}, engine mode ${mode}, loopback platform`);
    console.log(`  shutter -> upload acknowledged: p50 ${percentile(elapsed, 50).toFixed(0)} ms, p95 ${percentile(elapsed, 95).toFixed(0)} ms, max ${Math.max(...elapsed)} ms`);
    console.log(`  worker encode + pose + hash: p50 ${percentile(encode, 50).toFixed(1)} ms, p95 ${percentile(encode, 95).toFixed(1)} ms`);
    console.log(`  main thread per capture (trace): longest task p50 ${percentile(longest, 50).toFixed(1)} ms, p95 ${percentile(longest, 95).toFixed(1)} ms, max ${Math.max(...longest).toFixed(1)} ms wall; most CPU in one task p50 ${percentile(busiest, 50).toFixed(1)} ms, max ${Math.max(...busiest).toFixed(1)} ms; tasks over 50 ms: ${marks.reduce((n, m) => n + m.over50, 0)}; slowest posted by ${postedBy(marks.reduce((a, b) => (wall_ms(b.longest) > wall_ms(a.longest) ? b : a)).longest)}`);
    // Recording: one XR record per frame appended to the running recording, timed on the real clock
    // (the replay runtime moves performance.now; Performance.prototype.now is the browser's).
    const recording = await page.evaluate(async (frames) => {
      type Rec = { append(r: unknown): void; records: number };
      const recorder = (window as unknown as { campataAr: { recorder: Rec } }).campataAr.recorder;
      const realNow = Performance.prototype.now;
      const costs = new Float64Array(frames);
      const t0 = 1000;
      for (let i = 0; i < frames; i++) {
        const a = i * 0.001;
        const record = { type: 'xr', t: t0 + i / 60, position: { x: Math.sin(a), y: 1.6, z: -i * 0.02 }, orientation: { x: 0, y: Math.sin(a / 2), z: 0, w: Math.cos(a / 2) } };
        const started = realNow.call(performance);
        recorder.append(record);
        costs[i] = realNow.call(performance) - started;
      }
      const sorted = [...costs].sort((x, y) => x - y);
      const n = sorted.length;
      return { resolution: sorted.find((c) => c > 0) ?? 0, p50: sorted[Math.ceil(0.5 * n) - 1]!, p95: sorted[Math.ceil(0.95 * n) - 1]!, p99: sorted[Math.ceil(0.99 * n) - 1]!, max: sorted[n - 1]!, records: recorder.records };
    }, FRAMES);

    const bigEncode = big.map((b) => b.encode_ms), bigStall = big.map((b) => b.stall_ms);
    console.log(`  12 MP (4000x3000) through the encoder worker, ${big.length} runs: encode + pose + hash p50 ${percentile(bigEncode, 50).toFixed(0)} ms (JPEG ${(big[0]!.bytes / 1e6).toFixed(1)} MB); longest main-thread stall meanwhile p50 ${percentile(bigStall, 50)} ms, max ${Math.max(...bigStall)} ms`);
    console.log(`  recording per XR frame (${FRAMES} frames): p50 ${(recording.p50 * 1000).toFixed(1)} us, p95 ${(recording.p95 * 1000).toFixed(1)} us, p99 ${(recording.p99 * 1000).toFixed(1)} us, max ${recording.max.toFixed(2)} ms; the page clock's resolution ${(recording.resolution * 1000).toFixed(1)} us`);
  } finally {
    await close();
  }
}

void main().catch((error) => {
  console.error(error);
  process.exitCode = 1;
});
