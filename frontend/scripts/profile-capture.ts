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
import { cpu_ms, postedBy, TRACE_CATEGORIES, tasksAfterMarks, wall_ms } from './main-thread-tasks.ts';
import { openRegisteredArPage } from './registered-ar-page.ts';

const arg = (name: string, fallback: string) => {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 ? process.argv[i + 1]! : fallback;
};
const SHOTS = Number(arg('shots', '5'));
const TRACE = arg('trace', '');

async function main(): Promise<void> {
  const { browser, replay, close } = await openRegisteredArPage();
  try {
    const page = replay.page;
    // A first photo opens the camera and starts the worker: not what a capture costs afterwards.
    await shoot(page);
    await browser.startTracing(page, { categories: TRACE_CATEGORIES });
    for (let k = 0; k < SHOTS; k++) await shoot(page);
    const buffer = await browser.stopTracing();
    if (TRACE) await writeFile(TRACE, buffer);
    const { thread, events, marks } = tasksAfterMarks(buffer, 'campata:shot:');
    console.log(`capture profile: ${SHOTS} shots after a first one, main thread ${thread}`);
    marks.forEach(({ tasks, longest, busiest, over50 }, k) => {
      const inside = events.filter((e) => e !== longest && e.ts >= longest.ts && e.ts + e.dur! <= longest.ts + longest.dur!)
        .sort((a, b) => b.dur! - a.dur!).slice(0, 8)
        .map((e) => `${e.name}${e.args?.data?.functionName ? ` ${e.args.data.functionName}` : ''}${e.args?.data?.url ? ` ${e.args.data.url.split('/').pop()}` : ''} ${wall_ms(e).toFixed(1)} ms`);
      console.log(`  shot ${k + 1}: longest task ${wall_ms(longest).toFixed(1)} ms wall, ${cpu_ms(longest).toFixed(1)} ms CPU, posted by ${postedBy(longest)} (${over50} of ${tasks.length} tasks over 50 ms); inside: ${inside.join('; ') || 'no traced event'}`);
      console.log(`          most CPU in one task: ${cpu_ms(busiest).toFixed(1)} ms (${wall_ms(busiest).toFixed(1)} ms wall), posted by ${postedBy(busiest)}`);
    });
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
