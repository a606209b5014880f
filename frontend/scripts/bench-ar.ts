/**
 * AR page benchmark (`make bench`, headless Chromium on this machine): prints measured figures,
 * asserts nothing. Against a real platform (`campata demo`, the built client), through the replay
 * harness (e2e/replay), on a simulated open-sky session over the demo viaduct.
 *
 * - Model ready after the first fix (the page asks for the nearby models then, loads them in its
 *   worker and adds them to the scene): cold (empty cache) and cached (second visit), for the
 *   demo viaduct and for the largest IFC under ../shared/data/ifc, placed at the same site.
 *   "Start AR" to first hologram is the larger of this and the registration time (session
 *   seconds, from the registration benchmark), since the fixes start with the session.
 * - Main-thread time per XR frame of the page's own work (engine + placement + HUD, User Timing),
 *   and the wall time of each frame's callbacks including three.js's WebGL calls.
 * - Page memory once the demo viaduct is shown (the target's JS heap + wasm): the page's JS heap
 *   (CDP), the parsing worker's JS heap and web-ifc's wasm memory (asked of the worker), and the
 *   renderer processes' resident memory (all of the page, with SwiftShader's GPU buffers).
 * - Replay speed: a ten-minute viaduct session (1 Hz receiver) and a six-minute 5 Hz one through
 *   the page with a screenshot every 30 s, as `npm run replay-page` takes them: the wall time of
 *   the replay itself and of the whole run (opening the page, connecting, starting AR included).
 *
 *     cd frontend && npx tsx scripts/bench-ar.ts [--seconds 60]
 */

import { readFile, readdir, stat, writeFile, mkdir } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import { chromium, type Browser, type BrowserContext } from '@playwright/test';
import { simulate } from '../e2e/ar/sessions.ts';
import { CHROMIUM_ARGS } from '../e2e/replay/chromium.ts';
import { PageReplay } from '../e2e/replay/replay-page.ts';
import { percentile } from '../e2e/replay/truth.ts';
import { startPlatform, type RunningPlatform } from '../e2e/support/platform.ts';
import type { SessionRecord } from '../src/session/types.ts';
import { FIRST_FIX_MARK, MODEL_SHOWN_MARK } from '../src/xr/shown-models.ts';

const SHARED = resolve(process.env.CAMPATA_SHARED_DATA ?? '../../shared/data');

async function largestIfc(dir: string): Promise<string> {
  let best = { path: '', size: 0 };
  const walk = async (d: string): Promise<void> => {
    for (const entry of await readdir(d, { withFileTypes: true })) {
      const p = join(d, entry.name);
      if (entry.isDirectory()) await walk(p);
      else if (entry.name.toLowerCase().endsWith('.ifc')) {
        const size = (await stat(p)).size;
        if (size > best.size) best = { path: p, size };
      }
    }
  };
  await walk(dir);
  if (!best.path) throw new Error(`no IFC file under ${dir}`);
  return best.path;
}

interface Api { get(path: string): Promise<unknown>; del(path: string): Promise<void>; upload(sceneId: string, file: string, fields: Record<string, string>): Promise<{ id: string; job_id: string }> }

function api(platform: RunningPlatform): Api {
  const headers = { Authorization: `Bearer ${platform.token}` };
  return {
    async get(path) {
      const r = await fetch(platform.url + path, { headers });
      if (!r.ok) throw new Error(`GET ${path}: ${r.status} ${await r.text()}`);
      return r.json();
    },
    async del(path) {
      const r = await fetch(platform.url + path, { method: 'DELETE', headers });
      if (!r.ok) throw new Error(`DELETE ${path}: ${r.status} ${await r.text()}`);
    },
    async upload(sceneId, file, fields) {
      const form = new FormData();
      for (const [k, v] of Object.entries(fields)) form.set(k, v);
      form.set('file', new Blob([await readFile(file)]), file.split('/').pop()!);
      const r = await fetch(`${platform.url}/api/scenes/${sceneId}/models`, { method: 'POST', headers, body: form });
      if (!r.ok) throw new Error(`upload ${file}: ${r.status} ${await r.text()}`);
      return r.json() as Promise<{ id: string; job_id: string }>;
    },
  };
}

