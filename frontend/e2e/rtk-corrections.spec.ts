import { expect, test } from '@playwright/test';
import { spawn, type ChildProcessWithoutNullStreams } from 'node:child_process';
import { createInterface } from 'node:readline';
import { pythonExecutable } from '../src/rtk/test-support.ts';
import { EmulatedReceiver, NUS_RECEIVER, NUS_RX } from './support/emulated-receiver.ts';

interface Relay { relay: string; token: string; caster: string; mountpoint: string; username: string; password: string; frames: string[] }

let server: ChildProcessWithoutNullStreams;
let relay: Relay;

test.beforeAll(async () => {
  // A local caster serving a real base station's RTCM 3 log, and the platform's relay route.
  // 2026-12-14: the caster used to send the whole log at once and then fall silent; on a loaded
  // machine the page drained it slower than the relay's 30 s idle timeout, the relay took the
  // caster for dead, reconnected and got the log twice. Paced like a live caster (~22 s), it is not.
  server = spawn(pythonExecutable(), ['-m', 'campata.ntrip.testing', '--frame-interval-ms', '20'], { stdio: ['pipe', 'pipe', 'pipe'] });
  const firstLine = await new Promise<string>((resolve, reject) => {
    createInterface({ input: server.stdout }).once('line', resolve);
    server.once('exit', (code) => reject(new Error(`relay helper exited with ${code}`)));
  });
  relay = JSON.parse(firstLine) as Relay;
});

test.afterAll(() => {
  server.stdin.end();
  server.kill();
});

test('corrections from an NTRIP caster reach the receiver through the relay, byte for byte', async ({ browser, page }) => {
  test.setTimeout(120_000);
  await page.goto('/e2e/pages/rtk.html?mode=poll&chunk=244');
  const receiver = await EmulatedReceiver.create(browser, page, {
    address: '09:09:09:09:09:06', name: 'ZED-F9P rover',
    services: NUS_RECEIVER,
  });
  await page.click('#connect');
  await expect(page.locator('#status')).toHaveAttribute('data-state', 'connected');
  const expected = Buffer.from(relay.frames.join(''), 'hex');

  await page.evaluate((r) => {
    window.campataRtk.startCorrections({
      url: r.relay, token: r.token, caster: r.caster, mountpoint: r.mountpoint, username: r.username, password: r.password, version: 2,
    });
  }, relay);
  await expect.poll(() => receiver.writes(NUS_RX).reduce((n, w) => n + w.length, 0), { timeout: 90_000 }).toBe(expected.length);
  expect(Buffer.concat(receiver.writes(NUS_RX)).equals(expected)).toBe(true);
  expect(Math.max(...receiver.writes(NUS_RX).map((w) => w.length))).toBeLessThanOrEqual(244);
  const relayStatus = await page.evaluate(() => window.campataRtk.relay?.status);
  expect(relayStatus).toMatchObject({ state: 'streaming', frames: relay.frames.length, bytes: expected.length });
  const status = await page.evaluate(() => window.campataRtk.connection.status);
  expect(status.corrections).toMatchObject({ bytesWritten: expected.length, droppedBytes: 0 });
  await receiver.close();
});

test('a refused caster password stops the corrections and says why', async ({ page }) => {
  await page.goto('/e2e/pages/rtk.html');
  await page.evaluate((r) => {
    window.campataRtk.startCorrections({ url: r.relay, token: r.token, caster: r.caster, mountpoint: r.mountpoint, username: r.username, password: 'wrong', version: 1 });
  }, relay);
  await expect.poll(() => page.evaluate(() => window.campataRtk.relayStatuses.at(-1)?.state)).toBe('failed');
  const status = await page.evaluate(() => window.campataRtk.relayStatuses.at(-1));
  expect(status?.lastCode).toBe('caster-unauthorized');
  expect(status?.text).toContain('refused the credentials');
});
