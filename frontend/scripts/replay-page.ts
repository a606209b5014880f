/**
 * Replays a session log through the real AR page in headless Chromium and writes what the page
 * placed, frame by frame, and screenshots: an authority can put its own recorded sessions into its
 * own CI with this.
 *
 *     npm run replay-page -- SESSION.jsonl --out DIR [--platform URL --token TOKEN]
 *                            [--screenshot-every 30] [--until 120]
 *
 * Without --platform it starts a platform of its own with the demo scene (`campata demo`).
 * Writes DIR/placements.jsonl (one line per XR record: t, mode, status, sigmas, the XR->ENU matrix
 * and each model's model->XR matrix), DIR/screenshot-<t>.png, and DIR/summary.json.
 */

import { createWriteStream } from 'node:fs';
import { mkdir, writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { chromium } from '@playwright/test';
import { PageReplay } from '../e2e/replay/replay-page.ts';
import { CHROMIUM_ARGS } from '../e2e/replay/chromium.ts';
import { startPlatform } from '../e2e/support/platform.ts';
import { load } from '../e2e/ar/sessions.ts';

function usage(): never {
  console.error('usage: npm run replay-page -- SESSION.jsonl --out DIR [--platform URL --token TOKEN] [--screenshot-every S] [--until S]');
  process.exit(2);
}

async function main(argv: string[]): Promise<number> {
  const args = new Map<string, string>();
  const positional: string[] = [];
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i]!;
    if (a.startsWith('--')) args.set(a.slice(2), argv[++i] ?? usage());
    else positional.push(a);
  }
  const file = positional[0];
  const out = args.get('out');
  if (!file || !out) usage();
  const session = await load(file);
  const xrTimes = session.records.filter((r) => r.type === 'xr').map((r) => r.t);
  if (!xrTimes.length) throw new Error(`${file} has no xr records`);
  const every = Number(args.get('screenshot-every') ?? 30);
  const until = args.has('until') ? Number(args.get('until')) : undefined;
  const first = xrTimes[0]!, lastT = Math.min(xrTimes[xrTimes.length - 1]!, until ?? Infinity);
  const shots: number[] = [];
  if (every > 0) for (let t = first + every; t <= lastT; t += every) shots.push(Math.round(t * 1000) / 1000);

  await mkdir(out, { recursive: true });
  const own = args.has('platform') ? null : await startPlatform();
  const baseURL = args.get('platform') ?? own!.url;
  const token = args.get('token') ?? own?.token ?? usage();
  const browser = await chromium.launch({ executablePath: process.env.CAMPATA_CHROMIUM ?? '/usr/bin/chromium', args: CHROMIUM_ARGS });
  // A write stream keeps the lines in frame order (unawaited FileHandle writes need not).
  const placements = createWriteStream(join(out, 'placements.jsonl'));
  const started = Date.now();
  let frames = 0;
  try {
    const replay = await PageReplay.open(browser, {
      baseURL, token, screenshotsAt: shots, until_s: until,
      onScreenshot: (t, png) => writeFile(join(out, `screenshot-${t.toFixed(1)}.png`), png),
      onFrame: (f) => {
        frames++;
        placements.write(`${JSON.stringify(f)}\n`);
        if (frames % 3600 === 0) console.error(`  ${f.t.toFixed(1)} s: ${f.mode}, ${f.indicator}`);
      },
    });
    await replay.connectAndStart();
    const runStarted = Date.now();
    const result = await replay.run(session.records);
    const run_s = (Date.now() - runStarted) / 1000;
    await replay.close();
    const last = result[result.length - 1];
    const summary = {
      session: file, frames: result.length, wall_s: (Date.now() - started) / 1000, run_s,
      xr_s: replay.timing.xr_ms / 1000, receiver_s: replay.timing.ble_ms / 1000,
      registered_at_s: result.find((f) => f.matrix_xrToEnu)?.t ?? null,
      final: last ? { t: last.t, mode: last.mode, indicator: last.indicator, reason: last.reason, models: Object.keys(last.models) } : null,
    };
    await writeFile(join(out, 'summary.json'), `${JSON.stringify(summary, null, 2)}\n`);
    console.log(JSON.stringify(summary));
  } finally {
    await new Promise((resolve) => placements.end(resolve));
    await browser.close();
    await own?.stop();
  }
  return 0;
}

main(process.argv.slice(2)).then((code) => { process.exitCode = code; }, (error) => {
  console.error(error instanceof Error ? error.message : error);
  process.exitCode = 1;
});
