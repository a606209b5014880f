/**
 * Replays a session log through the real AR page in headless Chromium: viewer poses through the
 * emulated WebXR runtime (iwer, installed by `runtime.ts`), receiver bytes through Chromium's
 * Bluetooth emulation (`EmulatedReceiver`), each at its recorded time on the page's replayed clock.
 * The person's part is played as they would: the token is signed in, "Connect RTK" and "Start AR"
 * are clicked. Per XR frame it returns what the page placed (its `campataAr.frame`), and it takes
 * screenshots at the times asked for.
 *
 * Records go in file order, as `campata-replay` feeds them: `xr` -> one animation frame with that
 * pose at that time; `ble` -> the value answers the page's read at that time (the runtime waits
 * until the page has it); `reset` -> the runtime recenters, so the page sees a reference
 * space reset in the next frame; `capture` -> at that time the inspector presses the shutter
 * (the harness waits until the page has the photo queued, or says why not; results in
 * `captures`); `fix` records are not fed (the page decodes the receiver's bytes).
 */

import { build } from 'vite';
import { fileURLToPath } from 'node:url';
import type { Browser, BrowserContext, Page } from '@playwright/test';
import type { SessionRecord } from '../../src/session/types.ts';
import type { FrameState } from '../../src/xr/diagnostics.ts';
import type { CaptureResult } from '../../src/capture/photo-capture.ts';
import { EmulatedReceiver, NUS_RECEIVER, NUS_TX } from '../support/emulated-receiver.ts';
import { playRow, readValues } from './play-rows.ts';

export interface ReplayFrame extends FrameState {
  /** The page's frame counter after this record (one more than before when the page drew it). */
  frames: number;
  /** Wall time of the frame's callbacks (the page's work and its WebGL calls), ms. */
  step_ms: number;
}

export interface ReplayOptions {
  baseURL: string;
  token: string;
  viewport?: { width: number; height: number };
  /** Session times (s) at which to screenshot the page; the shot is of the first XR frame at or after each. */
  screenshotsAt?: number[];
  onScreenshot?: (t: number, png: Buffer) => void | Promise<void>;
  /** Called with each frame as it is replayed (e.g. to stream placements to a file). */
  onFrame?: (frame: ReplayFrame) => void;
  /** Stop after this session time (s). */
  until_s?: number;
  /**
   * Draw every frame, as a device does (to measure what a frame costs). By default only the frames
   * the harness hands back at draw: before each screenshot and shutter press and at the end of `run`.
   */
  drawEveryFrame?: boolean;
  /** Open the page in this browser context (its IndexedDB cache, a second visit) instead of a new one; it stays open. */
  context?: BrowserContext;
}

let receivers = 0;

let runtimeCode: Promise<string> | null = null;

/** The in-page runtime, bundled once per process (iwer and the replay clock as one classic script). */
function runtimeScript(): Promise<string> {
  runtimeCode ??= (async () => {
    const result = await build({
      configFile: false,
      logLevel: 'silent',
      build: {
        write: false,
        minify: false,
        lib: { entry: fileURLToPath(new URL('./runtime.ts', import.meta.url)), formats: ['iife'], name: 'campataReplayRuntime' },
      },
    });
    const output = (Array.isArray(result) ? result[0] : result) as { output: { code?: string }[] };
    const code = output.output[0]?.code;
    if (!code) throw new Error('could not bundle the replay runtime');
    return code;
  })();
  return runtimeCode;
}

const FRAME_PROBE = '{ ...(window.campataAr.frame ?? {}), frames: window.campataAr.frames }';
/** How long the replay waits for the page to read a receiver value, and for its model loads. */
const PLAY_LIMITS = { read_ms: 15_000, background_ms: 120_000 };
const CAPTURE_TIMEOUT_MS = 30_000;

/** A shutter press replayed from a `capture` record: the page's result, or why it failed. */
export interface ReplayedCapture { id: string; t: number; result: CaptureResult | null; error: string | null }

export class PageReplay {
  /** Wall time spent on XR frames and on receiver values, ms. */
  timing = { xr_ms: 0, ble_ms: 0 };
  /** The `capture` records replayed so far, in order. */
  readonly captures: ReplayedCapture[] = [];
  /** Whether the page's receiver reads wait at the runtime's gate (from the first `run` on). */
  private gated = false;
  private constructor(
    readonly context: BrowserContext,
    readonly page: Page,
    private readonly receiver: EmulatedReceiver,
    private readonly options: ReplayOptions,
    private readonly ownContext: boolean,
  ) {}

  /** Opens /ar signed in, with the emulated XR device and receiver ready. */
  static async open(browser: Browser, options: ReplayOptions): Promise<PageReplay> {
    let context = options.context;
    if (!context) {
      context = await browser.newContext({ viewport: options.viewport ?? { width: 412, height: 915 }, baseURL: options.baseURL });
      await context.addInitScript({ content: await runtimeScript() });
      await context.addInitScript((token: string) => localStorage.setItem('campata.token', token), options.token);
    }
    const page = await context.newPage();
    // The receiver is switched on before the page opens, as in the field.
    const address = `0A:0B:0C:0D:0E:${(++receivers % 256).toString(16).padStart(2, '0').toUpperCase()}`;
    const receiver = await EmulatedReceiver.create(browser, page, { address, name: 'Replayed receiver', services: NUS_RECEIVER });
    await page.goto('/ar');
    return new PageReplay(context, page, receiver, options, !options.context);
  }

