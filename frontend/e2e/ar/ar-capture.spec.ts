/**
 * Photos from the AR page, end to end: a simulated viaduct session replayed through the real page
 * (replay/replay-page.ts) with shutter presses at scripted times (`capture` records), Chromium's
 * fake camera behind getUserMedia, the real platform (`campata demo` + `campata serve`) storing the
 * photos. Each photo's stored pose is the engine's at that frame, within its own stated uncertainty
 * of the simulator's truth, linked to the pier in view and to nothing behind the camera; under the
 * deck it says VIO-only with the larger sigma. Offline: photos wait in IndexedDB across a reload
 * and reach the platform exactly once when the network returns, even when an answer is lost.
 */

import { expect, test, type Browser, type Page } from '@playwright/test';
import { EnuFrame } from '../../src/geo/index.ts';
import { hprFromQuaternion } from '../../src/imagepose/index.ts';
import type { CaptureRecord, SessionRecord, TruthRecord, XrRecord } from '../../src/session/types.ts';
import { invertRigid, modelToEnu, transformPoint, type ModelGeoreference } from '../../src/xr/placement.ts';
import { CHROMIUM_ARGS } from '../replay/chromium.ts';
import { PageReplay, type ReplayedCapture, type ReplayFrame } from '../replay/replay-page.ts';
import { projectToWindow, trueXrToEnu } from '../replay/truth.ts';
import { startPlatform, type RunningPlatform } from '../support/platform.ts';
import { readDemoPreview } from './demo-preview.ts';
import { atPhoneRate, engineReference, simulate, type Session } from './sessions.ts';
import { parseSession } from '../../src/session/read.ts';
import { REAR_CAMERA_OFFSET } from '../../src/capture/photo-pose.ts';
import { replaySession, type ReplayLine } from '../../src/replay/replay.ts';

// Chromium's fake camera (a generated test pattern) answers getUserMedia, with no permission prompt.
test.use({
  launchOptions: {
    executablePath: process.env.CAMPATA_CHROMIUM ?? '/usr/bin/chromium',
    args: [...CHROMIUM_ARGS, '--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream'],
  },
});

const VIEWPORT = { width: 412, height: 915 };
const FOVY_RAD = (60 * Math.PI) / 180; // the emulated device's (replay/runtime.ts)

let platform: RunningPlatform;
let model: ModelBoxes;
test.beforeAll(async ({ browser }) => {
  platform = await startPlatform();
  model = await readModel(browser);
});
test.afterAll(async () => {
  await platform?.stop();
});

interface ModelBoxes { georeference: ModelGeoreference; elements: { globalId: string; ifcClass: string; min: number[]; max: number[] }[] }

/** The demo viaduct's georeference and element boxes (model frame) as the page loads it, from a preview at its site. */
function readModel(browser: Browser): Promise<ModelBoxes> {
  return readDemoPreview(browser, platform, () => {
    const h = (window as unknown as { campataAr: { holograms: import('../../src/xr/holograms.ts').Holograms } }).campataAr.holograms;
    const placed = h.get(h.ids[0]!)!;
    return {
      georeference: placed.georeference,
      elements: [...placed.model.elements.values()].map((e) => ({ globalId: e.globalId, ifcClass: e.ifcClass, min: [...e.box_model_m.min], max: [...e.box_model_m.max] })),
    };
  });
}

/** The session's ENU origin at its site (the truth's frame for placing the model). */
function siteOrigin(session: Session) {
  const undulation = session.meta.geoid_undulation_m ?? 0;
  const site = session.meta.site as { lat: number; lon: number; ground_alt: number };
  return { origin: { lat: site.lat, lon: site.lon, alt_ellipsoid: site.ground_alt + undulation }, undulation };
}

