/**
 * Background Sync of waiting photos against a real platform (`campata demo` + `campata serve`, the
 * built client and its service worker): an inspector signed in with name and password (the
 * platform's session cookie) queues a posed photo on /ar with the network off; the page asks for a
 * sync and is closed; with the network back, the browser's sync event (dispatched here through
 * DevTools, as Chromium does when it sees the network return) has the service worker upload it, with
 * the session's cookie and CSRF token: the photo is on the platform, sent by the worker, and no
 * longer on the device.
 */

import { expect, test, type Page } from '@playwright/test';
import { PHOTO_SYNC_TAG } from '../../src/capture/background-upload.ts';
import { startPlatform, type RunningPlatform } from '../support/platform.ts';
import { signInAsInspector } from '../support/sign-in.ts';
import { makePose, intrinsicsOfFov, posedJpeg } from '../browser/support.ts';

let platform: RunningPlatform;
test.beforeAll(async () => {
  platform = await startPlatform();
});
test.afterAll(async () => {
  await platform?.stop();
});

const PASSWORD = 'a field inspector passphrase';
const signIn = (page: Page) => signInAsInspector(page, platform, PASSWORD);

const waitingOnDevice = (page: Page) => page.evaluate(() => new Promise<number>((resolve, reject) => {
  const req = indexedDB.open('campata-capture');
  req.onsuccess = () => {
    const db = req.result;
    const names = [...db.objectStoreNames];
    if (names.length === 0) return resolve(0);
    const count = db.transaction(names[0]!, 'readonly').objectStore(names[0]!).count();
    count.onsuccess = () => resolve(count.result);
    count.onerror = () => reject(count.error);
  };
  req.onerror = () => reject(req.error);
}));

test('a photo queued offline is uploaded by the service worker on Background Sync, the page closed', async ({ browser }) => {
  test.setTimeout(180_000);
  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 412, height: 915 } });
  const uploads: { status: number; fromWorker: boolean }[] = [];
  context.on('requestfinished', async (request) => {
    if (request.method() !== 'POST' || !request.url().endsWith('/api/images')) return;
    uploads.push({ status: (await request.response())?.status() ?? 0, fromWorker: request.serviceWorker() !== null });
  });
  const page = await context.newPage();
  await page.goto('/ar');
  await signIn(page);
  await page.evaluate(async () => { await navigator.serviceWorker.ready; });
  await page.reload();
  await expect.poll(() => page.evaluate(() => navigator.serviceWorker.controller !== null)).toBe(true);
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');

  const jpeg = await posedJpeg(makePose({ lat_deg: 40.86925, lon_deg: 14.25745, h_ellipsoid_m: 103.5 }, { x: 0.5, y: 0.5, z: 0.5, w: 0.5 }, intrinsicsOfFov(64, 48, 60), Date.UTC(2026, 11, 20, 9, 30)));
  await context.setOffline(true);
  const sha256 = await page.evaluate(async (bytes) => {
    type Queue = { add(p: { sha256: string; filename: string; blob: Blob }): Promise<unknown>; current: { waiting: number; blocked: string | null } };
    const ar = (window as unknown as { campataAr: { photosReady: Promise<void>; uploads: Queue } }).campataAr;
    await ar.photosReady;
    const data = new Uint8Array(bytes);
    const hash = [...new Uint8Array(await crypto.subtle.digest('SHA-256', data))].map((b) => b.toString(16).padStart(2, '0')).join('');
    await ar.uploads.add({ sha256: hash, filename: 'IMG_background.jpg', blob: new Blob([data], { type: 'image/jpeg' }) });
    return hash;
  }, [...jpeg]);
  // No network: the page's queue waits and asks for a sync.
  await expect.poll(() => page.evaluate(async (tag) => {
    const registration = await navigator.serviceWorker.ready as unknown as { sync: { getTags(): Promise<string[]> } };
    return (await registration.sync.getTags()).includes(tag);
  }, PHOTO_SYNC_TAG), { timeout: 30_000 }).toBe(true);
  expect(uploads.filter((u) => u.status >= 200 && u.status < 300)).toEqual([]);
  await page.close();

  await context.setOffline(false);
  const other = await context.newPage();
  await other.goto('/'); // the scenes page: it uploads nothing
  const cdp = await context.newCDPSession(other);
  const registrations: { registrationId: string; scopeURL: string }[] = [];
  cdp.on('ServiceWorker.workerRegistrationUpdated', (e: { registrations: { registrationId: string; scopeURL: string }[] }) => registrations.push(...e.registrations));
  await cdp.send('ServiceWorker.enable');
  await expect.poll(() => registrations.length).toBeGreaterThan(0);
  await cdp.send('ServiceWorker.dispatchSyncEvent', { origin: platform.url, registrationId: registrations[0]!.registrationId, tag: PHOTO_SYNC_TAG, lastChance: false });

  await expect.poll(async () => (await fetch(`${platform.url}/api/images/${sha256}`, { headers: { Authorization: `Bearer ${platform.token}` } })).status, { timeout: 60_000 }).toBe(200);
  await expect.poll(() => waitingOnDevice(other)).toBe(0);
  console.log(`uploads: ${JSON.stringify(uploads)}`);
  expect(uploads.filter((u) => u.status === 201)).toEqual([{ status: 201, fromWorker: true }]);
  await context.close();
});
