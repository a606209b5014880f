/**
 * Uploads the waiting photos (photo-store.ts) to the platform, one at a time in capture order.
 *
 * - Idempotent: the platform names a photo by the SHA-256 of its bytes and answers 200 with the
 *   stored record when it has them already, so a photo whose answer was lost (network gone after
 *   the request reached the platform) is simply sent again and then removed. A photo is removed from
 *   the store only after a 200/201 whose id is its own hash.
 * - Waiting: with no network, or a platform that answers 5xx/408/429 or does not answer, the queue
 *   stops at that photo (order is kept) and tries again after a backoff (`backoffDelay_ms`), and at
 *   once on the window's `online` event or `kick()`.
 * - Refused for good (4xx other than 401/408/429: not a JPEG, too large, corrupt): the photo stays
 *   in the store marked `rejected`, with the platform's reason, and the queue goes on with the next;
 *   nothing is deleted that the platform did not take. 401: the queue waits until `kick()` (a new
 *   sign-in).
 *
 * The caller is told the counts after every change (`onChange`), for the HUD.
 */

import { errorDetail } from '../api/platform.ts';
import type { PhotoStore, QueuedPhoto, NewPhoto } from './photo-store.ts';

export interface QueueState {
  /** Photos not yet acknowledged by the platform (rejected ones not counted). */
  waiting: number;
  /** Photos the platform refused, kept on the device. */
  rejected: number;
  /** Acknowledged by the platform since the page opened. */
  uploaded: number;
  /** Why the queue is waiting (no network, the platform's message), or null while it is not. */
  blocked: string | null;
  /** Upload requests sent since the page opened (a retry counts again). */
  requests: number;
}

export interface UploadAnswer { status: number; id: string | null; detail: string }

/** Sends one photo; resolves with the platform's answer, rejects when no answer came (network). */
export type SendPhoto = (photo: QueuedPhoto) => Promise<UploadAnswer>;

/** Backoff after the n-th consecutive failure (n >= 1): 1 s, 2 s, 4 s ... capped at 60 s, with +-20 % jitter from `random`. */
export function backoffDelay_ms(n: number, random: () => number = Math.random): number {
  const base = Math.min(60_000, 1000 * 2 ** Math.max(0, n - 1));
  return Math.round(base * (0.8 + 0.4 * random()));
}

/** Whether an answer means "try this photo again later" (as opposed to accepted or refused for good). */
export function isRetryable(status: number): boolean {
  return status === 401 || status === 408 || status === 429 || status >= 500;
}

export interface UploadQueueOptions {
  store: PhotoStore;
  send: SendPhoto;
  onChange?: (state: QueueState) => void;
  /** Unix ms (for the queued_at stamp). */
  now?: () => number;
  random?: () => number;
  /**
   * A Web Lock held while uploading: the page's queue and the service worker's background upload
   * (background-upload.ts) take the same one, so a photo is not sent by both at once.
   */
  lock?: string;
}

export class UploadQueue {
  private state: QueueState = { waiting: 0, rejected: 0, uploaded: 0, blocked: null, requests: 0 };
  private running: Promise<void> | null = null;
  private again = false;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private failures = 0;
  private readonly abort = new AbortController();

  constructor(private readonly options: UploadQueueOptions) {
    if (typeof window !== 'undefined') window.addEventListener('online', () => this.kick(), { signal: this.abort.signal });
  }

  get current(): QueueState {
    return { ...this.state };
  }

  /** Counts what waits from the store (after a reload) and starts uploading. */
  async start(): Promise<void> {
    await this.refreshCounts();
    this.kick();
  }

  /** Queues a photo (on disk before this resolves) and starts uploading. */
  async add(photo: NewPhoto): Promise<QueuedPhoto> {
    const entry = await this.options.store.add(photo, (this.options.now ?? Date.now)());
    await this.refreshCounts();
    this.kick();
    return entry;
  }

  /** Try now (network back, signed in again): cancels a pending backoff and starts it again from 1 s. */
  kick(): void {
    this.failures = 0;
    this.run();
  }

  private run(): void {
    if (this.timer !== null) {
      clearTimeout(this.timer);
      this.timer = null;
    }
    if (this.running) {
      this.again = true;
      return;
    }
    const locks = typeof navigator === 'undefined' ? undefined : navigator.locks;
    const lock = this.options.lock;
    const drain: Promise<void> = lock && locks ? locks.request(lock, () => this.drain()).then(() => undefined) : this.drain();
    this.running = drain.finally(() => {
      this.running = null;
      if (this.again) {
        this.again = false;
        this.run();
      }
    });
  }

  /** Resolves when the current upload run has finished (tests, benchmarks). */
  async idle(): Promise<void> {
    while (this.running) await this.running;
  }

  private async refreshCounts(): Promise<void> {
    const all = await this.options.store.list();
    this.state.waiting = all.filter((p) => !p.rejected).length;
    this.state.rejected = all.length - this.state.waiting;
    this.emit();
  }

  private emit(): void {
    this.options.onChange?.({ ...this.state });
  }

  private async drain(): Promise<void> {
    for (;;) {
      const next = (await this.options.store.list()).find((p) => !p.rejected);
      if (!next) {
        this.state.blocked = null;
        await this.refreshCounts();
        return;
      }
      let answer: UploadAnswer | null = null;
      let why: string;
      this.state.requests++;
      try {
        answer = await this.options.send(next);
        why = answer.detail;
      } catch (error) {
        why = `no answer from the platform (${error instanceof Error ? error.message : String(error)})`;
      }
      if (answer && (answer.status === 200 || answer.status === 201) && answer.id === next.sha256) {
        await this.options.store.remove(next.seq);
        this.state.uploaded++;
        this.state.blocked = null;
        this.failures = 0;
        await this.refreshCounts();
        continue;
      }
      if (answer && !isRetryable(answer.status) && !(answer.status === 200 || answer.status === 201)) {
        await this.options.store.update({ ...next, attempts: next.attempts + 1, last_error: why, rejected: why });
        await this.refreshCounts();
        continue;
      }
      if (answer && (answer.status === 200 || answer.status === 201)) why = `the platform stored it under another id (${answer.id ?? 'none'})`;
      await this.options.store.update({ ...next, attempts: next.attempts + 1, last_error: why });
      this.state.blocked = why;
      this.emit();
      if (answer?.status === 401) return; // until a new sign-in kicks
      this.failures++;
      const delay = backoffDelay_ms(this.failures, this.options.random);
      // A retry by the timer keeps growing the backoff; only kick() (online, sign-in) resets it.
      this.timer = setTimeout(() => this.run(), delay);
      return;
    }
  }

  dispose(): void {
    if (this.timer !== null) clearTimeout(this.timer);
    this.abort.abort();
  }
}

/** The platform's photo upload (POST /api/images) as a `SendPhoto`. */
export function platformSender(base: string, headers: () => Record<string, string>): SendPhoto {
  return async (photo) => {
    const form = new FormData();
    form.append('file', photo.blob, photo.filename);
    const response = await fetch(`${base}/api/images`, { method: 'POST', body: form, headers: { Accept: 'application/json', ...headers() } });
    let body: unknown = null;
    try {
      body = await response.json();
    } catch {
      body = null;
    }
    const id = body && typeof body === 'object' && 'id' in body && typeof body.id === 'string' ? body.id : null;
    return { status: response.status, id, detail: response.ok ? '' : errorDetail(body, `${response.status} ${response.statusText}`) };
  };
}
