/**
 * The service worker (`/sw.js`, scope `/`): lets the installed AR page open with no network.
 * Pages are network-first (a fresh deployment wins, the cached copy serves offline); hashed build
 * files and icons are cache-first (their names change when their content does). The API is never
 * cached here: the models' geometry lives in the loader's IndexedDB cache, their records with the
 * page (xr/nearby.ts), so what the inspector saw last is what opens offline. Photos that wait are
 * uploaded from here on Background Sync (capture/background-upload.ts). A module worker: it imports
 * the page's photo store and upload queue.
 */

import { PHOTO_SYNC_TAG, uploadWaitingPhotos } from '../capture/background-upload.ts';

const sw = self as unknown as ServiceWorkerGlobalScope;

const CACHE = 'campata-shell-v1';
const PAGES = ['/ar', '/', '/receiver'];

const isStatic = (url: URL) => url.pathname.startsWith('/assets/') || url.pathname.startsWith('/icons/') || url.pathname === '/manifest.webmanifest';

sw.addEventListener('install', (event) => {
  event.waitUntil((async () => {
    const cache = await caches.open(CACHE);
    // Best effort: a page that is not served (yet) must not block the install.
    await Promise.all(PAGES.map((page) => cache.add(page).catch(() => undefined)));
    await sw.skipWaiting();
  })());
});

/** Background Sync (capture/background-upload.ts): the photos that wait, uploaded once the browser is online again, the page closed or not. */
sw.addEventListener('sync' as 'message', (event) => {
  const sync = event as unknown as ExtendableEvent & { tag: string };
  if (sync.tag === PHOTO_SYNC_TAG) sync.waitUntil(uploadWaitingPhotos());
});

sw.addEventListener('activate', (event) => {
  event.waitUntil((async () => {
    for (const key of await caches.keys()) if (key !== CACHE) await caches.delete(key);
    await sw.clients.claim();
  })());
});

/** The page lists what it loaded before this worker controlled it; keep those for offline too. */
sw.addEventListener('message', (event) => {
  const data = event.data as { type?: string; urls?: unknown };
  if (data?.type !== 'cache-urls' || !Array.isArray(data.urls)) return;
  event.waitUntil((async () => {
    const cache = await caches.open(CACHE);
    for (const raw of data.urls as unknown[]) {
      if (typeof raw !== 'string') continue;
      const url = new URL(raw, sw.location.origin);
      if (url.origin !== sw.location.origin || !(isStatic(url) || PAGES.includes(url.pathname))) continue;
      if (!(await cache.match(url.href))) await cache.add(url.href).catch(() => undefined);
    }
  })());
});

async function networkFirst(request: Request): Promise<Response> {
  const cache = await caches.open(CACHE);
  try {
    const response = await fetch(request);
    if (response.ok) await cache.put(request, response.clone());
    return response;
  } catch (error) {
    const cached = await cache.match(request, { ignoreSearch: true });
    if (cached) return cached;
    throw error;
  }
}

async function cacheFirst(request: Request): Promise<Response> {
  const cache = await caches.open(CACHE);
  const cached = await cache.match(request);
  if (cached) return cached;
  const response = await fetch(request);
  if (response.ok) await cache.put(request, response.clone());
  return response;
}

sw.addEventListener('fetch', (event) => {
  const request = event.request;
  if (request.method !== 'GET') return;
  const url = new URL(request.url);
  if (url.origin !== sw.location.origin) return;
  if (request.mode === 'navigate' && PAGES.includes(url.pathname)) event.respondWith(networkFirst(request));
  else if (isStatic(url)) event.respondWith(cacheFirst(request));
});
