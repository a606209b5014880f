/**
 * The scenes page (`/`), for asset managers: every scene on an overview map (footprints of its
 * models) and in a list with its counts; create a scene; select one to see its models, upload an
 * IFC with progress, and set a model's georeference with a live footprint preview. It wires the
 * parts of `browser/` together and holds no logic of its own.
 */

import type { ModelLoader } from '../bim/index.ts';
import { BrowserApi, type ModelPublic, type SceneModelBrief, type ScenePublic } from '../browser/api.ts';
import { el, errorText, tell } from '../browser/dom.ts';
import { extentRing, outlineFromExtent, outlineOfBoxes, outlineToLonLat, type Point2 } from '../browser/footprint.ts';
import { ScenePanel } from '../browser/scene-panel.ts';
import { SceneList } from '../browser/scene-list.ts';
import { SceneMap, basemapChosenHere, basemapSetting, type MapFootprint } from '../browser/scene-map.ts';
import { SignIn } from '../browser/signin.ts';
import { mountTopBar } from '../browser/topbar.ts';
import { applyBrowserText, say } from '../browser/text.ts';
import { registerServiceWorker } from '../pwa/register.ts';

applyBrowserText();
const api = new BrowserApi();
const message = el<HTMLElement>('#message');
const ROLE_RANK: Record<string, number> = { viewer: 0, inspector: 1, manager: 2, admin: 3 };
let role = -1;

const scenes = new Map<string, ScenePublic>();
let panel: ScenePanel | null = null;
/** Model-frame outlines by file (sha256), and the rings they gave on the map by model. */
const outlines = new Map<string, Promise<Point2[] | null>>();
const rings = new Map<string, Point2[]>();
/** The BIM loader (three.js, web-ifc's worker), fetched only when a model's outline must come from its geometry. */
let loader: Promise<ModelLoader> | null = null;

const map = new SceneMap(el('#map'), { url: basemapSetting(location.search, localStorage, null) }, (id) => select(id));
// The platform's basemap, unless the person chose one here; offline or unanswered: the plain plan stays.
if (!basemapChosenHere(location.search, localStorage)) {
  void api.clientSettings().then(({ basemap }) => {
    if (basemap.url) map.setBasemap({ url: basemap.url, attribution: basemap.attribution });
  }, () => undefined);
}
const list = new SceneList(el('#scene-list'), el('#scene-total'), api, (id) => select(id));

/** A model on the map: its outline through its georeference where known, else its extent's rectangle. */
function footprintOf(sceneId: string, m: SceneModelBrief): MapFootprint | null {
  const outline = m.footprint_model_m && m.georeference ? outlineToLonLat(m.footprint_model_m, m.georeference) : null;
  const ring = rings.get(m.id) ?? outline ?? (m.extent ? extentRing(m.extent) : null);
  return ring ? { sceneId, modelId: m.id, ring, status: m.status } : null;
}

function redrawMap(): void {
  map.setScenes([...scenes.values()].map((s) => ({
    id: s.id, name: s.name,
    footprints: (s.models ?? []).map((m) => footprintOf(s.id, m)).filter((f): f is MapFootprint => f !== null),
  })));
}

/** The selected scene's models drawn with their true outline (from the platform, or from their geometry). */
function refineFootprints(models: ModelPublic[]): void {
  for (const m of models) {
    if (m.status !== 'ready' || !m.georeference) continue;
    const g = m.georeference;
    void outlineOf(m).then((outline) => {
      if (!outline || outline.length < 3) return;
      rings.set(m.id, outlineToLonLat(outline, g));
      map.setFootprint(footprintOf(m.scene_id, m)!);
    });
  }
}

/** The model's outline in its own frame: the platform's, else from its geometry (bim/, cached), else from its extent. */
function outlineOf(model: ModelPublic): Promise<Point2[] | null> {
  if (model.footprint_model_m) return Promise.resolve(model.footprint_model_m);
  let found = outlines.get(model.sha256);
  if (!found) {
    loader ??= import('../bim/index.ts').then((bim) => new bim.ModelLoader({ headers: () => api.headers() }));
    found = loader.then((l) => l.load({ id: model.id, sha256: model.sha256, size_bytes: model.size_bytes, name: model.name })).then((bim) => {
      const outline = outlineOfBoxes([...bim.elements.values()].map((e) => e.box_model_m));
      bim.dispose();
      return outline;
    }).catch(() => outlineFromExtent(model.extent, model.georeference));
    outlines.set(model.sha256, found);
  }
  return found;
}

