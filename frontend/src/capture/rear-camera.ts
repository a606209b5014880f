/**
 * The phone's rear camera through getUserMedia, for browsers without WebXR raw camera access:
 * opened once (the permission prompt comes with the first shutter press). Where ImageCapture's
 * takePhoto() gives stills with more pixels than the video frames, a photo is such a
 * full-resolution still; otherwise (no ImageCapture, no larger stills, or takePhoto failing) it
 * is the next video frame: read and converted off the main thread where the browser has
 * MediaStreamTrackProcessor (frame-worker.ts), else from ImageCapture.grabFrame() or a playing
 * <video> element (both convert the frame on the main thread).
 *
 * Times are on the page clock (`performance.now()`), the clock of the XR frames and the
 * registration (a replay sets it): a camera's own capture time is not on it in every browser. A
 * video frame is stamped when the camera hands it over (at most one frame period, 33 ms at 30 fps,
 * after it was exposed). takePhoto() tells no exposure time at all: a still is stamped at the
 * middle of the call and its `bracket_s` says when it may have been exposed.
 */

import type { FrameRequest, FrameResponse } from './frame-protocol.ts';

export interface CameraFrame {
  bitmap: ImageBitmap;
  t_s: number;
  kind: 'still' | 'video-frame';
  /** A still: the exposure lies in [start, end] (page clock, s). A video frame: null. */
  bracket_s: readonly [number, number] | null;
  /** The video frames' size (px), which the AR view shows. */
  video: { width: number; height: number };
}

interface ImageCaptureLike {
  grabFrame(): Promise<ImageBitmap>;
  takePhoto?(settings?: { imageWidth?: number; imageHeight?: number }): Promise<Blob>;
  getPhotoCapabilities?(): Promise<{ imageWidth?: { max?: number }; imageHeight?: { max?: number } }>;
}
type ImageCaptureCtor = new (track: MediaStreamTrack) => ImageCaptureLike;
type TrackProcessorCtor = new (init: { track: MediaStreamTrack }) => { readable: ReadableStream<VideoFrame> };

/** When to take stills: only when they are larger than the video frames, always (where the browser can), or never. */
export type StillPolicy = 'when-larger' | 'always' | 'never';

export class RearCamera {
  private stream: MediaStream | null = null;
  private opening: Promise<MediaStream> | null = null;
  private grabber: ImageCaptureLike | null = null;
  private video: HTMLVideoElement | null = null;
  private videoSize = { width: 0, height: 0 };
  private frames: Worker | null = null;
  /** The frame worker reads the camera's frames. */
  private streaming = false;
  private nextId = 1;
  private readonly waiting = new Map<number, { arrived_s: number | null; resolve: (f: { bitmap: ImageBitmap; t_s: number }) => void; reject: (e: Error) => void }>();
  /** The still size to ask takePhoto() for (undefined: its default), or null: no stills. */
  private still: { imageWidth: number; imageHeight: number } | undefined | null = null;
  /** Why stills are not taken (no ImageCapture.takePhoto, not larger, or it failed), for diagnostics. */
  stillsOff: string | null = null;

  constructor(private readonly stills: StillPolicy = 'when-larger') {}

  /** Whether this browser can open a camera at all. */
  static get available(): boolean {
    return typeof navigator !== 'undefined' && !!navigator.mediaDevices?.getUserMedia;
  }

  private open(): Promise<MediaStream> {
    this.opening ??= (async () => {
      if (!RearCamera.available) throw new Error('this browser gives no camera access (getUserMedia)');
      const stream = await navigator.mediaDevices.getUserMedia({
        audio: false,
        video: { facingMode: { ideal: 'environment' }, width: { ideal: 4032 }, height: { ideal: 3024 } },
      });
      const track = stream.getVideoTracks()[0];
      if (!track) throw new Error('the camera gave no video track');
      const settings = track.getSettings();
      this.videoSize = { width: settings.width ?? 0, height: settings.height ?? 0 };
      this.startFrameWorker(track);
      const Ctor = (globalThis as unknown as { ImageCapture?: ImageCaptureCtor }).ImageCapture;
      if (Ctor) {
        this.grabber = new Ctor(track);
        await this.chooseStills(this.grabber);
      } else {
        this.stillsOff = 'no ImageCapture in this browser';
        const video = document.createElement('video');
        video.muted = true;
        video.playsInline = true;
        video.srcObject = stream;
        await video.play();
        this.video = video;
      }
      this.stream = stream;
      return stream;
    })();
    this.opening.catch(() => { this.opening = null; });
    return this.opening;
  }

  /** Opens the camera ahead of the first photo (call from a user gesture where the browser wants one). */
  async warmUp(): Promise<void> {
    await this.open();
  }

  /**
   * Starts the frame worker before the camera opens (call at the start of AR, with the network
   * still there): its script is loaded, and kept by the service worker, before a photo needs it.
   */
  prepare(): void {
    this.frameWorker();
  }