/**
 * From the first fix to the model in the scene: in the page (User Timing marks, real time: the
 * replay's virtual clock does not touch them) and in wall time from the first fix's bytes (which
 * adds the replay's own delivery of a second of frames over DevTools). A second visit when given
 * the first one's context.
 */
interface ReplaySpeed { scenario: string; session_s: number; frames: number; receiver_records: number; screenshots: number; replay_s: number; whole_run_s: number; real_time_factor: number }

/** One simulated session through the page with a screenshot every 30 s, timed. */
async function replaySpeed(browser: Browser, platform: RunningPlatform, scenario: string, seconds: number): Promise<ReplaySpeed> {
  const { records } = await simulate(scenario, 1, seconds);
  const times = records.filter((r) => r.type === 'xr').map((r) => r.t);
  const session_s = times[times.length - 1]! - times[0]!;
  const shots: number[] = [];
  for (let t = times[0]! + 30; t <= times[times.length - 1]!; t += 30) shots.push(t);
  const started = Date.now();
  const replay = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, screenshotsAt: shots, onScreenshot: () => undefined });
  await replay.connectAndStart();
  const replayStarted = Date.now();
  const frames = await replay.run(records);
  const replay_s = (Date.now() - replayStarted) / 1000;
  await replay.close();
  return {
    scenario, session_s, frames: frames.length, receiver_records: records.filter((r) => r.type === 'ble').length, screenshots: shots.length,
    replay_s, whole_run_s: (Date.now() - started) / 1000, real_time_factor: session_s / replay_s,
  };
}

async function timeToModel(browser: Browser, platform: RunningPlatform, records: SessionRecord[], context?: BrowserContext): Promise<{ ms: number; wall_ms: number; replay: PageReplay }> {
  const page = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, context });
  await page.connectAndStart();
  // The session's first second of receiver bytes (one fix: the page then asks for the nearby models).
  const first = records.find((r) => r.type === 'ble');
  if (!first || first.type !== 'ble') throw new Error('the session has no receiver bytes');
  const epoch = records.filter((r) => r.type === 'meta' || r.t <= first.t + 1);
  const started = Date.now();
  await page.run(epoch);
  await page.page.waitForFunction(() => (window as unknown as { campataAr: { holograms: { size: number } } }).campataAr.holograms.size > 0, undefined, { polling: 5, timeout: 60_000 });
  const wall_ms = Date.now() - started;
  // No named inner function: tsx would wrap it in a helper the page does not have.
  const ms = await page.page.evaluate(([fix, shown]) =>
    (performance.getEntriesByName(shown!, 'mark')[0]?.startTime ?? NaN) - (performance.getEntriesByName(fix!, 'mark')[0]?.startTime ?? NaN),
  [FIRST_FIX_MARK, MODEL_SHOWN_MARK]);
  return { ms: Math.round(ms), wall_ms, replay: page };
}

