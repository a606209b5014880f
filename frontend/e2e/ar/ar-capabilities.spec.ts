/**
 * The AR page on devices that lack something: it names what is missing and what to do, and still
 * offers what works. Without WebXR the models near a chosen point are previewed on a normal canvas;
 * a tap on an element shows its properties from the platform's graph. Against a real platform
 * with the demo viaduct, in headless Chromium without the WebXR emulation.
 */

import { expect, test, type Page } from '@playwright/test';
import { PNG } from 'pngjs';
import { startPlatform, type RunningPlatform } from '../support/platform.ts';
import { signInAsInspector } from '../support/sign-in.ts';

let platform: RunningPlatform;
test.beforeAll(async () => {
  platform = await startPlatform();
});
test.afterAll(async () => {
  await platform?.stop();
});

const PASSWORD = 'an inspector passphrase';
const signIn = (page: Page) => signInAsInspector(page, platform, PASSWORD);

test('without Web Bluetooth the page says so, keeps Start AR and the preview, and signs in', async ({ browser }, testInfo) => {
  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 412, height: 915 } });
  await context.addInitScript(() => Object.defineProperty(Navigator.prototype, 'bluetooth', { get: () => undefined, configurable: true }));
  const page = await context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto('/ar');
  const bluetooth = page.locator('#capabilities li[data-capability=web-bluetooth]');
  await expect(bluetooth).toHaveAttribute('data-ok', 'false');
  await expect(bluetooth).toContainText('cannot pair a Bluetooth RTK receiver');
  await expect(page.locator('#connect')).toBeDisabled();
  await expect(page.locator('#message')).toHaveText('Sign in with your user name and password to load the models near you.');
  await signIn(page);
  // The session cookie lasts beyond a reload.
  await page.reload();
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');
  await page.screenshot({ path: testInfo.outputPath('no-bluetooth.png'), fullPage: true });
  expect(errors).toEqual([]);
  await context.close();
});

test('without WebXR the models near a chosen point are previewed, and a tap on a pier shows its properties', async ({ browser }, testInfo) => {
  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 1400, height: 900 } });
  // A browser with no WebXR at all.
  await context.addInitScript(() => Object.defineProperty(Navigator.prototype, 'xr', { get: () => undefined, configurable: true }));
  const page = await context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto('/ar');
  const ar = page.locator('#capabilities li[data-capability=webxr-ar]');
  await expect(ar).toHaveAttribute('data-ok', 'false');
  await expect(ar).toContainText('cannot start augmented reality');
  await expect(page.locator('#start')).toBeDisabled();
  await signIn(page);

  await page.fill('#point input[name=lat]', '40.86919');
  await page.fill('#point input[name=lon]', '14.25741');
  await page.click('#point button[type=submit]');
  await expect(page.locator('#message')).toContainText('1 model(s) within range');
  await expect(page.locator('.hud-models dd')).toHaveText('1 of 1 shown', { timeout: 30_000 });

  // Where the preview's camera projects a pier stem's centre, the stem is drawn and a click picks it.
  const target = await page.evaluate(() => {
    const ar = (window as unknown as { campataAr: { holograms: import('../../src/xr/holograms.ts').Holograms; preview: import('../../src/xr/preview.ts').ModelPreview } }).campataAr;
    const placed = ar.holograms.get(ar.holograms.ids[0]!)!;
    const camera = ar.preview.camera;
    const canvas = document.querySelector<HTMLCanvasElement>('#view')!.getBoundingClientRect();
    const m = placed.model.object.matrixWorld.clone();
    const o = placed.model.offset_m;
    const centre = (e: { box_model_m: { min: number[]; max: number[] } }) => camera.position.clone()
      .set((e.box_model_m.min[0]! + e.box_model_m.max[0]!) / 2 - o[0], (e.box_model_m.min[1]! + e.box_model_m.max[1]!) / 2 - o[1], (e.box_model_m.min[2]! + e.box_model_m.max[2]!) / 2 - o[2])
      .applyMatrix4(m);
    // The stems nearest the camera first: nothing stands between them and it.
    const stems = [...placed.model.elements.values()].filter((e) => e.ifcClass === 'IfcColumn')
      .sort((a, b) => centre(a).distanceTo(camera.position) - centre(b).distanceTo(camera.position));
    for (const stem of stems) {
      const v = centre(stem);
      const distance = v.distanceTo(camera.position);
      const ndc = v.project(camera);
      const x = canvas.left + ((ndc.x + 1) / 2) * canvas.width;
      const y = canvas.top + ((1 - ndc.y) / 2) * canvas.height;
      if (x > canvas.left + 20 && x < canvas.right - 20 && y > canvas.top + 20 && y < canvas.bottom - 20) return { x, y, globalId: stem.globalId, distance };
    }
    return null;
  });
  if (!target) await page.screenshot({ path: testInfo.outputPath('preview-no-stem.png') });
  expect(target, 'no pier stem projects into the open part of the preview').not.toBeNull();
  const png = PNG.sync.read(await page.screenshot({ path: testInfo.outputPath('preview.png') }));
  const at = (x: number, y: number) => { const k = (Math.round(y) * png.width + Math.round(x)) * 4; return [png.data[k]!, png.data[k + 1]!, png.data[k + 2]!]; };
  const sky = [0xdd, 0xe3, 0xea];
  const stem = at(target!.x, target!.y);
  expect(Math.max(...stem.map((v, k) => Math.abs(v - sky[k]!))), `pixel ${stem} at the stem`).toBeGreaterThan(40);

  await page.mouse.click(target!.x, target!.y);
  const panel = page.locator('.element-panel');
  await expect(panel).toBeVisible();
  await expect(panel).toHaveAttribute('data-global-id', target!.globalId);
  // What the panel shows is what the platform's graph says of that element.
  const details = await (await fetch(`${platform.url}/api/models/${await page.evaluate(() => (window as unknown as { campataAr: { holograms: { ids: string[] } } }).campataAr.holograms.ids[0])}/elements/${target!.globalId}`, { headers: { Authorization: `Bearer ${platform.token}` } })).json() as { ifc_class: string; name: string; property_sets: { name: string; properties: { name: string; value: unknown }[] }[] | Record<string, unknown> };
  await expect(panel.locator('h2')).toHaveText(`${details.name} · ${details.ifc_class}`);
  await expect(panel).toContainText('Pset_ColumnCommon');
  await page.screenshot({ path: testInfo.outputPath('preview-element.png') });
  expect(errors).toEqual([]);
  await context.close();
});