  /** What the person does: "Connect RTK", wait for the link, "Start AR", wait for the first frame callback. */
  async connectAndStart(): Promise<void> {
    const page = this.page;
    await page.click('#connect');
    await page.locator('.hud-receiver[data-state=connected]').waitFor({ timeout: 20_000 });
    // No notifications come from Chromium's emulation: wait for the link to fall back to reading.
    const deadline = Date.now() + 20_000;
    while (this.receiver.pendingReads(NUS_TX) === 0) {
      if (Date.now() > deadline) throw new Error('the page never read the receiver');
      await page.waitForTimeout(50);
    }
    await page.evaluate(() => { window.__campataReplay.manual = true; });
    await page.click('#start');
    await page.waitForFunction(() => document.body.classList.contains('in-ar'), undefined, { polling: 50 });
  }

  /**
   * Replays the records; returns the page's state after every XR record. The receiver values go
   * into the emulated receiver's queue up front and the page's reads of them wait at the runtime's
   * gate, so a stretch of the session up to the next screenshot or shutter press plays in one call.
   */
  async run(records: readonly SessionRecord[]): Promise<ReplayFrame[]> {
    const page = this.page;
    const frames: ReplayFrame[] = [];
    const shots = [...(this.options.screenshotsAt ?? [])].sort((a, b) => a - b);
    const until = this.options.until_s;
    const end = records.findIndex((r) => until !== undefined && r.type !== 'meta' && r.t > until);
    const chosen = end < 0 ? records : records.slice(0, end);
    const timing = { xr_ms: 0, ble_ms: 0 };
    this.timing = timing;

    let rows: number[][] = [];
    const flush = async (): Promise<void> => {
      if (!rows.length) return;
      // Rows and frames cross DevTools as JSON text: Playwright checks a structured value node by node.
      const played = JSON.parse(await page.evaluate(
        async ([r, probe, limits, draw]) => JSON.stringify(await window.__campataReplay.play(JSON.parse(r) as number[][], probe, limits, draw)),
        [JSON.stringify(rows), FRAME_PROBE, PLAY_LIMITS, this.options.drawEveryFrame ? 'every' : 'last'] as const,
      )) as { frames: ReplayFrame[]; xr_ms: number; ble_ms: number };
      rows = [];
      timing.xr_ms += played.xr_ms;
      timing.ble_ms += played.ble_ms;
      for (const f of played.frames) {
        frames.push(f);
        this.options.onFrame?.(f);
      }
    };
    if (!this.gated) {
      await page.evaluate((uuid) => window.__campataReplay.gateReads(uuid), NUS_TX);
      this.gated = true;
    }
    this.receiver.feed(NUS_TX, readValues(chosen));
    for (const r of chosen) {
      if (r.type === 'capture') {
        await flush();
        await this.press(r.id, r.t);
        continue;
      }
      const row = playRow(r);
      if (!row) continue;
      rows.push(row);
      if (r.type === 'xr' && shots.length && r.t >= shots[0]!) {
        // The shot shows exactly the first frame at or after its time.
        await flush();
        const t = shots.shift()!;
        const png = await page.screenshot({ animations: 'disabled', caret: 'hide' });
        await this.options.onScreenshot?.(t, png);
        while (shots.length && shots[0]! <= r.t) shots.shift();
      }
    }
    await flush();
    return frames;
  }

  /** The shutter at session time t: waits until the page has taken the photo (or failed to). */
  private async press(id: string, t: number): Promise<void> {
    const page = this.page;
    await page.evaluate((ms) => window.__campataReplay.setTime(ms), t * 1000);
    const before = await page.evaluate(() => { const c = (window as unknown as { campataAr: { capture: { taken: number; failed: number } | null } }).campataAr.capture; return c ? c.taken + c.failed : -1; });
    if (before < 0) throw new Error('the page has no photo capture (its upload queue could not open)');
    await page.click('#shutter');
    await page.waitForFunction((n) => { const c = (window as unknown as { campataAr: { capture: { taken: number; failed: number } } }).campataAr.capture; return c.taken + c.failed > n; }, before, { timeout: CAPTURE_TIMEOUT_MS, polling: 20 });
    const outcome = await page.evaluate(() => {
      const c = (window as unknown as { campataAr: { capture: { last: unknown; lastError: string | null } } }).campataAr.capture;
      return { result: c.lastError === null ? c.last : null, error: c.lastError };
    });
    this.captures.push({ id, t, result: outcome.result as CaptureResult | null, error: outcome.error });
  }

  /** Closes the page and its receiver, keeping the browser context (its cache) for another visit. */
  async closePage(): Promise<void> {
    await this.receiver.close();
    await this.page.close();
  }

  async close(): Promise<void> {
    await this.receiver.close();
    if (this.ownContext) await this.context.close();
    else await this.page.close();
  }
}
