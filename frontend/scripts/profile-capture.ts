/**
 * Where a photo capture holds the AR page's main thread (headless Chromium, its fake camera behind
 * getUserMedia, a real platform on loopback, the page registered by the replay harness as in
 * bench-capture.ts): a Chrome trace (devtools.timeline) of --shots shutter presses, and for each
 * press the longest main-thread task (wall and CPU time, where it was posted from, the events inside
 * it that took the most time) and the task that used the most CPU. Prints figures; asserts nothing.
 *
 * What it found (2026-12-20): ImageCapture.grabFrame() turns the 3840 x 2160 frame into an
 * ImageBitmap in a main-thread task (posted by image_capture_frame_grabber.cc
 * OnVideoFrameOnIOThread): 39-40 ms CPU, 60-293 ms wall on this machine. The frames are now
 * converted in a worker (capture/frame-worker.ts).
 *
 *     cd frontend && npx tsx scripts/profile-capture.ts [--shots 5] [--trace /tmp/capture-trace.json]
 */

import { writeFile } from 'node:fs/promises';
import { openRegisteredArPage } from './registered-ar-page.ts';

const arg = (name: string, fallback: string) => {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1]! : fallback;
};
const SHOTS = Number(arg('shots', '5'));
const TRACE = arg('trace', '');

interface TraceEvent {
  name: string; cat: string; ph: string; ts: number; dur?: number; tdur?: number; pid: number; tid: number;
  args?: { data?: { url?: string; functionName?: string }; name?: string; src_file?: string; src_func?: string };
}

async function main(): Promise<void> {
  const { browser, replay, close } = await openRegisteredArPage();
  try {
    const page = replay.page;
    // A first photo opens the camera and starts the worker: not what a capture costs afterwards.
    await shoot(page);
    await browser.startTracing(page, { categories: ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'v8.execute', 'blink.user_timing', 'toplevel', 'v8'] });
    for (let k = 0; k < SHOTS; k++) await shoot(page);
    const buffer = await browser.stopTracing();
    if (TRACE) await writeFile(TRACE, buffer);
    const events = (JSON.parse(buffer.toString('utf8')) as { traceEvents: TraceEvent[] }).traceEvents;
    // The page's main thread: the renderer thread named CrRendererMain that ran the shots' user timing marks.
    const names = new Map<string, string>();
    for (const e of events) if (e.ph === 'M' && e.name === 'thread_name') names.set(`${e.pid}:${e.tid}`, e.args?.name ?? '');
    const mark = events.find((e) => e.name === 'campata:shot:0');
    const main = mark ? `${mark.pid}:${mark.tid}` : [...names].find(([, n]) => n === 'CrRendererMain')?.[0];
    const onMain = events.filter((e) => `${e.pid}:${e.tid}` === main && e.ph === 'X' && e.dur !== undefined);
    const shotMarks = events.filter((e) => e.name.startsWith('campata:shot:') && `${e.pid}:${e.tid}` === main).sort((a, b) => a.ts - b.ts);
    console.log(`capture profile: ${SHOTS} shots after a first one, main thread ${main} (${names.get(main ?? '') ?? '?'})`);
    for (let k = 0; k < shotMarks.length; k++) {
      const from = shotMarks[k]!.ts, to = k + 1 < shotMarks.length ? shotMarks[k + 1]!.ts : Infinity;
      const tasks = onMain.filter((e) => e.name === 'ThreadControllerImpl::RunTask' && e.ts >= from && e.ts < to).sort((a, b) => b.dur! - a.dur!);
      const worst = tasks[0];
      if (!worst) continue;
      // Wall time (dur) and the thread's own CPU time (tdur): on a loaded machine a task can be long
      // while its thread waits (descheduled, or blocked on another process).
      const busiest = [...tasks].sort((a, b) => (b.tdur ?? 0) - (a.tdur ?? 0))[0]!;
      const origin = (e: TraceEvent) => `${e.args?.src_func ?? '?'} (${e.args?.src_file?.split('/').pop() ?? '?'})`;
      const inside = onMain.filter((e) => e !== worst && e.ts >= worst.ts && e.ts + e.dur! <= worst.ts + worst.dur!)
        .sort((a, b) => b.dur! - a.dur!).slice(0, 8)
        .map((e) => `${e.name}${e.args?.data?.functionName ? ` ${e.args.data.functionName}` : ''}${e.args?.data?.url ? ` ${e.args.data.url.split('/').pop()}` : ''} ${(e.dur! / 1000).toFixed(1)} ms`);
      const over50 = tasks.filter((t) => t.dur! > 50_000).length;
      console.log(`  shot ${k + 1}: longest task ${(worst.dur! / 1000).toFixed(1)} ms wall, ${((worst.tdur ?? 0) / 1000).toFixed(1)} ms CPU, posted by ${origin(worst)} (${over50} of ${tasks.length} tasks over 50 ms); inside: ${inside.join('; ') || 'no traced event'}`);
      console.log(`          most CPU in one task: ${((busiest.tdur ?? 0) / 1000).toFixed(1)} ms (${(busiest.dur! / 1000).toFixed(1)} ms wall), posted by ${origin(busiest)}`);
    }
  } finally {
    await close();
  }
}

/** One shutter press, until the platform has the photo; a user-timing mark at its start. */
let shotNo = -1;
async function shoot(page: import('@playwright/test').Page): Promise<void> {
  const n = shotNo++;
  return page.evaluate(async (n) => {
    type Ar = { uploads: { current: { uploaded: number } } };
    const ar = (window as unknown as { campataAr: Ar }).campataAr;
    const before = ar.uploads.current.uploaded;
    if (n >= 0) performance.mark(`campata:shot:${n}`);
    (document.querySelector('#shutter') as HTMLButtonElement).click();
    while (ar.uploads.current.uploaded === before) await new Promise((resolve) => setTimeout(resolve, 5));
  }, n);
}

void main().catch((error) => {
  console.error(error);
  process.exitCode = 1;
});
