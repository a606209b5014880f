import { expect, test } from '@playwright/test';
import { BleFixDecoder } from '../src/rtk/decoder.ts';
import { gnssLog, referenceDecode } from '../src/rtk/test-support.ts';
import { EmulatedReceiver, NUS, NUS_RECEIVER, NUS_RX, NUS_TX } from './support/emulated-receiver.ts';

function chunks(bytes: Uint8Array, sizes: number[]): Uint8Array[] {
  const out: Uint8Array[] = [];
  let i = 0;
  for (let k = 0; i < bytes.length; k++) {
    const n = sizes[k % sizes.length] as number;
    out.push(bytes.subarray(i, i + n));
    i += n;
  }
  return out;
}

test('a NUS receiver streaming UBX gives the page the fixes pyubx2 decodes', async ({ browser, page }) => {
  await page.goto('/e2e/pages/rtk.html?fallback=150');
  const receiver = await EmulatedReceiver.create(browser, page, {
    address: '09:09:09:09:09:01', name: 'ZED-F9P NUS',
    services: NUS_RECEIVER,
  });
  const log = gnssLog('gpsd-testlogs/ublox-zed-f9p-hp.log');
  const reference = referenceDecode('gpsd-testlogs/ublox-zed-f9p-hp.log');

  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected');
  receiver.feed(NUS_TX, chunks(log, [20, 97, 3, 180, 244, 1, 64]));
  await expect.poll(() => page.evaluate(() => window.campataRtk.fixes.length), { timeout: 30_000 }).toBe(reference.pvt.length);
  const fixes = await page.evaluate(() => window.campataRtk.fixes);
  // The first epoch goes out on its NAV-PVT alone (the stream has not shown NAV-HPPOSLLH yet);
  // every later one carries the high-precision position of its NAV-HPPOSLLH.
  expect(Math.abs(fixes[0]!.lat - reference.pvt[0]!.lat)).toBeLessThan(1e-9);
  const hppos = reference.hppos;
  fixes.slice(1).forEach((fix, i) => {
    const ref = hppos[i + 1]!;
    expect(Math.abs(fix.lat - ref.lat)).toBeLessThan(1e-9);
    expect(Math.abs(fix.lon - ref.lon)).toBeLessThan(1e-9);
    expect(Math.abs((fix.alt_ellipsoid as number) - ref.height_mm / 1000)).toBeLessThan(1e-6);
    expect(Math.abs((fix.hacc as number) - ref.hAcc_mm / 1000)).toBeLessThan(1e-6);
    expect(fix.fix).toBe('single');
  });
  const status = await page.evaluate(() => window.campataRtk.connection.status);
  expect(status).toMatchObject({ state: 'connected', transport: 'nus', mode: 'poll', fix: 'single' });
  expect(status.messagesPerSecond).toBeGreaterThan(0);
  await expect(page.locator('#status')).toContainText('Connected to ZED-F9P NUS (nus, polling)');
  await expect(page.locator('#status')).toContainText('hAcc');
  // The raw values were recorded as ble records, in order.
  const records = await page.evaluate(() => window.campataRtk.connection.takeRecords());
  const recorded = Buffer.concat(records.map((r) => Buffer.from(r.data, 'base64')));
  expect(recorded.equals(Buffer.from(log.subarray(0, recorded.length)))).toBe(true);
  expect(records.every((r) => r.service === NUS && r.characteristic === NUS_TX)).toBe(true);
  // Replaying the recorded session gives exactly the fixes the page saw, arrival times included.
  const replay = new BleFixDecoder();
  expect([...records.flatMap((r) => replay.push(r)), ...replay.flush()]).toEqual(fixes);

  // Corrections: real RTCM 3 frames written to NUS RX in 20-byte pieces, without response.
  const rtcmLog = gnssLog('pygnssutils-testdata/pygpsdata-rtcm3.log');
  const rtcmFrames = referenceDecode('pygnssutils-testdata/pygpsdata-rtcm3.log').frames
    .filter(([offset]) => rtcmLog[offset] === 0xd3).slice(0, 12)
    .map(([offset, length]) => Array.from(rtcmLog.subarray(offset, offset + length)));
  const total = rtcmFrames.reduce((n, f) => n + f.length, 0);
  await page.evaluate((frames) => frames.forEach((f) => window.campataRtk.connection.writeRtcm(Uint8Array.from(f))), rtcmFrames);
  await expect.poll(() => receiver.writes(NUS_RX).reduce((n, w) => n + w.length, 0), { timeout: 20_000 }).toBe(total);
  expect(Buffer.concat(receiver.writes(NUS_RX))).toEqual(Buffer.from(rtcmFrames.flat()));
  expect(Math.max(...receiver.writes(NUS_RX).map((w) => w.length))).toBe(20);
  expect(new Set(receiver.writeTypes(NUS_RX))).toEqual(new Set(['write-without-response']));
  await receiver.close();
});