test('once visited, /ar opens with no network and shows the models it has cached, and its manifest makes it installable', async ({ browser }, testInfo) => {
  const context = await browser.newContext({ baseURL: platform.url, viewport: { width: 1400, height: 900 } });
  await context.addInitScript(() => Object.defineProperty(Navigator.prototype, 'xr', { get: () => undefined, configurable: true }));
  const page = await context.newPage();
  await page.goto('/ar');
  await signIn(page);
  await page.fill('#point input[name=lat]', '40.86919');
  await page.fill('#point input[name=lon]', '14.25741');
  await page.click('#point button[type=submit]');
  await expect(page.locator('.hud-models dd')).toHaveText('1 of 1 shown', { timeout: 30_000 });
  // The service worker controls the page and holds the shell.
  await page.evaluate(async () => { await navigator.serviceWorker.ready; });
  await page.reload();
  await expect.poll(() => page.evaluate(() => navigator.serviceWorker.controller !== null)).toBe(true);
  const manifest = await (await fetch(`${platform.url}/manifest.webmanifest`)).json() as { start_url: string; display: string; icons: { sizes: string; type: string }[] };
  expect(manifest.start_url).toBe('/ar');
  expect(manifest.display).toBe('standalone');
  expect(manifest.icons.map((i) => i.sizes)).toEqual(expect.arrayContaining(['192x192', '512x512']));

  await context.setOffline(true);
  await page.reload();
  await expect(page.locator('#capabilities li')).toHaveCount(4);
  await page.fill('#point input[name=lat]', '40.86919');
  await page.fill('#point input[name=lon]', '14.25741');
  await page.click('#point button[type=submit]');
  await expect(page.locator('.hud-models dd')).toContainText('1 of 1 shown', { timeout: 30_000 });
  await expect(page.locator('.hud-models dd')).toContainText('models cached on this device are shown');
  await page.screenshot({ path: testInfo.outputPath('offline.png') });
  await context.close();
});
