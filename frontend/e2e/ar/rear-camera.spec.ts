/**
 * The AR page's rear camera in Chromium with its fake camera device behind getUserMedia (a moving
 * test pattern, 3840 x 2160 video; ImageCapture.takePhoto gives 3840 x 2160 stills, its photo
 * capabilities claim 1920 x 1080 at most): with stills wanted always, a photo is a takePhoto still,
 * stamped inside the call with the bracket it may have been exposed in; by default a still that is
 * not larger than the video frames is not worth its shutter lag, and the photo is the next video
 * frame, saying why, read and converted in the camera frame worker.
 */

import { expect, test } from '@playwright/test';
import { CHROMIUM_ARGS } from '../replay/chromium.ts';

test.use({
  launchOptions: {
    executablePath: process.env.CAMPATA_CHROMIUM ?? '/usr/bin/chromium',
    args: [...CHROMIUM_ARGS, '--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream'],
  },
});

type Grabbed = {
  kind: string; width: number; height: number; t_s: number; bracket_s: [number, number] | null;
  video: { width: number; height: number }; stillsOff: string | null; frameSource: string; called_s: number; returned_s: number; greenSpread: number;
};

test('a photo is a full-resolution takePhoto still where stills are wanted, stamped within its exposure bracket; else the next video frame', async ({ page }) => {
  await page.goto('/e2e/pages/camera.html');
  await page.waitForFunction(() => 'campataCamera' in window);
  const grab = (policy: string) => page.evaluate((p) => (window as unknown as { campataCamera: { grab(p: string): Promise<Grabbed> } }).campataCamera.grab(p), policy);

  const still = await grab('always');
  console.log(`still: ${JSON.stringify(still)}`);
  expect(still.kind).toBe('still');
  expect(still.stillsOff).toBeNull();
  expect([still.width, still.height]).toEqual([still.video.width, still.video.height]);
  expect(still.greenSpread).toBeGreaterThan(50);
  const [start, end] = still.bracket_s!;
  expect(start).toBeGreaterThanOrEqual(still.called_s);
  expect(end).toBeLessThanOrEqual(still.returned_s);
  expect(end).toBeGreaterThan(start);
  expect(still.t_s).toBeCloseTo((start + end) / 2, 9);

  const frame = await grab('when-larger');
  console.log(`video frame: ${JSON.stringify(frame)}`);
  expect(frame.kind).toBe('video-frame');
  // Read and converted in the frame worker (MediaStreamTrackProcessor), not on the page's main thread.
  expect(frame.frameSource).toBe('worker');
  expect(frame.greenSpread).toBeGreaterThan(50);
  expect(frame.bracket_s).toBeNull();
  expect(frame.stillsOff).toMatch(/not larger than the video frames \(3840x2160\)/);
  expect([frame.width, frame.height]).toEqual([frame.video.width, frame.video.height]);
  expect(frame.t_s).toBeGreaterThanOrEqual(frame.called_s);
  expect(frame.t_s).toBeLessThanOrEqual(frame.returned_s);
});
