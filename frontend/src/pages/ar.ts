/**
 * The inspector's AR page (`/ar`): sign in, "Connect RTK", "Start AR", and the BIM models nearby
 * appear on the real structure. It wires the parts together and holds no logic of its own:
 * receiver link (rtk/) -> registration engine (registration/) -> placement of the models loaded
 * by bim/ (xr/holograms) -> HUD (xr/hud), with the nearby range (xr/nearby), the preview for
 * devices without AR (xr/preview), and the element panel for taps. The shutter (capture/) takes
 * posed photos into the upload queue, which sends them to the platform when it can.
 */

import * as THREE from 'three';
import { PlatformClient, PlatformError } from '../api/platform.ts';
import { ModelLoader } from '../bim/index.ts';
import { createEstimator, type RegistrationEstimator } from '../registration/index.ts';
import { RtkConnection } from '../rtk/connection.ts';
import type { FixRecord } from '../session/types.ts';
import { applyText, say } from '../ui/text.ts';
import { detectCapabilities } from '../xr/capabilities.ts';
import { ArDiagnostics } from '../xr/diagnostics.ts';
import { ElementPanel } from '../xr/element-panel.ts';
import { Holograms, type Pick } from '../xr/holograms.ts';
import { Hud } from '../xr/hud.ts';
import { ModelMemory, NearbyModels, type NearbyChange } from '../xr/nearby.ts';
import { ModelPreview } from '../xr/preview.ts';
import { FIRST_FIX_MARK, ShownModels } from '../xr/shown-models.ts';
import { XrSession } from '../xr/xr-session.ts';
import { HeightCorrection } from '../xr/height-correction.ts';
import { SessionRecorder } from '../session/recorder.ts';
import { newMeta } from '../session/write.ts';
import { registerServiceWorker } from '../pwa/register.ts';
import { CaptureEncoder } from '../capture/encoder.ts';
import { PhotoCapture } from '../capture/photo-capture.ts';
import { PhotoStore } from '../capture/photo-store.ts';
import { PoseHistory } from '../capture/pose-history.ts';
import { RearCamera } from '../capture/rear-camera.ts';
import { UploadQueue, platformSender } from '../capture/upload-queue.ts';
import { PHOTO_UPLOAD_LOCK, requestPhotoSync } from '../capture/background-upload.ts';
import { onSignInForm } from '../ui/signin-form.ts';

const el = <T extends HTMLElement>(selector: string): T => {
  const found = document.querySelector<T>(selector);
  if (!found) throw new Error(`page is missing ${selector}`);
  return found;
};

applyText();
const message = el<HTMLParagraphElement>('#message');
const tell = (line: string) => { message.textContent = line; };