/** The frame in [from, to] s whose truly seen pier stem (6-40 m away) projects nearest the screen's centre. */
function pierInView(session: Session, model: ModelBoxes, from: number, to: number): { t: number; globalId: string; depth: number } | null {
  const { origin, undulation } = siteOrigin(session);
  const toEnu = modelToEnu(model.georeference, [0, 0, 0], { lat_deg: origin.lat, lon_deg: origin.lon, h_ellipsoid_m: origin.alt_ellipsoid }, undulation);
  const xr = session.records.filter((x): x is XrRecord => x.type === 'xr');
  const truth = session.records.filter((x): x is TruthRecord => x.type === 'truth');
  let best: { t: number; globalId: string; depth: number; off: number } | null = null;
  for (let i = 0; i < xr.length; i += 5) {
    if (xr[i]!.t < from || xr[i]!.t > to) continue;
    const trueT = trueXrToEnu(xr[i]!, truth[i]!, origin, undulation);
    for (const c of model.elements) {
      if (c.ifcClass !== 'IfcColumn') continue;
      const mid = [0, 1, 2].map((k) => (c.min[k]! + c.max[k]!) / 2);
      const p = projectToWindow(xr[i]!, transformPoint(invertRigid(trueT), transformPoint(toEnu, mid)), FOVY_RAD, VIEWPORT.width, VIEWPORT.height);
      if (!p || p.depth < 6 || p.depth > 40) continue;
      const off = Math.hypot(p.x - VIEWPORT.width / 2, p.y - VIEWPORT.height / 2);
      if (off < 120 && (!best || off < best.off)) best = { t: xr[i]!.t, globalId: c.globalId, depth: p.depth, off };
    }
  }
  return best;
}

/** The session with shutter presses at these times (each just after the XR frame of its time). */
function withCaptures(records: readonly SessionRecord[], times: number[]): SessionRecord[] {
  const captures: CaptureRecord[] = times.map((t, i) => ({ type: 'capture', t, id: `capture-${i + 1}` }));
  const out: SessionRecord[] = [];
  let k = 0;
  for (const r of records) {
    while (k < captures.length && r.type !== 'meta' && r.t > captures[k]!.t) out.push(captures[k++]!);
    out.push(r);
  }
  out.push(...captures.slice(k));
  return out;
}

interface StoredImage {
  id: string; scene_id: string | null; status: string;
  pose: { latitude_deg: number; longitude_deg: number; altitude_m: number; registration_mode: string; position_uncertainty_m: number; heading_uncertainty_deg: number; q_cameraToEnu: { x: number; y: number; z: number; w: number }; camera_offset: unknown } | null;
  depicts: { global_id: string; ifc_class: string | null }[] | null;
}

async function stored(id: string): Promise<StoredImage | null> {
  const response = await fetch(`${platform.url}/api/images/${id}`, { headers: { Authorization: `Bearer ${platform.token}` } });
  if (response.status === 404) return null;
  expect(response.status).toBe(200);
  return (await response.json()) as StoredImage;
}

const wrap180 = (d: number) => ((((d + 180) % 360) + 360) % 360) - 180;

interface PhotoCheck { id: string; t: number; mode: string; sigma_m: number; horizontal_m: number; sigma_heading_deg: number; heading_deg: number; linked: string[] }

/**
 * Checks each replayed capture's photo on the platform: its stored pose is the engine's at that
 * frame (page and Node alike), within its own stated uncertainty of the truth, and every element
 * it is linked to lies at least partly in front of the true camera.
 */
