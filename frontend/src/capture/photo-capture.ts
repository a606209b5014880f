/**
 * The shutter: takes a photo from the AR view and puts it in the upload queue with its pose.
 *
 * Where the browser granted WebXR raw camera access, the image is the next XR frame's camera image
 * and belongs to that frame's pose exactly; otherwise the rear camera (getUserMedia) gives a
 * full-resolution still or a video frame (rear-camera.ts) and the pose is the engine's at its
 * time, interpolated (pose-history.ts); a still's sigmas are widened by the motion while it may
 * have been exposed (photo-pose.ts bracketedPose). The pose,
 * mode and sigmas go into the JPEG's EXIF/XMP in the encoder worker (encode-worker.ts), so the
 * main thread only grabs the frame and hands it over. A photo taken before registration is kept
 * without a pose (the platform stores it as unregistered) and the result says why.
 *
 * Photos are taken one after the other: a shutter press while one is being encoded waits its turn.
 */

import { intrinsicsFromProjection, type CameraOffset, type PinholeIntrinsics } from '../imagepose/index.ts';
import type { XrSession } from '../xr/xr-session.ts';
import type { CaptureEncoder } from './encoder.ts';
import { bracketedPose, coverIntrinsics, imagePoseOf, REAR_CAMERA_OFFSET, stillIntrinsics, XR_CAMERA_OFFSET } from './photo-pose.ts';
import type { CapturePose, PoseHistory } from './pose-history.ts';
import type { RearCamera } from './rear-camera.ts';
import type { UploadQueue } from './upload-queue.ts';

export interface CaptureResult {
  sha256: string;
  /** The image's time on the XR frames' clock, s. */
  t_s: number;
  /** The XR view's camera image, a full-resolution still of the rear camera, or its video frame. */
  source: 'xr-camera' | 'rear-camera-still' | 'rear-camera';
  /** The pose written into the photo, or null (and `why`) when there was none. */
  pose: CapturePose | null;
  why: string | null;
  width: number;
  height: number;
  /** The worker's time to encode, write the pose and hash, ms. */
  encode_ms: number;
}

export interface PhotoCaptureParts {
  history: PoseHistory;
  encoder: CaptureEncoder;
  queue: UploadQueue;
  camera: RearCamera;
  /** The running AR session, or null. */
  xr: () => XrSession | null;
}

const pad = (n: number) => String(n).padStart(2, '0');

/** File name of a photo taken at Unix ms `at` (UTC): IMG_20261219_231502_250.jpg. */
export function photoFilename(at_ms: number): string {
  const d = new Date(at_ms);
  return `IMG_${d.getUTCFullYear()}${pad(d.getUTCMonth() + 1)}${pad(d.getUTCDate())}_${pad(d.getUTCHours())}${pad(d.getUTCMinutes())}${pad(d.getUTCSeconds())}_${String(d.getUTCMilliseconds()).padStart(3, '0')}.jpg`;
}

export class PhotoCapture {
  private turn: Promise<unknown> = Promise.resolve();
  taken = 0;
  failed = 0;
  last: CaptureResult | null = null;
  lastError: string | null = null;

  constructor(private readonly parts: PhotoCaptureParts) {}

  /** Takes a photo (queued after any in progress). Rejects with a readable message. */
  capture(): Promise<CaptureResult> {
    const next = this.turn.then(() => this.takeOne());
    this.turn = next.catch(() => undefined);
    return next.then(
      (result) => { this.taken++; this.last = result; this.lastError = null; return result; },
      (error: unknown) => { this.failed++; this.lastError = error instanceof Error ? error.message : String(error); throw error; },
    );
  }

  private async takeOne(): Promise<CaptureResult> {
    const xr = this.parts.xr();
    if (!xr?.active) throw new Error('start AR first: a photo takes its pose from the AR session');
    let bitmap: ImageBitmap, t_s: number, intrinsics: PinholeIntrinsics, source: CaptureResult['source'], offset: CameraOffset;
    let bracket: readonly [number, number] | null = null;
    const image = await xr.nextCameraImage();
    if (image) {
      ({ bitmap, t_s } = image);
      intrinsics = intrinsicsFromProjection(image.projection, image.width, image.height);
      source = 'xr-camera';
      offset = XR_CAMERA_OFFSET;
    } else {
      const view = xr.viewProjection();
      if (!view) throw new Error('the AR view is not drawn yet');
      const frame = await this.parts.camera.grab();
      ({ bitmap, t_s } = frame);
      if (frame.kind === 'still') {
        intrinsics = stillIntrinsics(coverIntrinsics(view.projection, view.width, view.height, frame.video.width, frame.video.height), bitmap.width, bitmap.height);
        bracket = frame.bracket_s;
      } else {
        intrinsics = coverIntrinsics(view.projection, view.width, view.height, bitmap.width, bitmap.height);
      }
      source = frame.kind === 'still' ? 'rear-camera-still' : 'rear-camera';
      offset = REAR_CAMERA_OFFSET;
    }
    const { width, height } = bitmap;
    let lookup = this.parts.history.at(t_s);
    if (lookup.pose && bracket) {
      const start = this.parts.history.at(bracket[0]), end = this.parts.history.at(bracket[1]);
      lookup = start.pose && end.pose ? { pose: bracketedPose(lookup.pose, start.pose, end.pose) } : { pose: null, why: start.why ?? end.why! };
    }
    const captureTime_ms = performance.timeOrigin + t_s * 1000;
    const encoded = await this.parts.encoder.encode(bitmap, lookup.pose ? imagePoseOf(lookup.pose, intrinsics, captureTime_ms, offset) : null);
    await this.parts.queue.add({ sha256: encoded.sha256, filename: photoFilename(captureTime_ms), blob: encoded.jpeg });
    return { sha256: encoded.sha256, t_s, source, pose: lookup.pose, why: lookup.why ?? null, width, height, encode_ms: encoded.encode_ms };
  }
}