const platform = new PlatformClient();
const holograms = new Holograms();
const renderer = new THREE.WebGLRenderer({ canvas: el<HTMLCanvasElement>('#view'), antialias: false, alpha: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
const hud = new Hud(el('#hud-root'));
const diagnostics = new ArDiagnostics();
const panel = new ElementPanel(el('#overlay'), () => holograms.highlight(null));
const loader = new ModelLoader({ headers: () => platform.headers() });
const nearby = new NearbyModels({ query: (lat, lon, r) => platform.nearby(lat, lon, r), memory: new ModelMemory() });
let engine: RegistrationEstimator | null = null;
let xr: XrSession | null = null;
let lastFix: FixRecord | null = null;

const preview = new ModelPreview(renderer, holograms, (pick) => void showElement(pick));
let role: string | null = null;
const correction = new HeightCorrection(el('#correction-root'), {
  platform, holograms, registration: () => engine?.output() ?? null, role: () => role, onMoved: () => preview.requestRender(), toggle: el<HTMLButtonElement>('#correction-toggle'),
});
const shown = new ShownModels(loader, holograms, (state) => {
  hud.showModels(state);
  void correction.target(holograms.ids[0] ?? null);
}, () => {
  if (!xr?.active && previewOrigin) preview.show(previewOrigin.origin, previewOrigin.undulation_m);
});
// ---- photos: the shutter, the upload queue ---------------------------------------------------
const poses = new PoseHistory();
const encoder = new CaptureEncoder();
const camera = new RearCamera();
let uploads: UploadQueue | null = null;
let photoCapture: PhotoCapture | null = null;
const photosReady = (async () => {
  try {
    uploads = new UploadQueue({
      store: await PhotoStore.open(),
      send: platformSender('', () => platform.headers()),
      lock: PHOTO_UPLOAD_LOCK,
      onChange: (state) => {
        hud.showPhotos(state.blocked && !navigator.onLine ? { ...state, blocked: say.noNetwork } : state);
        // Photos that cannot go now: the service worker sends them when the network is back, even with the page closed.
        if (state.blocked && state.waiting > 0) void requestPhotoSync().catch(() => undefined);
      },
    });
    photoCapture = new PhotoCapture({ history: poses, encoder, queue: uploads, camera, xr: () => xr });
    await uploads.start();
  } catch (error) {
    tell(say.photoQueueUnavailable(error instanceof Error ? error.message : String(error)));
  }
})();

async function takePhoto(): Promise<void> {
  await photosReady;
  if (!photoCapture) return;
  try {
    const result = await photoCapture.capture();
    recorder?.append({ type: 'capture', t: result.t_s, id: result.sha256.slice(0, 16), sha256: result.sha256 });
    tell(say.photoTaken(result.pose ? say.modes[result.pose.mode] ?? result.pose.mode : null, result.pose?.sigma_pos_m ?? null));
  } catch (error) {
    tell(say.photoFailed(error instanceof Error ? error.message : String(error)));
  }
}
el('#shutter').addEventListener('click', () => void takePhoto());
// The volume keys, where the browser passes them to the page, are a shutter too (in AR only).
window.addEventListener('keydown', (event) => {
  if (!xr?.active || (event.key !== 'AudioVolumeUp' && event.key !== 'AudioVolumeDown')) return;
  event.preventDefault();
  void takePhoto();
});

let previewOrigin: { origin: { lat_deg: number; lon_deg: number; h_ellipsoid_m: number }; undulation_m: number } | null = null;

async function showElement(pick: Pick | null): Promise<void> {
  if (!pick) {
    panel.hide();
    return;
  }
  holograms.highlight(pick);
  const info = holograms.get(pick.modelId)?.model.elements.get(pick.globalId);
  panel.loading(info?.ifcClass ?? '', pick.globalId);
  try {
    panel.showDetails(await platform.element(pick.modelId, pick.globalId));
  } catch (error) {
    panel.failed(error instanceof Error ? error.message : String(error));
  }
}

/** Models around a point, into the scene (errors become a line for the person). */
async function refreshNearby(lat: number, lon: number, t: number): Promise<NearbyChange | null> {
  try {
    const change = await nearby.update(lat, lon, t);
    void shown.apply(change);
    if (change.inRange.length === 0) tell(say.nearbyNone(nearby.radius_m));
    return change;
  } catch (error) {
    const why = error instanceof PlatformError && error.status === 401 ? say.tokenRejected : error instanceof Error ? error.message : String(error);
    tell(why);
    return null;
  }
}

// ---- session recording: the whole AR session, in IndexedDB, uploaded on request ------------------
let recorder: SessionRecorder | null = null;
const sessionUpload = el<HTMLButtonElement>('#session-upload');
sessionUpload.disabled = true;
const recorderReady = SessionRecorder.open({ onFull: () => tell(say.recordingFull), onWriteFailed: (why) => tell(say.recordingWriteFailed(why)) }).then(async (r) => {
  recorder = r;
  // Recordings kept across a reload (or not uploaded before) can still be uploaded.
  sessionUpload.disabled = (await r.kept()).length === 0;
}, (error: unknown) => {
  tell(say.recordingUnavailable(error instanceof Error ? error.message : String(error)));
});
sessionUpload.addEventListener('click', async () => {
  await recorderReady;
  if (!recorder) return;
  sessionUpload.disabled = true;
  try {
    // Oldest first; each one the platform has is discarded, the running one is sent as a snapshot.
    for (const kept of await recorder.kept()) {
      const uploaded = await platform.uploadSession(await recorder.text(kept.id));
      tell(say.sessionUploaded(uploaded.duration_s, uploaded.id));
      if (kept.id !== recorder.current) await recorder.discard(kept.id);
    }
  } catch (error) {
    tell(say.sessionUploadFailed(error instanceof Error ? error.message : String(error)));
  }
  sessionUpload.disabled = (await recorder.kept()).length === 0;
});

const rtk = new RtkConnection({
  onRecord: (record) => recorder?.append(record),
  onFix(fix) {
    recorder?.append(fix);
    if (!lastFix) performance.mark(FIRST_FIX_MARK);
    lastFix = fix;
    engine?.feedFix(fix);
    if (platform.signedIn && nearby.due(fix.lat, fix.lon, fix.t)) void refreshNearby(fix.lat, fix.lon, fix.t);
  },
  onStatus: (status) => hud.showReceiver(status),
});

// ---- sign-in --------------------------------------------------------------------------------
const user = el('#user');
async function checkSignIn(): Promise<void> {
  if (!platform.signedIn) {
    user.textContent = '';
    tell(say.notSignedIn);
    return;
  }
  try {
    const me = await platform.me();
    user.textContent = say.signedInAs(me.name, me.role);
    role = me.role;
    void correction.refresh();
    tell('');
    nearby.invalidate();
    uploads?.kick();
  } catch (error) {
    if (error instanceof PlatformError && error.status === 401) {
      const why = platform.hasToken ? say.tokenRejected : say.sessionEnded;
      platform.setToken(null);
      user.textContent = '';
      tell(why);
    } else if (error instanceof PlatformError && error.offline) {
      tell(say.platformUnreachable);
    } else {
      tell(say.signInFailed(error instanceof Error ? error.message : String(error)));
    }
  }
}
onSignInForm(el<HTMLFormElement>('#signin'), (name, password) => platform.signIn(name, password), checkSignIn,
  (message) => tell(say.signInFailed(message)));
el('#signout').addEventListener('click', () => {
  void platform.signOut().catch(() => undefined).finally(() => void checkSignIn());
});

// ---- receiver, AR, preview ------------------------------------------------------------------
// The chooser needs the click's user activation: pair first, then say again what this device can do
// (Bluetooth may have been switched on since the page loaded).
el('#connect').addEventListener('click', () => void rtk.requestAndConnect().finally(() => void showCapabilities()));

el('#start').addEventListener('click', async () => {
  // A new XR session is a new reference space: the registration starts again in it.
  engine = createEstimator('campata');
  poses.clear();
  encoder.warmUp();
  camera.prepare();
  // Recordings and queued photos are worth keeping: ask the browser not to evict them under storage pressure.
  void navigator.storage?.persist?.();
  void recorder?.start(newMeta('device', {
    created: new Date().toISOString(),
    device: { userAgent: navigator.userAgent, viewport: { width: window.innerWidth, height: window.innerHeight } },
    receiver: { transport: rtk.status.transport, name: rtk.status.device, state: rtk.status.state },
  })).then((pruned) => { if (pruned.length > 0) tell(say.recordingsPruned(pruned.length)); });
  sessionUpload.disabled = false;
  const session = new XrSession(renderer, holograms.scene, el('#overlay'), {
    onFrame(record, _t, previousCost_ms) {
      diagnostics.recordCost(previousCost_ms);
      if (!engine) return;
      if (record) {
        recorder?.append(record);
        engine.feedXr(record);
      }
      const out = engine.output();
      poses.push(out);
      holograms.placeInXr(out.xrToEnu);
      hud.showEngine(out);
      diagnostics.record(out, record, holograms);
    },
    onReset(record) {
      recorder?.append(record);
      engine?.feedReset(record);
      diagnostics.recordReset(record);
    },
    onSelect(ray) {
      const raycaster = new THREE.Raycaster(ray.origin, ray.direction);
      void showElement(holograms.pick(raycaster));
    },
    onEnd() {
      void recorder?.stop();
      document.body.classList.remove('in-ar');
      xr = null;
      preview.resume();
      tell(say.arEnded);
    },
  });
  try {
    preview.suspend();
    document.body.classList.add('in-ar');
    await session.start();
    xr = session;
  } catch (error) {
    document.body.classList.remove('in-ar');
    preview.resume();
    tell(say.arFailed(error instanceof Error ? error.message : String(error)));
  }
});
el('#stop').addEventListener('click', () => void xr?.end());

async function previewAt(lat: number, lon: number, h_msl: number | null): Promise<void> {
  const change = await refreshNearby(lat, lon, performance.now() / 1000);
  // Heights: the preview's ENU origin is taken at MSL (N = 0), exact for the relative placement; a
  // point given without a height stands on the nearest model's ground.
  const h = h_msl ?? change?.inRange[0]?.model.georeference?.altitude_m ?? 0;
  previewOrigin = { origin: { lat_deg: lat, lon_deg: lon, h_ellipsoid_m: h }, undulation_m: 0 };
  preview.show(previewOrigin.origin, previewOrigin.undulation_m);
  if (change) tell(say.previewAt(lat, lon, change.inRange.length));
}
el('#preview-here').addEventListener('click', () => {
  if (!lastFix) return tell(say.previewNeedsPoint);
  void previewAt(lastFix.lat, lastFix.lon, lastFix.alt);
});
el<HTMLFormElement>('#point').addEventListener('submit', (event) => {
  event.preventDefault();
  const form = new FormData(event.currentTarget as HTMLFormElement);
  const lat = Number(String(form.get('lat')).replace(',', '.'));
  const lon = Number(String(form.get('lon')).replace(',', '.'));
  if (!Number.isFinite(lat) || !Number.isFinite(lon) || Math.abs(lat) > 90 || Math.abs(lon) > 180) return tell(say.invalidPoint);
  void previewAt(lat, lon, null);
});

el<HTMLInputElement>('#range').addEventListener('change', (event) => {
  const value = Number((event.currentTarget as HTMLInputElement).value);
  if (Number.isFinite(value) && value > 0) {
    nearby.radius_m = value;
    nearby.invalidate();
  }
});
el<HTMLInputElement>('#hidden-opacity').addEventListener('input', (event) => {
  holograms.setHiddenOpacity(Number((event.currentTarget as HTMLInputElement).value));
  preview.requestRender();
});

// ---- start ----------------------------------------------------------------------------------
async function showCapabilities(): Promise<void> {
  const caps = await detectCapabilities();
  const list = el('#capabilities');
  list.replaceChildren(...caps.list.map((c) => {
    const li = document.createElement('li');
    li.textContent = c.message;
    li.dataset.ok = String(c.ok);
    li.dataset.capability = c.name;
    return li;
  }));
  el<HTMLButtonElement>('#start').disabled = !caps.ar;
  el<HTMLButtonElement>('#connect').disabled = !caps.bluetooth;
  el<HTMLButtonElement>('#preview-here').disabled = !caps.preview;
}

async function start(): Promise<void> {
  // Start the IFC worker and web-ifc now, not when the first model comes into range.
  loader.warmUp();
  await showCapabilities();
  await checkSignIn();
}

diagnostics.expose({
  holograms, preview, get engine() { return engine; }, rtk, parserMemory: () => loader.parserMemory(),
  get capture() { return photoCapture; }, get uploads() { return uploads; }, encoder, photosReady, correction, get recorder() { return recorder; },
});
void start();
registerServiceWorker();