async function select(id: string | null): Promise<void> {
  panel?.dispose();
  panel = null;
  list.select(id);
  map.select(id);
  const url = new URL(location.href);
  if (id) url.searchParams.set('scene', id);
  else url.searchParams.delete('scene');
  history.replaceState(null, '', url);
  const scene = id ? scenes.get(id) : undefined;
  el('#scenes').hidden = Boolean(scene);
  if (!scene) return;
  const models = await api.models(scene.id).catch(() => [] as ModelPublic[]);
  refineFootprints(models);
  panel = new ScenePanel({
    api, map, outlineOf,
    modelChanged(m) {
      const s = scenes.get(m.scene_id);
      if (!s) return;
      const own = s.models ?? [];
      const brief: SceneModelBrief = { id: m.id, name: m.name, status: m.status, extent: m.extent, footprint_model_m: m.footprint_model_m, georeference: m.georeference };
      const i = own.findIndex((x) => x.id === m.id);
      if (i >= 0) own[i] = brief;
      else own.push(brief);
      s.models = own;
      s.model_count = own.length;
      rings.delete(m.id);
      list.update(s);
      redrawMap();
      refineFootprints([m]);
      map.select(m.scene_id);
    },
    close: () => void select(null),
  }, scene, models, sceneRole(scene) >= ROLE_RANK.inspector!);
  el('#scene-detail').replaceChildren(panel.element);
  map.fit(scene.id);
}

/** The user's role in the scene's organisation when the platform says it, else their highest. */
function sceneRole(scene: ScenePublic): number {
  return scene.your_role === undefined ? role : scene.your_role === null ? -1 : (ROLE_RANK[scene.your_role] ?? 0);
}

/** With a kept token, the scenes are asked for while the token is checked. */
let prefetched: ReturnType<BrowserApi['scenes']> | null = api.signedIn ? api.scenes() : null;
prefetched?.catch(() => undefined); // a refused token is reported by the sign-in

async function loadScenes(): Promise<void> {
  const page = await (prefetched ?? api.scenes());
  prefetched = null;
  scenes.clear();
  for (const s of page.data) scenes.set(s.id, s);
  list.set(page.data);
  document.body.dataset.scenes = String(page.count);
  el('#scenes-empty').hidden = page.count > 0;
  redrawMap();
  const asked = new URLSearchParams(location.search).get('scene');
  if (asked && scenes.has(asked)) await select(asked);
  else map.fit();
  // Ready once OpenLayers has drawn the footprints (its next frame).
  await new Promise((resolve) => {
    map.map.once('rendercomplete', resolve);
    map.map.render();
  });
  document.body.dataset.ready = 'true';
  (window as unknown as { campataScenes: unknown }).campataScenes = {
    // Milliseconds from the navigation's start (performance.timeOrigin) to the scenes listed and drawn.
    readyMs: performance.now(), footprints: map.footprintCount, map: map.map,
  };
  void api.images({ inbox: true, limit: 1 }).then((p) => { el('#inbox-count').textContent = say.inboxCount(p.count); }).catch(() => undefined);
}

el<HTMLInputElement>('#scene-filter').addEventListener('input', (e) => list.setFilter((e.currentTarget as HTMLInputElement).value));

el<HTMLFormElement>('#new-scene').addEventListener('submit', async (event) => {
  event.preventDefault();
  const form = event.currentTarget as HTMLFormElement;
  const data = new FormData(form);
  try {
    const scene = await api.createScene(String(data.get('name') ?? ''), String(data.get('description') ?? ''));
    scenes.set(scene.id, scene);
    list.add(scene);
    el('#scenes-empty').hidden = true;
    form.reset();
    tell(message, say.sceneCreated(scene.name));
    await select(scene.id);
  } catch (error) {
    tell(message, errorText(error), true);
  }
});

const signIn = new SignIn(mountTopBar(el('#topbar'), 'scenes'), api.client, (user, problem) => {
  role = user?.role ? (ROLE_RANK[user.role] ?? 0) : -1;
  document.body.dataset.role = user?.role ?? '';
  el('#new-scene').hidden = role < ROLE_RANK.manager!;
  tell(message, problem ?? '', problem !== null && user === null && api.signedIn);
  if (user) void loadScenes().catch((error) => tell(message, errorText(error), true));
  else {
    prefetched = null;
    list.set([]);
    scenes.clear();
    redrawMap();
  }
});
void signIn.check();
registerServiceWorker();
