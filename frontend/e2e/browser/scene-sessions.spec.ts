/**
 * The field sessions of a scene in the scene view (`/scenes/{id}`), against a real platform
 * (`campata demo` + `campata serve`): session logs as the AR page records them (simulated walks at
 * the demo viaduct by `campata sim`, with a device's meta line and no truth records) uploaded
 * through `POST /api/sessions` by two people; a viewer sees them newest upload first with when,
 * who, how long, which receiver and device and what they hold, and downloads each log byte for
 * byte. A log recorded far from every model is in no scene and not listed.
 */

import { readFile } from 'node:fs/promises';
import { expect, test } from '@playwright/test';
import { say } from '../../src/browser/text.ts';
import { parseSession } from '../../src/session/read.ts';
import type { MetaRecord, SessionRecord } from '../../src/session/types.ts';
import { formatRecord, newMeta } from '../../src/session/write.ts';
import { startPlatform, type RunningPlatform } from '../support/platform.ts';
import { simulate } from '../ar/sessions.ts';
import { api, consoleErrors, sceneReady, signIn } from './support.ts';

let platform: RunningPlatform;
let viewerToken: string;
test.beforeAll(async () => {
  test.setTimeout(180_000);
  platform = await startPlatform();
  viewerToken = await platform.addUser('viewer', 'viewer');
});
test.afterAll(async () => {
  await platform?.stop();
});

type Body = Exclude<SessionRecord, MetaRecord>;

/** A log as the AR page writes it: its meta line, then the records (a device records no truth). */
function deviceLog(meta: MetaRecord, records: readonly SessionRecord[]): string {
  return [meta, ...records.filter((r) => r.type !== 'meta' && r.type !== 'truth')].map(formatRecord).join('');
}

interface Uploaded { id: string; author: string; scene_id: string | null; duration_s: number }

async function uploadSession(token: string, log: string): Promise<Uploaded> {
  const r = await fetch(`${platform.url}/api/sessions`, { method: 'POST', headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/jsonl' }, body: log });
  expect(r.status, await r.clone().text()).toBe(201);
  return (await r.json()) as Uploaded;
}

/** What a log holds, read back by the client's own reader: its length and its records by type. */
function contentsOf(log: string): { duration_s: number; counts: Record<string, number> } {
  const parsed = parseSession(log);
  expect(parsed.invalid).toEqual([]);
  const records = parsed.records.filter((r): r is Body => r.type !== 'meta');
  const counts: Record<string, number> = {};
  for (const r of records) counts[r.type] = (counts[r.type] ?? 0) + 1;
  return { duration_s: records[records.length - 1]!.t - records[0]!.t, counts };
}

test('a scene lists its field sessions, newest first, with who, when, how long, receiver and device, each downloadable byte for byte', async ({ browser }, testInfo) => {
  test.setTimeout(240_000);
  const walk = await simulate('open-sky', 4, 60);
  const firstHalf = walk.records.filter((r): r is Body => r.type !== 'meta' && r.t <= 30);
  // Two photos taken during the first walk, as the page records its shutter presses.
  const shots: Body[] = [10.5, 20.25].map((t, k) => ({ type: 'capture', t, id: `shot${k}`, sha256: String(k).repeat(64) }));
  const withShots = [...firstHalf, ...shots].sort((a, b) => a.t - b.t);
  const phone = { userAgent: 'Mozilla/5.0 (Linux; Android 14; Pixel 8 Pro) AppleWebKit/537.36 (KHTML, like Gecko) Chrome/131.0.0.0 Mobile Safari/537.36', viewport: { width: 412, height: 915 } };
  const logs = {
    inspector: deviceLog(newMeta('device', { created: '2026-05-16T09:12:00.000Z', device: phone, receiver: { transport: 'nus', name: 'Reach RX', state: 'connected' } }), withShots),
    manager: deviceLog(newMeta('device', { created: '2026-05-17T14:03:00.000Z', device: { ...phone, userAgent: phone.userAgent.replace('Pixel 8 Pro', 'SM-S921B') }, receiver: { transport: 'lns', name: 'Arrow 100', state: 'connected' } }), walk.records),
    // Far from every model (1° north, no receiver bytes): in no scene.
    elsewhere: deviceLog(newMeta('device', { created: '2026-05-18T08:00:00.000Z', device: phone, receiver: { transport: 'nus', name: 'Reach RX', state: 'connected' } }),
      firstHalf.filter((r) => r.type !== 'ble').map((r) => (r.type === 'fix' ? { ...r, lat: r.lat + 1 } : r))),
  };
  const inspectorSession = await uploadSession(platform.token, logs.inspector);
  const managerSession = await uploadSession(platform.managerToken, logs.manager);
  const elsewhere = await uploadSession(platform.token, logs.elsewhere);
  const scenes = await api<{ data: { id: string; name: string }[] }>(platform.url, platform.token, '/api/scenes');
  const sceneId = scenes.data.find((s) => s.name === 'Volto Santo')!.id;
  expect(inspectorSession.scene_id).toBe(sceneId);
  expect(managerSession.scene_id).toBe(sceneId);
  expect(elsewhere.scene_id).toBeNull();

  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 1280, height: 800 }, acceptDownloads: true });
  const page = await context.newPage();
  const errors = consoleErrors(page);
  await signIn(page, viewerToken);
  await page.goto(`/scenes/${sceneId}`);
  await sceneReady(page);
  const rows = page.locator('[data-role=sessions] > li');
  await expect(rows).toHaveCount(2, { timeout: 30_000 });
  // Newest upload first.
  expect(await rows.evaluateAll((lis) => lis.map((li) => (li as HTMLElement).dataset.sessionId))).toEqual([managerSession.id, inspectorSession.id]);

  const expected = [
    { session: managerSession, log: logs.manager, author: 'manager', created: '2026-05-17T14:03:00.000Z', receiver: 'Arrow 100', device: 'SM-S921B' },
    { session: inspectorSession, log: logs.inspector, author: 'inspector', created: '2026-05-16T09:12:00.000Z', receiver: 'Reach RX', device: 'Pixel 8 Pro' },
  ];
  for (const [k, e] of expected.entries()) {
    const row = rows.nth(k);
    const { duration_s, counts } = contentsOf(e.log);
    await expect(row.locator('[data-field=when]')).toHaveText(say.dateTime(e.created));
    await expect(row.locator('[data-field=who]')).toHaveText(say.sessionBy(e.author, duration_s));
    await expect(row.locator('[data-field=receiver]')).toContainText(e.receiver);
    await expect(row.locator('[data-field=device]')).toContainText(e.device);
    await expect(row.locator('[data-field=records]')).toHaveText(say.sessionRecords(counts));
    const [download] = await Promise.all([page.waitForEvent('download'), row.locator('[data-action=download]').click()]);
    expect(download.suggestedFilename()).toBe(`session-${e.session.id.slice(0, 12)}.jsonl`);
    const bytes = await readFile((await download.path())!, 'utf8');
    expect(bytes === e.log, `the downloaded log of ${e.author} is the uploaded one, byte for byte`).toBe(true);
  }
  // The first walk's two shutter presses are counted as photos.
  expect(contentsOf(logs.inspector).counts.capture).toBe(2);
  await page.locator('.sessions').screenshot({ path: testInfo.outputPath('sessions.png') });
  expect(errors).toEqual([]);
  await context.close();
});