async function main(): Promise<void> {
  const seconds = Number(process.argv[process.argv.indexOf('--seconds') + 1] || 60);
  const platform = await startPlatform();
  const browser = await chromium.launch({ executablePath: process.env.CAMPATA_CHROMIUM ?? '/usr/bin/chromium', args: CHROMIUM_ARGS });
  const results: Record<string, unknown> = {};
  try {
    const session = await simulate('open-sky', 7, Math.max(60, seconds));
    const records = session.records;

    // 1. Model ready after the first fix: the demo viaduct, cold then cached (a second visit, same browser profile).
    const cold = await timeToModel(browser, platform, records);
    await cold.replay.closePage();
    const cached = await timeToModel(browser, platform, records, cold.replay.context);
    await cached.replay.close();
    await cold.replay.context.close();
    results.demo_model_ready_ms = { cold: cold.ms, cached: cached.ms, wall_cold: cold.wall_ms, wall_cached: cached.wall_ms };

    // 2. Frame cost and 3. memory: a whole session with the demo viaduct shown.
    const replay = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, drawEveryFrame: true });
    await replay.connectAndStart();
    const frames = await replay.run(records);
    const costs = await replay.page.evaluate(() => {
      const d = (window as unknown as { campataAr: { frameCost_ms: Float64Array; costs: number; frames: number } }).campataAr;
      return Array.from(d.frameCost_ms.subarray(0, Math.min(d.costs, d.frameCost_ms.length)));
    });
    const shown = frames.filter((f) => Object.values(f.models).some((m) => m !== null));
    const steps = shown.map((f) => f.step_ms);
    const cdp = await replay.page.context().newCDPSession(replay.page);
    await cdp.send('Performance.enable');
    const metrics = (await cdp.send('Performance.getMetrics')).metrics;
    const heap = metrics.find((m) => m.name === 'JSHeapUsedSize')?.value ?? NaN;
    const parser = await replay.page.evaluate(() => (window as unknown as { campataAr: { parserMemory(): Promise<{ wasm_bytes: number; jsHeap_bytes: number | null } | null> } }).campataAr.parserMemory());
    const browserCdp = await browser.newBrowserCDPSession();
    const info = await browserCdp.send('SystemInfo.getProcessInfo') as { processInfo: { type: string; id: number }[] };
    let rendererRss = 0;
    for (const p of info.processInfo.filter((x) => x.type === 'renderer')) {
      const status = await readFile(`/proc/${p.id}/status`, 'utf8').catch(() => '');
      rendererRss += Number(/VmRSS:\s+(\d+)/.exec(status)?.[1] ?? 0) * 1024;
    }
    results.frame_main_thread_ms = { frames: costs.length, p50: percentile(costs, 50), p95: percentile(costs, 95), p99: percentile(costs, 99), max: Math.max(...costs) };
    results.frame_callbacks_with_render_ms = { frames: steps.length, p50: percentile(steps, 50), p95: percentile(steps, 95), max: Math.max(...steps) };

    const parserWasm = (parser?.wasm_bytes ?? 0) / 2 ** 20, parserHeap = (parser?.jsHeap_bytes ?? 0) / 2 ** 20;
    results.memory_mb = {
      page_js_heap: heap / 2 ** 20, parser_worker_js_heap: parserHeap, parser_wasm: parserWasm,
      page_total: heap / 2 ** 20 + parserHeap + parserWasm, renderer_processes_rss: rendererRss / 2 ** 20,
    };
    await replay.close();

    // 4. Replay speed.
    results.replay_speed = [await replaySpeed(browser, platform, 'viaduct', 600), await replaySpeed(browser, platform, 'open-sky-5hz', 360)];

    // The largest IFC of the shared data, at the same site, alone in range.
    const file = await largestIfc(join(SHARED, 'ifc'));
    const client = api(platform);
    const demo = ((await client.get('/api/models/nearby?lat=40.86919&lon=14.25741')) as { data: { model: { id: string; scene_id: string } }[] }).data[0]!.model;
    const uploaded = await client.upload(demo.scene_id, file, { lat: '40.86919', lon: '14.25741', alt: '102.5', azimuth: '0' });
    for (;;) {
      const job = (await client.get(`/api/jobs/${uploaded.job_id}`)) as { status: string; message: string | null };
      if (job.status === 'done') break;
      if (job.status === 'failed') throw new Error(`${file}: ${job.message}`);
      await new Promise((r) => setTimeout(r, 500));
    }
    await client.del(`/api/models/${demo.id}`);
    const big = await timeToModel(browser, platform, records);
    await big.replay.closePage();
    const bigCached = await timeToModel(browser, platform, records, big.replay.context);
    await bigCached.replay.close();
    await big.replay.context.close();
    results.largest_ifc_model_ready_ms = { file: file.slice(SHARED.length + 1), bytes: (await stat(file)).size, cold: big.ms, cached: bigCached.ms, wall_cold: big.wall_ms, wall_cached: bigCached.wall_ms };
  } finally {
    await browser.close();
    await platform.stop();
  }
  const f = (v: number) => v.toFixed(2);
  const r = results as {
    demo_model_ready_ms: { cold: number; cached: number; wall_cold: number; wall_cached: number };
    largest_ifc_model_ready_ms: { file: string; bytes: number; cold: number; cached: number; wall_cold: number; wall_cached: number };
    frame_main_thread_ms: { frames: number; p50: number; p95: number; p99: number; max: number };
    frame_callbacks_with_render_ms: { p50: number; p95: number; max: number };
    memory_mb: { page_js_heap: number; parser_worker_js_heap: number; parser_wasm: number; page_total: number; renderer_processes_rss: number };
    replay_speed: ReplaySpeed[];
  };
  console.log('AR page (headless Chromium, SwiftShader, this machine)');
  console.log(`  demo viaduct ready after the first fix, in the page: cold ${r.demo_model_ready_ms.cold} ms (target <= 2500), cached ${r.demo_model_ready_ms.cached} ms (target <= 500); ` +
    `wall time with the replay's delivery: cold ${r.demo_model_ready_ms.wall_cold} ms, cached ${r.demo_model_ready_ms.wall_cached} ms`);
  console.log(`  ${r.largest_ifc_model_ready_ms.file} (${(r.largest_ifc_model_ready_ms.bytes / 2 ** 20).toFixed(1)} MB) ready: cold ${r.largest_ifc_model_ready_ms.cold} ms, cached ${r.largest_ifc_model_ready_ms.cached} ms`);
  console.log(`  main-thread work per XR frame (engine + placement + HUD), ${r.frame_main_thread_ms.frames} frames: p50 ${f(r.frame_main_thread_ms.p50)} p95 ${f(r.frame_main_thread_ms.p95)} (target <= 4) p99 ${f(r.frame_main_thread_ms.p99)} max ${f(r.frame_main_thread_ms.max)} ms`);
  console.log(`  frame callbacks with three.js rendering: p50 ${f(r.frame_callbacks_with_render_ms.p50)} p95 ${f(r.frame_callbacks_with_render_ms.p95)} max ${f(r.frame_callbacks_with_render_ms.max)} ms`);
  console.log(`  memory with the demo viaduct shown: JS heap + wasm ${f(r.memory_mb.page_total)} MB (target <= 300): page JS heap ${f(r.memory_mb.page_js_heap)}, ` +
    `parser worker JS heap ${f(r.memory_mb.parser_worker_js_heap)}, web-ifc wasm ${f(r.memory_mb.parser_wasm)} MB; renderer processes resident ${f(r.memory_mb.renderer_processes_rss)} MB ` +
    '(also SwiftShader\'s software GPU buffers, which a phone keeps on its GPU)');
  for (const s of r.replay_speed) {
    console.log(`  replay of a ${(s.session_s / 60).toFixed(1)}-minute ${s.scenario} session (${s.frames} XR frames, ${s.receiver_records} receiver records, ${s.screenshots} screenshots): ` +
      `${f(s.replay_s)} s, ${s.real_time_factor.toFixed(1)}x real time (a ten-minute session: target well under a minute); whole run with page start ${f(s.whole_run_s)} s`);
  }
  const out = resolve('../bench/out');
  await mkdir(out, { recursive: true });
  await writeFile(join(out, 'ar_page.json'), `${JSON.stringify(results, null, 2)}\n`);
}

main().catch((error) => {
  console.error(error instanceof Error ? error.stack : error);
  process.exitCode = 1;
});
