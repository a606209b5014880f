import { expect, test } from '@playwright/test';
import { crc16CcittFalse } from '../src/rtk/rtk-characteristic.ts';
import { gpsdTpvs, referenceDecode } from '../src/rtk/test-support.ts';
import { EmulatedReceiver } from './support/emulated-receiver.ts';

const LNS = '00001819-0000-1000-8000-00805f9b34fb';
const LOCATION_AND_SPEED = '00002a67-0000-1000-8000-00805f9b34fb';
const POSITION_QUALITY = '00002a69-0000-1000-8000-00805f9b34fb';
const RTK = '7c1e0001-3b4f-4a8e-9d61-5f2c0a9e4b17';
const RTK_CHAR = '7c1e0002-3b4f-4a8e-9d61-5f2c0a9e4b17';

/** Location and Speed as a GSS-conformant receiver sends it: flags 0x00CC = Location + Elevation +
 * UTC Time + Position Status "ok"; lat/lon sint32 1e-7 deg; elevation sint24 0.01 m; date_time. */
function locationAndSpeed(lat: number, lon: number, elevation_m: number, time: Date): Uint8Array {
  const out = new Uint8Array(20);
  const v = new DataView(out.buffer);
  v.setUint16(0, 0x00cc, true);
  v.setInt32(2, Math.round(lat * 1e7), true);
  v.setInt32(6, Math.round(lon * 1e7), true);
  const e = Math.round(elevation_m * 100);
  v.setUint16(10, e & 0xffff, true);
  v.setUint8(12, (e >> 16) & 0xff);
  v.setUint16(13, time.getUTCFullYear(), true);
  v.setUint8(15, time.getUTCMonth() + 1);
  v.setUint8(16, time.getUTCDate());
  v.setUint8(17, time.getUTCHours());
  v.setUint8(18, time.getUTCMinutes());
  v.setUint8(19, time.getUTCSeconds());
  return out;
}

test('an LNS receiver gives the page gpsd\'s positions with EHPE/EVPE as accuracy', async ({ browser, page }) => {
  await page.goto('/e2e/pages/rtk.html?fallback=150');
  const receiver = await EmulatedReceiver.create(browser, page, {
    address: '09:09:09:09:09:02', name: 'LNS rover',
    services: [{ uuid: LNS, characteristics: [
      { uuid: LOCATION_AND_SPEED, properties: { read: true, notify: true } },
      { uuid: POSITION_QUALITY, properties: { read: true } },
    ] }],
  });
  // Epochs of the Trimble RTK log as gpsd decoded them (one TPV per time, with a position).
  const byTime = new Map<string, ReturnType<typeof gpsdTpvs>[number]>();
  for (const tpv of gpsdTpvs('nmea-rtk.log')) if (tpv.time && tpv.lat !== undefined && tpv.altMSL !== undefined) byTime.set(tpv.time.slice(0, 19), tpv);
  const epochs = [...byTime.values()].slice(0, 40);
  // Position Quality: flags 0x0019 = beacons in solution + EHPE + EVPE; 14 SV, EHPE 0.02 m, EVPE 0.035 m (rounded to 0.01 m: 0.04).
  const quality = Uint8Array.from([0x19, 0x00, 14, 2, 0, 0, 0, 4, 0, 0, 0]);

  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected');
  receiver.feed(POSITION_QUALITY, [quality]);
  await expect.poll(() => receiver.reads(POSITION_QUALITY)).toBe(1);
  receiver.feed(LOCATION_AND_SPEED, epochs.map((tpv) => locationAndSpeed(tpv.lat!, tpv.lon!, tpv.altMSL!, new Date(tpv.time!))));
  await expect.poll(() => page.evaluate(() => window.campataRtk.fixes.length), { timeout: 20_000 }).toBe(epochs.length);
  const fixes = await page.evaluate(() => window.campataRtk.fixes);
  fixes.forEach((fix, i) => {
    const tpv = epochs[i]!;
    expect(Math.abs(fix.lat - tpv.lat!)).toBeLessThanOrEqual(0.5e-7 + 1e-12);
    expect(Math.abs(fix.lon - tpv.lon!)).toBeLessThanOrEqual(0.5e-7 + 1e-12);
    expect(Math.abs((fix.alt as number) - tpv.altMSL!)).toBeLessThanOrEqual(0.005 + 1e-9);
    expect(fix.gnss_time).toBe(`${tpv.time!.slice(0, 19)}.000Z`);
    expect(fix).toMatchObject({ hacc: 0.02, vacc: 0.04, satellites: 14, fix: 'single' });
  });
  await expect(page.locator('#status')).toContainText('Connected to LNS rover (lns, polling)');
  await expect(page.locator('#status')).toContainText('hAcc 2.0 cm');
  await receiver.close();
});

