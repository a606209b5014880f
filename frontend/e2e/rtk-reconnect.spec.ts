import { expect, test } from '@playwright/test';
import { gnssLog, referenceDecode } from '../src/rtk/test-support.ts';
import { EmulatedReceiver, NUS, NUS_TX } from './support/emulated-receiver.ts';


test('a receiver that drops mid-sentence is reconnected with backoff and the stream resumes', async ({ browser, page }) => {
  await page.goto('/e2e/pages/rtk.html?mode=poll&poll=40&reconnect=400');
  const receiver = await EmulatedReceiver.create(browser, page, {
    address: '09:09:09:09:09:04', name: 'Trimble over NUS',
    services: [{ uuid: NUS, characteristics: [{ uuid: NUS_TX, properties: { read: true, notify: true } }] }],
  });
  const logName = 'gpsd-testlogs/nmea-rtk.log';
  const log = gnssLog(logName);
  const reference = referenceDecode(logName);
  // The GGA sentences as pynmeagps found them, with where each lies in the file.
  const ggaFrames = reference.frames.filter(([o]) => String.fromCharCode(...log.subarray(o + 3, o + 6)) === 'GGA');
  expect(ggaFrames).toHaveLength(reference.gga.length);
  const [cutFrameOffset] = ggaFrames[40]!;
  const cut = cutFrameOffset + 30; // inside the 41st GGA sentence

  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected');
  const pieces = (bytes: Uint8Array, size: number) => Array.from({ length: Math.ceil(bytes.length / size) }, (_, i) => bytes.subarray(i * size, i * size + size));
  receiver.feed(NUS_TX, pieces(log.subarray(0, cut), 200));
  receiver.failConnections = 1; // the first reconnect attempt fails
  await receiver.disconnectWhenDrained(NUS_TX);
  await expect.poll(() => page.evaluate(() => window.campataRtk.fixes.length)).toBe(40);
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'reconnecting');
  await expect(page.locator('#status')).toContainText('Connection to Trimble over NUS lost; reconnecting (attempt 1)');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected', { timeout: 10_000 });
  const statuses = await page.evaluate(() => window.campataRtk.statuses.map((s) => ({ state: s.state, attempt: s.reconnectAttempt, error: s.lastError })));
  expect(statuses.some((s) => s.state === 'reconnecting' && s.attempt === 2)).toBe(true);
  const connections = receiver.gattOperations.filter((op) => op.type === 'connection');
  expect(connections.map((op) => op.code)).toEqual([0, 0x3e, 0]);
  // Backoff: the second attempt waits twice the first delay (400 ms, then 800 ms).
  expect(connections[2]!.at - connections[1]!.at).toBeGreaterThanOrEqual(750);

  // The receiver carries on where it was: the rest of the cut sentence arrives first.
  receiver.feed(NUS_TX, pieces(log.subarray(cut), 200));
  await expect.poll(() => page.evaluate(() => window.campataRtk.fixes.length), { timeout: 30_000 }).toBe(reference.gga.length - 1);
  const fixes = await page.evaluate(() => window.campataRtk.fixes);
  const expected = reference.gga.filter((_, i) => i !== 40);
  const quality: Record<number, string> = { 2: 'dgps', 4: 'fixed' };
  fixes.forEach((fix, i) => {
    expect(Math.abs(fix.lat - expected[i]!.lat!)).toBeLessThan(1e-9);
    expect(Math.abs(fix.lon - expected[i]!.lon!)).toBeLessThan(1e-9);
    expect(fix.fix).toBe(quality[expected[i]!.quality]);
  });
  await expect(page.locator('#status')).toContainText('RTK fixed');
  await receiver.close();
});

test('the page says what is missing when the browser has no Web Bluetooth', async ({ page }) => {
  await page.addInitScript(() => {
    Object.defineProperty(Navigator.prototype, 'bluetooth', { get: () => undefined });
  });
  await page.goto('/e2e/pages/rtk.html');
  await expect(page.locator('#support')).toContainText('This browser has no Web Bluetooth');
  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'unsupported');
  await expect(page.locator('#status')).toContainText('Bluetooth unavailable');
});
