/**
 * Signing in on the pages with a user name and password, against a real platform: the session
 * cookie is HttpOnly, Secure and SameSite=Strict, nothing of it reaches localStorage, it lasts
 * beyond a reload and carries the pages' writes (with their CSRF header); a wrong password is told
 * without signing in; signing out ends it. The scenes page, the AR page and the receiver page.
 */

import { expect, test } from '@playwright/test';
import { startPlatform, type RunningPlatform } from './support/platform.ts';

let platform: RunningPlatform;
const PASSWORDS = { manager: 'a manager passphrase', inspector: 'an inspector passphrase' };

test.beforeAll(async () => {
  platform = await startPlatform();
  await platform.setPassword('manager', PASSWORDS.manager);
  await platform.setPassword('inspector', PASSWORDS.inspector);
});
test.afterAll(async () => {
  await platform?.stop();
});

test('the scenes page signs a manager in with the cookie, creates a scene with it and signs out', async ({ browser }) => {
  const context = await browser.newContext({ baseURL: platform.url });
  const page = await context.newPage();
  const errors: string[] = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto('/');
  await expect(page.locator('#message')).toHaveText('Sign in with your user name and password to see the scenes.');
  await page.fill('#signin input[name=name]', 'manager');
  await page.fill('#signin input[name=password]', 'not the passphrase');
  await page.click('#signin button[type=submit]');
  await expect(page.locator('#message')).toContainText('wrong user name or password');
  expect((await context.cookies()).map((c) => c.name)).not.toContain('campata_session');

  await page.fill('#signin input[name=name]', 'manager');
  await page.fill('#signin input[name=password]', PASSWORDS.manager);
  await page.click('#signin button[type=submit]');
  await expect(page.locator('#signin [data-role=user]')).toHaveText('manager (manager)');
  const session = (await context.cookies()).find((c) => c.name === 'campata_session');
  expect(session).toMatchObject({ httpOnly: true, secure: true, sameSite: 'Strict', path: '/' });
  expect(await page.evaluate(() => [document.cookie.includes('campata_session'), localStorage.getItem('campata.token')]))
    .toEqual([false, null]);
  await expect(page.locator('#scene-list')).toContainText('Volto Santo');

  await page.reload();
  await expect(page.locator('#signin [data-role=user]')).toHaveText('manager (manager)');
  await page.fill('#new-scene input[name=name]', 'Ponte signed in');
  await page.click('#new-scene button[type=submit]');
  await expect(page.locator('#scene-list')).toContainText('Ponte signed in');

  await page.click('#signin [data-action=signout]');
  await expect(page.locator('#message')).toHaveText('Sign in with your user name and password to see the scenes.');
  expect((await context.cookies()).map((c) => c.name)).not.toContain('campata_session');
  const replayed = await fetch(`${platform.url}/api/users/me`, { headers: { Cookie: `campata_session=${session!.value}` } });
  expect(replayed.status).toBe(401); // ended on the server, not only forgotten by the browser
  expect(errors).toEqual([]);
  await context.close();
});

test('the AR page and the receiver page sign an inspector in with the same cookie', async ({ browser }) => {
  const context = await browser.newContext({ baseURL: platform.url });
  const page = await context.newPage();
  await page.goto('/ar');
  await page.fill('#signin input[name=name]', 'inspector');
  await page.fill('#signin input[name=password]', PASSWORDS.inspector);
  await page.click('#signin button[type=submit]');
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');
  await page.goto('/receiver');
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');
  await page.click('#signout');
  await expect(page.locator('#user')).toHaveText('Not signed in: sign in as an inspector, or give an API token, to relay corrections.');
  await page.fill('#signin input[name=name]', 'inspector');
  await page.fill('#signin input[name=password]', PASSWORDS.inspector);
  await page.click('#signin button[type=submit]');
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');
  await context.close();
});