/** The RTK characteristic, packed from spec/rtk-characteristic.md's table. */
function rtkValue(p: { fixType: number; numSV: number; iTOW: number; lat: number; lon: number; height_mm: number; hMSL_mm: number; hAcc_mm: number; vAcc_mm: number; seq: number }): Uint8Array {
  const out = new Uint8Array(48);
  const v = new DataView(out.buffer);
  const lat1e9 = Math.round(p.lat * 1e9), lon1e9 = Math.round(p.lon * 1e9);
  const h01 = Math.round(p.height_mm * 10), m01 = Math.round(p.hMSL_mm * 10);
  v.setUint8(0, 1); v.setUint8(1, p.fixType); v.setUint8(2, 0x02); v.setUint8(3, p.numSV);
  v.setUint32(4, p.iTOW, true);
  v.setInt32(8, Math.trunc(lon1e9 / 100), true); v.setInt32(12, Math.trunc(lat1e9 / 100), true);
  v.setInt32(16, Math.trunc(h01 / 10), true); v.setInt32(20, Math.trunc(m01 / 10), true);
  v.setInt8(24, lon1e9 % 100); v.setInt8(25, lat1e9 % 100); v.setInt8(26, h01 % 10); v.setInt8(27, m01 % 10);
  v.setUint32(28, Math.round(p.hAcc_mm * 10), true); v.setUint32(32, Math.round(p.vAcc_mm * 10), true);
  v.setUint8(43, p.seq);
  v.setUint16(46, crc16CcittFalse(out, 0, 46), true);
  return out;
}

test('an RTK-characteristic receiver gives the page pyubx2\'s high-precision fixes and skips bad values', async ({ browser, page }) => {
  await page.goto('/e2e/pages/rtk.html?fallback=150');
  const receiver = await EmulatedReceiver.create(browser, page, {
    address: '09:09:09:09:09:03', name: 'Campata RTK board',
    services: [{ uuid: RTK, characteristics: [{ uuid: RTK_CHAR, properties: { read: true, notify: true } }] }],
  });
  const reference = referenceDecode('gpsd-testlogs/ublox-zed-f9p-hp.log');
  const pvtByTow = new Map(reference.pvt.map((p) => [p.iTOW, p]));
  const epochs = reference.hppos.filter((h) => pvtByTow.has(h.iTOW));
  const values = epochs.map((h, i) => rtkValue({
    fixType: 1, numSV: pvtByTow.get(h.iTOW)!.numSV, iTOW: h.iTOW, lat: h.lat, lon: h.lon,
    height_mm: h.height_mm, hMSL_mm: h.hMSL_mm, hAcc_mm: h.hAcc_mm, vAcc_mm: h.vAcc_mm, seq: i,
  }));
  const corrupted = values[5]!.slice();
  corrupted[13] = corrupted[13]! ^ 0x40;
  const impossible = rtkValue({ fixType: 4, numSV: 9, iTOW: 1, lat: 91, lon: 0, height_mm: 0, hMSL_mm: 0, hAcc_mm: 10, vAcc_mm: 10, seq: 200 });

  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected');
  receiver.feed(RTK_CHAR, [...values.slice(0, 5), corrupted, impossible, ...values.slice(6)]);
  await expect.poll(() => receiver.queued(RTK_CHAR), { timeout: 20_000 }).toBe(0);
  await expect.poll(() => page.evaluate(() => window.campataRtk.fixes.length)).toBe(epochs.length - 1);
  const fixes = await page.evaluate(() => window.campataRtk.fixes);
  const expected = epochs.filter((_, i) => i !== 5);
  fixes.forEach((fix, i) => {
    const h = expected[i]!;
    expect(Math.abs(fix.lat - h.lat)).toBeLessThan(1e-9);
    expect(Math.abs(fix.lon - h.lon)).toBeLessThan(1e-9);
    expect(Math.abs((fix.alt_ellipsoid as number) - h.height_mm / 1000)).toBeLessThan(1e-6);
    expect(Math.abs((fix.alt as number) - h.hMSL_mm / 1000)).toBeLessThan(1e-6);
    expect(Math.abs((fix.hacc as number) - h.hAcc_mm / 1000)).toBeLessThan(1e-6);
  });
  const status = await page.evaluate(() => window.campataRtk.connection.status);
  expect(status.transport).toBe('rtk-characteristic');
  expect(status.lastRejection).toMatch(/^latitude-out-of-range/);
  await expect(page.locator('#status')).toContainText('last refused: latitude-out-of-range');
  await receiver.close();
});
