/** Messages between rear-camera.ts and the camera frame worker (frame-worker.ts). */

export type FrameRequest =
  /** The camera's frames (MediaStreamTrackProcessor.readable, transferred). */
  | { type: 'frames'; readable: ReadableStream<VideoFrame> }
  /** The next frame, please. */
  | { type: 'next'; id: number };

export type FrameResponse =
  /** The requested frame has arrived (stamp it now); its bitmap follows. */
  | { type: 'arrived'; id: number }
  | { type: 'frame'; id: number; bitmap: ImageBitmap }
  | { type: 'failed'; id: number; error: string };
