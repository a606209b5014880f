/**
 * Height correction from the AR page against a real platform (`campata demo` + `campata serve`):
 * an inspector nudges the demo viaduct up and saves it for everyone; a second browser context
 * opens the page and gets the corrected georeference, with its author; a viewer's correction is
 * refused; a manager reverts it and the previous georeference is back, exactly. The page's preview
 * (a point entered by hand) places the models without AR, which is all the correction needs.
 */

import { expect, test, type Browser } from '@playwright/test';
import { TEXT } from '../../src/ui/text.ts';
import type { ModelGeoreference } from '../../src/xr/placement.ts';
import { startPlatform, type RunningPlatform } from '../support/platform.ts';

let platform: RunningPlatform;
let viewerToken: string;
test.beforeAll(async () => {
  platform = await startPlatform();
  viewerToken = await platform.addUser('viewer', 'viewer');
});
test.afterAll(async () => {
  await platform?.stop();
});

/** /ar signed in with this token, previewing the demo viaduct's site; resolves once the model is shown. */
async function openAt(browser: Browser, token: string) {
  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 412, height: 915 } });
  await context.addInitScript(() => Object.defineProperty(Navigator.prototype, 'xr', { get: () => undefined, configurable: true }));
  await context.addInitScript((t: string) => localStorage.setItem('campata.token', t), token);
  const page = await context.newPage();
  await page.goto('/ar');
  await page.fill('#point input[name=lat]', '40.86919');
  await page.fill('#point input[name=lon]', '14.25741');
  await page.click('#point button[type=submit]');
  await page.waitForFunction(() => (window as unknown as { campataAr: { holograms: { size: number } } }).campataAr.holograms.size > 0, undefined, { timeout: 60_000 });
  // The toggle beside the shutter: named from the page's text table, its caption shown.
  const toggle = page.getByRole('button', { name: TEXT['ar.correction'], exact: true });
  await expect(toggle).toHaveText(TEXT['ar.correction.open']);
  await toggle.click();
  await expect(toggle).toHaveAttribute('aria-expanded', 'true');
  return { context, page };
}

const shownGeoreference = (page: import('@playwright/test').Page) => page.evaluate(() => {
  const h = (window as unknown as { campataAr: { holograms: import('../../src/xr/holograms.ts').Holograms } }).campataAr.holograms;
  return { id: h.ids[0]!, georeference: h.get(h.ids[0]!)!.georeference };
});

async function api<T>(path: string): Promise<T> {
  const response = await fetch(platform.url + path, { headers: { Authorization: `Bearer ${platform.token}` } });
  expect(response.status, path).toBe(200);
  return (await response.json()) as T;
}

/** The model once its georeference job has run: ready, with this altitude. */
async function settled(id: string, altitude_m: number): Promise<ModelGeoreference> {
  let model = await api<{ status: string; georeference: ModelGeoreference }>(`/api/models/${id}`);
  const deadline = Date.now() + 60_000;
  while (model.status !== 'ready' || Math.abs(model.georeference.altitude_m - altitude_m) > 1e-9) {
    expect(Date.now() < deadline, `model ${id} did not settle at ${altitude_m} m (${model.status}, ${model.georeference.altitude_m})`).toBe(true);
    await new Promise((r) => setTimeout(r, 200));
    model = await api(`/api/models/${id}`);
  }
  return model.georeference;
}

test('a height correction made in one browser is seen by another with its author; a viewer is refused; a manager reverts it exactly', async ({ browser }, testInfo) => {
  test.setTimeout(240_000);
  const inspector = await openAt(browser, platform.token);
  const { id, georeference: base } = await shownGeoreference(inspector.page);
  const status = inspector.page.locator('.correction-status');
  await expect(status).toHaveText('Not corrected in the field.');
  for (let k = 0; k < 3; k++) await inspector.page.click('#height-up');
  await inspector.page.click('#yaw-right');
  await expect(inspector.page.locator('.correction-offset')).toHaveText('+0.15 m, +0.1° (not saved)');
  // The preview moved the hologram on this device only.
  expect((await shownGeoreference(inspector.page)).georeference.altitude_m).toBeCloseTo(base.altitude_m + 0.15, 9);
  expect((await api<{ georeference: ModelGeoreference }>(`/api/models/${id}`)).georeference.altitude_m).toBe(base.altitude_m);
  await inspector.page.click('#correction-save');
  await expect(status).toContainText('Corrected by inspector on', { timeout: 30_000 });
  await expect(status).toContainText('(+0.15 m)');
  await inspector.page.screenshot({ path: testInfo.outputPath('corrected.png') });
  const corrected = await settled(id, base.altitude_m + 0.15);
  expect(corrected.azimuth_deg).toBeCloseTo((base.azimuth_deg + 0.1) % 360, 9);
  await inspector.context.close();

  // Another person's browser gets the corrected model and who corrected it.
  const viewer = await openAt(browser, viewerToken);
  const seen = (await shownGeoreference(viewer.page)).georeference;
  expect(seen.altitude_m).toBe(corrected.altitude_m);
  expect(seen.azimuth_deg).toBe(corrected.azimuth_deg);
  await expect(viewer.page.locator('.correction-status')).toContainText('Corrected by inspector on');
  // A viewer may look but not correct.
  await viewer.page.click('#height-down');
  await viewer.page.click('#correction-save');
  await expect(viewer.page.locator('.correction-status')).toContainText('The correction was not saved:');
  expect((await api<{ count: number }>(`/api/models/${id}/georeference/revisions`)).count).toBe(1);
  await expect(viewer.page.locator('#correction-revert')).toBeHidden();

  // A manager reverts it: the previous georeference, exactly.
  const manager = await openAt(browser, platform.managerToken);
  await expect(manager.page.locator('#correction-revert')).toBeVisible();
  await manager.page.click('#correction-revert');
  await expect(manager.page.locator('.correction-status')).toContainText('Correction reverted by manager on', { timeout: 30_000 });
  const restored = await settled(id, base.altitude_m);
  for (const k of ['latitude_deg', 'longitude_deg', 'altitude_m', 'azimuth_deg', 'scale'] as const) expect(restored[k], k).toBe(base[k]);
  await manager.context.close();

  await viewer.page.reload();
  await viewer.page.fill('#point input[name=lat]', '40.86919');
  await viewer.page.fill('#point input[name=lon]', '14.25741');
  await viewer.page.click('#point button[type=submit]');
  await viewer.page.waitForFunction(() => (window as unknown as { campataAr: { holograms: { size: number } } }).campataAr.holograms.size > 0, undefined, { timeout: 60_000 });
  expect((await shownGeoreference(viewer.page)).georeference.altitude_m).toBe(base.altitude_m);
  await viewer.context.close();
});
