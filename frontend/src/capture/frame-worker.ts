/**
 * The camera's video frames, off the page's main thread (a module worker): it reads the rear
 * camera's frames from a MediaStreamTrackProcessor's stream (handed over by rear-camera.ts) and
 * closes each at once, until the page asks for one. The next frame to arrive after the request is
 * announced (`arrived`, so the page stamps its time on its own clock) and then turned into an
 * ImageBitmap here and transferred (`frame`). ImageCapture.grabFrame() does that conversion on the
 * page's main thread: some 200 ms for a 3840 x 2160 frame on this machine's software GL
 * (scripts/profile-capture.ts), which stalled every capture.
 */

import type { FrameRequest, FrameResponse } from './frame-protocol.ts';

const scope = self as unknown as DedicatedWorkerGlobalScope;
const wanted: number[] = [];

async function pump(readable: ReadableStream<VideoFrame>): Promise<void> {
  const reader = readable.getReader();
  for (;;) {
    const { value: frame, done } = await reader.read();
    if (done) {
      for (const id of wanted.splice(0)) scope.postMessage({ type: 'failed', id, error: 'the camera stopped' } satisfies FrameResponse);
      return;
    }
    const id = wanted.shift();
    if (id === undefined) {
      frame.close();
      continue;
    }
    scope.postMessage({ type: 'arrived', id } satisfies FrameResponse);
    try {
      const bitmap = await createImageBitmap(frame);
      scope.postMessage({ type: 'frame', id, bitmap } satisfies FrameResponse, [bitmap]);
    } catch (error) {
      scope.postMessage({ type: 'failed', id, error: error instanceof Error ? error.message : String(error) } satisfies FrameResponse);
    } finally {
      frame.close();
    }
  }
}

scope.onmessage = (event: MessageEvent<FrameRequest>) => {
  const request = event.data;
  if (request.type === 'frames') void pump(request.readable);
  else wanted.push(request.id);
};
