/**
 * Photos uploaded by the service worker when the browser says the network is back (Background
 * Sync, where the browser has it), with the AR page closed. The page asks for it (`requestPhotoSync`)
 * whenever a photo waits; the worker's `sync` event runs `uploadWaitingPhotos`: the same store and
 * queue as the page (photo-store.ts, upload-queue.ts), one pass, under the same Web Lock, so a
 * photo is never sent by both at once (and were it sent twice, the platform keeps it once: it
 * names photos by their hash).
 *
 * Credentials: a service worker cannot read localStorage (an API token) or document.cookie. A person
 * signed in with name and password has the platform's HttpOnly session cookie, which the worker's
 * same-origin fetch sends by itself; the session's CSRF token is read from its cookie through the
 * Cookie Store API, which service workers have where Background Sync exists (Chromium). With an API
 * token only, the worker is refused (401) and leaves the photos to the page.
 */

import { CSRF_COOKIE, CSRF_HEADER } from '../api/platform.ts';
import { PhotoStore } from './photo-store.ts';
import { UploadQueue, platformSender, type SendPhoto } from './upload-queue.ts';

export const PHOTO_SYNC_TAG = 'campata-photos';
export const PHOTO_UPLOAD_LOCK = 'campata-photo-upload';

interface CookieStoreLike { get(name: string): Promise<{ value: string } | null> }
interface SyncRegistration { sync?: { register(tag: string): Promise<void> } }

/** Asks the browser to run the service worker's photo upload once it is online (no-op where Background Sync is missing). */
export async function requestPhotoSync(): Promise<boolean> {
  if (typeof navigator === 'undefined' || !('serviceWorker' in navigator) || !navigator.serviceWorker.controller) return false;
  const registration = (await navigator.serviceWorker.ready) as unknown as SyncRegistration;
  if (!registration.sync) return false;
  await registration.sync.register(PHOTO_SYNC_TAG);
  return true;
}

/**
 * One pass over the waiting photos, from the service worker. Resolves when none waits or the
 * platform refused the credentials; rejects while the network or the platform fails, so the browser
 * tries the sync again later.
 */
export async function uploadWaitingPhotos(): Promise<void> {
  const cookies = (globalThis as unknown as { cookieStore?: CookieStoreLike }).cookieStore;
  const csrf = cookies ? (await cookies.get(CSRF_COOKIE))?.value ?? null : null;
  const headers: Record<string, string> = csrf ? { [CSRF_HEADER]: decodeURIComponent(csrf) } : {};
  const post = platformSender('', () => headers);
  let lastStatus: number | null = null;
  const send: SendPhoto = async (photo) => {
    lastStatus = null;
    const answer = await post(photo);
    lastStatus = answer.status;
    return answer;
  };
  const store = await PhotoStore.open();
  const queue = new UploadQueue({ store, send, lock: PHOTO_UPLOAD_LOCK });
  try {
    await queue.start();
    await queue.idle();
    const { blocked, waiting } = queue.current;
    // Not signed in with a session: nothing the browser's retries would change.
    if (blocked && waiting > 0 && lastStatus !== 401) throw new Error(`photos still waiting: ${blocked}`);
  } finally {
    queue.dispose();
    store.close();
  }
}