async function checkPhotos(session: Session, frames: ReplayFrame[], captures: ReplayedCapture[]): Promise<PhotoCheck[]> {
  const xr = session.records.filter((x): x is XrRecord => x.type === 'xr');
  const truth = session.records.filter((x): x is TruthRecord => x.type === 'truth');
  const reference = engineReference(session.records, frames.map((f) => f.xr), frames.map((f) => f.reset));
  const { origin, undulation } = siteOrigin(session);
  const toEnu = modelToEnu(model.georeference, [0, 0, 0], { lat_deg: origin.lat, lon_deg: origin.lon, h_ellipsoid_m: origin.alt_ellipsoid }, undulation);
  const out: PhotoCheck[] = [];
  for (const c of captures) {
    expect(c.error, `capture ${c.id}`).toBeNull();
    let i = frames.length - 1;
    while (i > 0 && frames[i]!.t > c.t + 1e-9) i--;
    const photo = await stored(c.result!.sha256);
    expect(photo, `photo ${c.id} is not on the platform`).not.toBeNull();
    expect(photo!.status).toBe('registered');
    const pose = photo!.pose!;
    // The platform read back what the page's engine said at that frame: its mode (the same engine's
    // in Node too), its sigmas, and its viewer position (from the frame's XR->ENU transform).
    const f = frames[i]!;
    expect(pose.registration_mode).toBe(f.mode);
    expect(pose.registration_mode).toBe(reference[i]!.mode);
    expect(pose.position_uncertainty_m).toBe(f.sigma_pos_m);
    expect(pose.heading_uncertainty_deg).toBe(f.sigma_heading_deg);
    // A getUserMedia video frame: the camera is assumed to be the viewer, and the photo says so.
    expect(pose.camera_offset).toEqual({ t_cameraInViewer_m: [0, 0, 0], q_cameraToViewer: { x: 0, y: 0, z: 0, w: 1 }, source: 'assumed', uncertainty_m: REAR_CAMERA_OFFSET.uncertaintyM });
    const pageOrigin = new EnuFrame(f.origin!.lat, f.origin!.lon, f.origin!.alt_ellipsoid);
    const viewer = transformPoint(f.matrix_xrToEnu!, [f.xr!.position.x, f.xr!.position.y, f.xr!.position.z]);
    const stated = pageOrigin.fromGeodetic(pose.latitude_deg, pose.longitude_deg, pose.altitude_m + (f.origin!.alt_ellipsoid - f.origin!.alt));
    expect(Math.hypot(stated[0]! - viewer[0]!, stated[1]! - viewer[1]!, stated[2]! - viewer[2]!), `${c.id}: the photo's position is not the page's`).toBeLessThan(0.001);
    const atTruth = new EnuFrame(truth[i]!.lat, truth[i]!.lon, truth[i]!.alt);
    const photoAt = atTruth.fromGeodetic(pose.latitude_deg, pose.longitude_deg, pose.altitude_m);
    const check: PhotoCheck = {
      id: c.id, t: c.t, mode: pose.registration_mode, sigma_m: pose.position_uncertainty_m, horizontal_m: Math.hypot(photoAt[0]!, photoAt[1]!),
      sigma_heading_deg: pose.heading_uncertainty_deg,
      heading_deg: Math.abs(wrap180(hprFromQuaternion(pose.q_cameraToEnu).heading_deg - hprFromQuaternion(truth[i]!.q_viewer_to_enu).heading_deg)),
      linked: photo!.depicts!.map((d) => d.global_id),
    };
    out.push(check);
    // Within its own stated uncertainty of the truth: 3 sigma (1-sigma radial position, 1-sigma heading).
    expect(check.horizontal_m, `${c.id} position`).toBeLessThan(3 * check.sigma_m);
    expect(check.heading_deg, `${c.id} heading`).toBeLessThan(3 * check.sigma_heading_deg);
    const trueT = trueXrToEnu(xr[i]!, truth[i]!, origin, undulation);
    for (const id of check.linked) {
      const e = model.elements.find((x) => x.globalId === id)!;
      const corners = [0, 1, 2, 3, 4, 5, 6, 7].map((m) => [m & 1 ? e.max[0]! : e.min[0]!, m & 2 ? e.max[1]! : e.min[1]!, m & 4 ? e.max[2]! : e.min[2]!]);
      const inFront = corners.some((p) => projectToWindow(xr[i]!, transformPoint(invertRigid(trueT), transformPoint(toEnu, p)), FOVY_RAD, VIEWPORT.width, VIEWPORT.height) !== null);
      expect(inFront, `${id} (${e.ifcClass}) is linked to ${c.id} but lies behind the camera`).toBe(true);
    }
  }
  console.log(JSON.stringify(out.map((c) => ({ ...c, linked: c.linked.length }))));
  return out;
}

