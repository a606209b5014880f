/**
 * Test page for the AR page's rear camera (src/capture/rear-camera.ts): `window.campataCamera.grab(policy)`
 * opens the camera with that still policy, takes one photo and gives back what it was (kind, size,
 * times, why stills are off), and the spread of its pixels (a real picture is not one colour).
 */

import { RearCamera, type StillPolicy } from '../../src/capture/rear-camera.ts';

async function grab(policy: StillPolicy) {
  const camera = new RearCamera(policy);
  try {
    const called_s = performance.now() / 1000;
    const frame = await camera.grab();
    const returned_s = performance.now() / 1000;
    const canvas = new OffscreenCanvas(64, 64);
    const ctx = canvas.getContext('2d')!;
    ctx.drawImage(frame.bitmap, 0, 0, 64, 64);
    const px = ctx.getImageData(0, 0, 64, 64).data;
    let lo = 255, hi = 0;
    for (let i = 0; i < px.length; i += 4) { lo = Math.min(lo, px[i + 1]!); hi = Math.max(hi, px[i + 1]!); }
    return {
      kind: frame.kind, width: frame.bitmap.width, height: frame.bitmap.height, t_s: frame.t_s, bracket_s: frame.bracket_s,
      video: frame.video, stillsOff: camera.stillsOff, frameSource: camera.frameSource, called_s, returned_s, greenSpread: hi - lo,
    };
  } finally {
    camera.dispose();
  }
}

(window as unknown as { campataCamera: { grab: typeof grab } }).campataCamera = { grab };
