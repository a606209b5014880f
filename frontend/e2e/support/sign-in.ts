/** Signs the inspector in on a page's sign-in form (`/ar`, `/receiver`), as a person does. */

import { expect, type Page } from '@playwright/test';
import type { RunningPlatform } from './platform.ts';

export async function signInAsInspector(page: Page, platform: RunningPlatform, password: string): Promise<void> {
  await platform.setPassword('inspector', password);
  await page.fill('#signin input[name=name]', 'inspector');
  await page.fill('#signin input[name=password]', password);
  await page.click('#signin button[type=submit]');
  await expect(page.locator('#user')).toHaveText('Signed in as inspector (inspector).');
}
