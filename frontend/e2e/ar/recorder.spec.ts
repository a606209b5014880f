/**
 * The session recorder in Chromium's IndexedDB (e2e/pages/recorder.html): an hour at 60 Hz (a
 * simulated minute's walk with an NMEA receiver, `campata sim`, recorded sixty times back to back:
 * 216,000 XR poses, 43,200 receiver values, 3,600 fixes) is kept whole and reads back in time order;
 * a recording stops whole at its size limit; when a new one starts, the oldest kept recordings
 * beyond the total budget are pruned, the newest kept; one kept by the store's first version is
 * listed after the upgrade.
 */

import { expect, test } from '@playwright/test';
import type { MetaRecord, SessionRecord } from '../../src/session/types.ts';
import { simulate } from './sessions.ts';

type Body = Exclude<SessionRecord, MetaRecord>;
interface Recorded {
  id: string; chars: number; lines: number; first: string; counts: Record<string, number>; lastT: number; backwards: number;
  records: number; late: number; bytes: number; full: boolean; fullCalls: number; recorded_s: number; writeFailures: string[];
  pruned: string[]; kept: { id: string; bytes: number; lines: number }[]; usage_bytes: number | null; quota_bytes: number | null;
}

let walk: Body[];
test.beforeAll(async () => {
  // A device records no truth.
  walk = (await simulate('open-sky', 5, 60)).records.filter((r): r is Body => r.type !== 'meta' && r.type !== 'truth');
});

const record = (page: import('@playwright/test').Page, repeats: number, options: Record<string, number> = {}) =>
  page.evaluate(([w, n, o]) => (window as unknown as { campataRecorder: { record(...a: unknown[]): Promise<Recorded> } }).campataRecorder.record(w, n, o), [walk, repeats, options] as const);

test('an hour at 60 Hz is recorded whole in IndexedDB and reads back in time order', async ({ page }) => {
  test.setTimeout(600_000);
  await page.goto('/e2e/pages/recorder.html');
  await page.waitForFunction(() => 'campataRecorder' in window);
  const perMinute: Record<string, number> = {};
  for (const r of walk) perMinute[r.type] = (perMinute[r.type] ?? 0) + 1;
  const hour = await record(page, 60);
  console.log(`an hour: ${hour.records} records, ${(hour.chars / 2 ** 20).toFixed(1)} MiB of log, recorded in ${hour.recorded_s.toFixed(1)} s; origin storage ${((hour.usage_bytes ?? 0) / 2 ** 20).toFixed(0)} MiB used of ${((hour.quota_bytes ?? 0) / 2 ** 20).toFixed(0)} MiB`);
  expect(perMinute.xr).toBe(3600);
  for (const [type, n] of Object.entries(perMinute)) expect(hour.counts[type], type).toBe(60 * n);
  expect(hour.records).toBe(60 * walk.length);
  expect(hour.late).toBe(0);
  expect(hour.backwards).toBe(0);
  expect(hour.full).toBe(false);
  expect(hour.first).toBe('meta');
  expect(hour.lines).toBe(hour.records + 1);
  expect(hour.lastT).toBeGreaterThan(3599);
  expect(hour.chars).toBe(hour.bytes);
  expect(hour.kept.find((k) => k.id === hour.id)).toEqual({ id: hour.id, bytes: hour.chars, lines: hour.lines });
});

test('a recording stops whole at its size limit, and starting one prunes the oldest kept beyond the budget', async ({ page }) => {
  test.setTimeout(120_000);
  await page.goto('/e2e/pages/recorder.html');
  await page.waitForFunction(() => 'campataRecorder' in window);
  const minute = await record(page, 1);
  const limit = Math.floor(minute.chars / 2);
  const capped = await record(page, 1, { maxBytes: limit });
  expect(capped.full).toBe(true);
  expect(capped.fullCalls).toBe(1);
  expect(capped.chars).toBeLessThanOrEqual(limit);
  expect(capped.chars).toBeGreaterThan(limit - 2000); // stopped at the first record that did not fit
  expect(capped.backwards).toBe(0);
  expect(capped.lines).toBe(capped.records + 1);
  expect(capped.lastT).toBeLessThan(minute.lastT);
  // Kept so far: the minute and the capped half (with any earlier test's). A budget of one minute
  // and a half, with room for the next recording's own limit of a quarter minute, keeps only the
  // newest of them.
  const maxBytes = Math.floor(minute.chars / 4);
  const next = await record(page, 0, { maxBytes, keepBytes: capped.chars + maxBytes + 1 });
  expect(next.pruned).toContain(minute.id);
  expect(next.pruned).not.toContain(capped.id);
  expect(next.kept.map((k) => k.id)).toEqual([capped.id, next.id]);
});

test('a recording kept by the first version of the store (chunks only) is listed with its size after the upgrade', async ({ page }) => {
  await page.goto('/e2e/pages/recorder.html');
  await page.waitForFunction(() => 'campataRecorder' in window);
  const chunks = ['{"type":"meta","format":"campata-session","version":1,"source":"device"}\n{"type":"xr","t":1}\n', '{"type":"xr","t":2}\n'];
  const r = await page.evaluate((c) => (window as unknown as { campataRecorder: { fromVersion1(c: string[]): Promise<{ id: string; kept: { id: string; bytes: number; lines: number }[]; text: string }> } }).campataRecorder.fromVersion1(c), chunks);
  expect(r.kept.map((k) => ({ id: k.id, bytes: k.bytes, lines: k.lines }))).toEqual([{ id: r.id, bytes: chunks.join('').length, lines: 3 }]);
  expect(r.text).toBe(chunks.join(''));
});

test('a device that runs out of room ends the recording whole at the last chunk it took, and says why', async ({ page, context }) => {
  test.setTimeout(300_000);
  await page.goto('/e2e/pages/recorder.html');
  await page.waitForFunction(() => 'campataRecorder' in window);
  // The origin's storage quota cut to 1 MiB (DevTools Storage.overrideQuotaForOrigin): ten minutes at 60 Hz (7 MiB of log, some
  // 2.3 MiB as Chromium stores it compressed) do not fit.
  const cdp = await context.newCDPSession(page);
  await cdp.send('Storage.overrideQuotaForOrigin', { origin: new URL(page.url()).origin, quotaSize: 2 ** 20 });
  const r = await record(page, 10);
  console.log(`out of room: ${r.lines} lines kept of ${10 * walk.length + 1}, ${(r.chars / 2 ** 20).toFixed(2)} MiB; ${JSON.stringify(r.writeFailures)}`);
  expect(r.writeFailures).toHaveLength(1);
  expect(r.writeFailures[0]).toMatch(/Quota/i);
  expect(r.full).toBe(true);
  expect(r.lines).toBeLessThan(10 * walk.length + 1);
  expect(r.lines).toBeGreaterThan(1);
  expect(r.backwards).toBe(0);
  // What is kept is whole and says its own size.
  expect(r.kept.find((k) => k.id === r.id)).toEqual({ id: r.id, bytes: r.chars, lines: r.lines });
});