  private frameWorker(): Worker | null {
    const Processor = (globalThis as unknown as { MediaStreamTrackProcessor?: TrackProcessorCtor }).MediaStreamTrackProcessor;
    if (!Processor || typeof Worker === 'undefined') return null;
    if (this.frames) return this.frames;
    const worker = new Worker(new URL('./frame-worker.ts', import.meta.url), { type: 'module', name: 'campata-camera' });
    worker.onmessage = (event: MessageEvent<FrameResponse>) => {
      const r = event.data;
      const waiter = this.waiting.get(r.id);
      if (!waiter) return;
      // The frame's time: when it reached the page, on the page's clock.
      if (r.type === 'arrived') return void (waiter.arrived_s = performance.now() / 1000);
      this.waiting.delete(r.id);
      if (r.type === 'frame') waiter.resolve({ bitmap: r.bitmap, t_s: waiter.arrived_s ?? performance.now() / 1000 });
      else waiter.reject(new Error(r.error));
    };
    // A worker that cannot start (its script not loaded, offline) leaves the frames to the main thread.
    worker.onerror = (event) => this.stopFrameWorker(`the camera frame worker failed: ${event.message || 'worker error'}`);
    this.frames = worker;
    return worker;
  }

  /** Video frames through the frame worker, where the browser can hand it the track's frames. */
  private startFrameWorker(track: MediaStreamTrack): void {
    const Processor = (globalThis as unknown as { MediaStreamTrackProcessor?: TrackProcessorCtor }).MediaStreamTrackProcessor;
    const worker = this.frameWorker();
    if (!Processor || !worker) return;
    try {
      const { readable } = new Processor({ track });
      worker.postMessage({ type: 'frames', readable } satisfies FrameRequest, [readable as unknown as Transferable]);
      this.streaming = true;
    } catch {
      this.stopFrameWorker('the camera frames cannot be handed to a worker'); // frames on the main thread
    }
  }

  private stopFrameWorker(why: string): void {
    this.frames?.terminate();
    this.frames = null;
    this.streaming = false;
    for (const w of this.waiting.values()) w.reject(new Error(why));
    this.waiting.clear();
  }

  private nextFrame(worker: Worker): Promise<{ bitmap: ImageBitmap; t_s: number }> {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.waiting.set(id, { arrived_s: null, resolve, reject });
      worker.postMessage({ type: 'next', id } satisfies FrameRequest);
    });
  }

  private async chooseStills(grabber: ImageCaptureLike): Promise<void> {
    if (this.stills === 'never') return void (this.stillsOff = 'stills not wanted');
    if (!grabber.takePhoto) return void (this.stillsOff = 'no ImageCapture.takePhoto in this browser');
    let max = { width: 0, height: 0 };
    try {
      const caps = await grabber.getPhotoCapabilities?.();
      max = { width: caps?.imageWidth?.max ?? 0, height: caps?.imageHeight?.max ?? 0 };
    } catch {
      // no capabilities: the stills' size is unknown
    }
    const larger = max.width * max.height > this.videoSize.width * this.videoSize.height;
    if (larger) this.still = { imageWidth: max.width, imageHeight: max.height };
    else if (this.stills === 'always') this.still = undefined;
    else this.stillsOff = `stills (${max.width}x${max.height}) are not larger than the video frames (${this.videoSize.width}x${this.videoSize.height})`;
  }

  /** The photo: a full-resolution still where the camera gives one, else its next video frame. Rejects with a readable message (permission refused, no camera). */
  async grab(): Promise<CameraFrame> {
    await this.open();
    const video = { ...this.videoSize };
    if (this.grabber?.takePhoto && this.still !== null) {
      const start = performance.now() / 1000;
      try {
        const blob = await this.grabber.takePhoto(this.still);
        const end = performance.now() / 1000;
        // Upright as shown: createImageBitmap applies the still's Exif Orientation.
        const bitmap = await createImageBitmap(blob);
        return { bitmap, t_s: (start + end) / 2, kind: 'still', bracket_s: [start, end], video };
      } catch (error) {
        // The camera refused stills (busy, not supported in this mode): video frames from now on.
        this.still = null;
        this.stillsOff = `takePhoto failed: ${error instanceof Error ? error.message : String(error)}`;
      }
    }
    if (this.frames && this.streaming) {
      try {
        const { bitmap, t_s } = await this.nextFrame(this.frames);
        return { bitmap, t_s, kind: 'video-frame', bracket_s: null, video };
      } catch {
        // The worker failed (stopped): this frame and the next from the main thread.
      }
    }
    const bitmap = this.grabber ? await this.grabber.grabFrame() : await createImageBitmap(this.video!);
    return { bitmap, t_s: performance.now() / 1000, kind: 'video-frame', bracket_s: null, video };
  }

  /** Where video frames are converted: 'worker' (off the main thread) or 'main-thread'. */
  get frameSource(): 'worker' | 'main-thread' {
    return this.frames && this.streaming ? 'worker' : 'main-thread';
  }

  dispose(): void {
    this.stopFrameWorker('the camera was closed');
    for (const track of this.stream?.getTracks() ?? []) track.stop();
    this.stream = null;
    this.opening = null;
    this.grabber = null;
    this.still = null;
    this.video?.remove();
    this.video = null;
  }
}