test('a capture under the viaduct deck carries mode VIO-only and its larger sigma, one in the open RTK; the recorded session uploaded, downloaded and replayed gives the page\'s output', async ({ browser }) => {
  test.setTimeout(600_000);
  const session = atPhoneRate(await simulate('viaduct', 2, 360));
  const [deckIn] = (session.meta.events as { under_deck: [number, number] }).under_deck;
  // RTK ends at the deck's edge; 10 s in, the engine is on VIO alone.
  const times = [deckIn - 10, deckIn + 10];
  const replay = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, viewport: VIEWPORT, until_s: times[1]! + 0.5 });
  let frames: ReplayFrame[];
  try {
    await replay.connectAndStart();
    frames = await replay.run(withCaptures(session.records, times));
    await expect(replay.page.locator('.hud-photos')).toHaveAttribute('data-waiting', '0', { timeout: 60_000 });
    // The inspector leaves AR and uploads the session the page recorded.
    await replay.page.click('#stop');
    await replay.page.waitForFunction(() => !document.body.classList.contains('in-ar'), undefined, { timeout: 30_000 });
    await replay.page.click('#session-upload');
    await expect(replay.page.locator('#message')).toContainText('Session uploaded', { timeout: 60_000 });
  } finally {
    await replay.close();
  }
  const [inOpen, inShadow] = await checkPhotos(session, frames, replay.captures);
  expect(inOpen!.mode).toBe('rtk');
  expect(inShadow!.mode).toBe('vio-only');
  expect(inShadow!.sigma_m).toBeGreaterThan(inOpen!.sigma_m);

  // Recording round trip: listed on the platform, downloaded, replayed through the engine as
  // campata-replay does: the same output as the page's, frame for frame.
  const headers = { Authorization: `Bearer ${platform.token}` };
  const listed = (await (await fetch(`${platform.url}/api/sessions`, { headers })).json()) as { data: { id: string; author: string; scene_id: string | null; records: Record<string, number> }[] };
  expect(listed.data.length).toBe(1);
  const stored = listed.data[0]!;
  expect(stored.author).toBe('inspector');
  expect(stored.scene_id).not.toBeNull();
  expect(stored.records.capture).toBe(2);
  expect(stored.records.xr).toBe(frames.length);
  const log = parseSession(await (await fetch(`${platform.url}/api/sessions/${stored.id}/file`, { headers })).text());
  expect(log.invalid).toEqual([]);
  const lines: ReplayLine[] = [];
  replaySession(log.records, 'campata', (line) => lines.push(line));
  expect(lines.length).toBe(frames.length);
  // The log holds exactly what the page was fed: replayed, it gives what the same engine gives in
  // Node on the runtime's own inputs, bit for bit; and the page's output to the last digits the two
  // JavaScript engines (Node's, Chromium's) share (mode and status exactly, sigmas to 1e-6 relative; 2026-12-19: they part at about 1e-10 after 45 s of filtering).
  const reference = engineReference(session.records, frames.map((f) => f.xr), frames.map((f) => f.reset));
  const close = (a: number | null, b: number | null) => a === b || (a !== null && b !== null && Math.abs(a - b) <= 1e-6 * Math.abs(b));
  const differ = lines.flatMap((l, i) => {
    const f = frames[i]!, ref = reference[i]!;
    const vsNode = l.mode !== ref.mode || l.sigma_pos_m !== ref.sigma_pos_m || l.sigma_heading_deg !== ref.sigma_heading_deg || l.status !== ref.indicator || l.lat !== (ref.pose?.lat ?? null);
    const vsPage = l.mode !== f.mode || l.status !== f.indicator || !close(l.sigma_pos_m, f.sigma_pos_m) || !close(l.sigma_heading_deg, f.sigma_heading_deg);
    return vsNode || vsPage ? [`frame ${i} t=${l.t}: replay ${l.mode}/${l.sigma_pos_m}/${l.sigma_heading_deg}/${l.status}, Node ${ref.mode}/${ref.sigma_pos_m}, page ${f.mode}/${f.sigma_pos_m}/${f.sigma_heading_deg}/${f.indicator}`] : [];
  }).slice(0, 10);
  expect(differ).toEqual([]);
});

/** The page's upload queue as the HUD shows it. */
const waiting = (page: Page) => page.locator('.hud-photos').getAttribute('data-waiting');

