/**
 * The setting of the capture benchmark and profile: a real platform (`campata demo`, the built
 * client) on loopback, headless Chromium with its fake camera behind getUserMedia, and the AR page
 * registered by the replay harness (an open-sky session over the demo viaduct, replayed to 45 s).
 * `close()` stops all three.
 */

import { chromium, type Browser } from '@playwright/test';
import { simulate, atPhoneRate } from '../e2e/ar/sessions.ts';
import { CHROMIUM_ARGS } from '../e2e/replay/chromium.ts';
import { PageReplay } from '../e2e/replay/replay-page.ts';
import { startPlatform } from '../e2e/support/platform.ts';

export async function openRegisteredArPage(): Promise<{ browser: Browser; replay: PageReplay; close(): Promise<void> }> {
  const platform = await startPlatform();
  const browser = await chromium.launch({
    executablePath: process.env.CAMPATA_CHROMIUM ?? '/usr/bin/chromium',
    args: [...CHROMIUM_ARGS, '--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream'],
  });
  const close = async () => {
    await browser.close();
    await platform.stop();
  };
  try {
    const session = atPhoneRate(await simulate('open-sky', 6, 120));
    const replay = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, until_s: 45 });
    await replay.connectAndStart();
    await replay.run(session.records);
    return { browser, replay, close: async () => { await replay.close(); await close(); } };
  } catch (error) {
    await close();
    throw error;
  }
}