test('photos taken offline wait on the device across a reload and reach the platform exactly once when the network returns, a lost answer included', async ({ browser }, testInfo) => {
  test.setTimeout(300_000);
  // Seed 6's 120 s walk faces two pier stems between 48 and 61 s.
  const session = atPhoneRate(await simulate('open-sky', 6, 120));
  const piers = [[45, 52], [52, 56], [56, 61]].map(([from, to]) => pierInView(session, model, from!, to!));
  expect(piers.every((p) => p !== null), JSON.stringify(piers)).toBe(true);
  const times = piers.map((p) => p!.t);
  const replay = await PageReplay.open(browser, { baseURL: platform.url, token: platform.token, viewport: VIEWPORT, until_s: times[2]! + 0.5 });
  const { page, context } = replay;
  // The service worker holds the page for the offline reload.
  await page.evaluate(async () => { await navigator.serviceWorker.ready; });
  await expect.poll(() => page.evaluate(() => navigator.serviceWorker.controller !== null)).toBe(true);
  try {
    await replay.connectAndStart();
    await context.setOffline(true);
    const frames = await replay.run(withCaptures(session.records, times));
    await page.screenshot({ path: testInfo.outputPath('offline-captured.png') });
    expect(replay.captures.map((c) => c.error)).toEqual([null, null, null]);
    const ids = replay.captures.map((c) => c.result!.sha256);
    expect(new Set(ids).size).toBe(3);
    await expect(page.locator('.hud-photos')).toHaveAttribute('data-waiting', '3');
    await expect(page.locator('.hud-photos dd')).toContainText('no network');
    for (const id of ids) expect(await stored(id)).toBeNull();

    // A reload with no network: the photos are still there.
    await page.reload();
    await expect(page.locator('.hud-photos')).toHaveAttribute('data-waiting', '3', { timeout: 30_000 });
    await page.screenshot({ path: testInfo.outputPath('offline-waiting.png') });

    // Back online; the first photo reaches the platform but its answer is lost on the way back.
    const posts: { status: number | null; aborted: boolean }[] = [];
    let online = false;
    await page.route('**/api/images', async (route) => {
      if (route.request().method() !== 'POST') return route.continue();
      // A retry the page makes while still offline fails as it would with no route.
      if (!online) return route.abort('internetdisconnected');
      if (posts.length === 0) {
        const answer = await route.fetch();
        posts.push({ status: answer.status(), aborted: true });
        return route.abort('connectionreset');
      }
      const answer = await route.fetch();
      posts.push({ status: answer.status(), aborted: false });
      return route.fulfill({ response: answer });
    });
    online = true;
    await context.setOffline(false);
    await expect.poll(() => waiting(page), { timeout: 60_000 }).toBe('0');
    await expect(page.locator('.hud-photos dd')).toContainText('all uploaded (3)');
    console.log(`uploads after the network returned: ${JSON.stringify(posts)}`);
    // The lost answer: stored (201), sent again, recognised (200); then the other two, once each.
    expect(posts).toEqual([{ status: 201, aborted: true }, { status: 200, aborted: false }, { status: 201, aborted: false }, { status: 201, aborted: false }]);
    // Each posed as the engine said, on the truth within its sigma, linked to the pier in view.
    const checks = await checkPhotos(session, frames, replay.captures);
    for (const [k, c] of checks.entries()) {
      expect(c.mode).toBe('rtk');
      expect(c.linked).toContain(piers[k]!.globalId);
    }
    // In capture order, each exactly once among the scene's photos.
    const scene = (await stored(ids[0]!))!.scene_id!;
    const list = (await (await fetch(`${platform.url}/api/images?scene_id=${scene}&order=oldest&limit=1000`, { headers: { Authorization: `Bearer ${platform.token}` } })).json()) as { data: { id: string; uploaded_at: string }[] };
    const ours = list.data.filter((p) => ids.includes(p.id));
    expect(ours.map((p) => p.id).sort()).toEqual([...ids].sort());
    const byUpload = [...ours].sort((a, b) => a.uploaded_at.localeCompare(b.uploaded_at)).map((p) => p.id);
    expect(byUpload).toEqual(ids);
  } finally {
    await replay.close();
  }
});
