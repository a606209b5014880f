/**
 * The scene view's state and the flow between its parts: a deep link in (`links.ts`), the scene,
 * its models and its photos from the platform (one request for up to 1,000 photos; no request per
 * photo), the models loaded through `bim/` and placed at the scene's one local origin, the photos
 * as frustums placed by their poses, the timeline filtering them, and the selection (an element
 * with its panel and gallery, or a photo viewed from its pose) written back into the address.
 *
 * State flows one way: platform records -> scene frame (`scene-frame.ts`) -> three.js objects
 * (`scene-view.ts`) -> panels. The panels never recompute a placement.
 */

import * as THREE from 'three';
import { ModelLoader } from '../bim/index.ts';
import type { Geodetic } from '../geo/index.ts';
import { Holograms, type Pick } from '../xr/holograms.ts';
import type { Mat4 } from '../xr/placement.ts';
import type { BrowserApi, ImagePublic, ModelPublic, ScenePublic } from './api.ts';
import { errorText, h, tell } from './dom.ts';
import { ElementPanel } from './element-panel.ts';
import { Inbox } from './inbox.ts';
import { sceneUrl, type SceneLink } from './links.ts';
import { PhotoFiles } from './photo-files.ts';
import type { FrustumPhoto } from './photo-frustums.ts';
import { PhotoPanel } from './photo-panel.ts';
import { SessionList } from './session-list.ts';
import { cameraToScene, modelToScene, sceneOrigin, HAND_HELD_HEIGHT_M } from './scene-frame.ts';
import { SceneView, type ViewPick } from './scene-view.ts';
import { colourAt, inRange, parseDate, Timeline, type TimeRange } from './timeline.ts';
import { say, t } from './text.ts';

export interface SceneBrowserDom {
  message: HTMLElement;
  sceneName: HTMLElement;
  canvas: HTMLCanvasElement;
  overlay: HTMLElement;
  compass: HTMLElement | null;
  viewMessage: HTMLElement;
  modelList: HTMLUListElement;
  photoCount: HTMLElement;
  timeline: HTMLElement;
  inbox: HTMLElement;
  /** The field sessions recorded at the scene. */
  sessions: HTMLElement;
  elementPanel: HTMLElement;
  photoPanel: HTMLElement;
  controls: {
    frustums: HTMLInputElement;
    images: HTMLInputElement;
    opacity: HTMLInputElement;
    distance: HTMLInputElement;
    hidden: HTMLInputElement;
  };
}

interface PlacedPhoto {
  record: ImagePublic;
  captured_ms: number | null;
  /** Camera -> scene ENU; null without an orientation. */
  cameraToScene: Mat4 | null;
}

const ROLE_RANK: Record<string, number> = { viewer: 0, inspector: 1, manager: 2, admin: 3 };

/**
 * What the view needs from the platform to open a scene: three requests, however many photos,
 * each awaited on its own so that the models load while the photos' list is still coming.
 */
export interface SceneData {
  scene: Promise<ScenePublic>;
  models: Promise<ModelPublic[]>;
  photos: Promise<ImagePublic[]>;
}

export function fetchScene(api: BrowserApi, sceneId: string, signal?: AbortSignal): SceneData {
  const data: SceneData = {
    scene: api.scene(sceneId),
    models: api.models(sceneId),
    // The element links of 1,000 photos are most of the list's weight; a photo's panel reads its own.
    photos: api.allImages({ scene_id: sceneId, depicts: false }, signal),
  };
  for (const p of Object.values(data)) p.catch(() => undefined); // each is awaited (and reported) by open()
  return data;
}

export class SceneBrowser {
  readonly holograms = new Holograms();
  readonly view: SceneView;
  readonly loader: ModelLoader;
  readonly files: PhotoFiles;
  private readonly timeline: Timeline;
  private readonly elementPanel: ElementPanel;
  private readonly photoPanel: PhotoPanel;
  private sessions: SessionList | null = null;
  private scene: ScenePublic | null = null;
  private models: ModelPublic[] = [];
  private readonly photos = new Map<string, PlacedPhoto>();
  private readonly known = new Map<string, ImagePublic>();
  private origin: Geodetic | null = null;
  private range: TimeRange = { from_ms: null, to_ms: null };
  private selectedElement: { modelId: string; globalId: string } | null = null;
  private selectedPhoto: string | null = null;
  private readonly hiddenModels = new Set<string>();
  /** Milliseconds from the navigation's start to the first frame with every model and photo placed. */
  interactiveMs: number | null = null;
  private readonly abort = new AbortController();

  constructor(private readonly api: BrowserApi, private readonly dom: SceneBrowserDom, private link: SceneLink, private role: string,
    /** The page's loader, warmed up early (the browser disposes it). */
    loader?: ModelLoader) {
    this.loader = loader ?? new ModelLoader({ headers: () => api.headers() });
    this.loader.warmUp();
    this.files = new PhotoFiles(api, (id) => this.known.get(id));
    this.view = new SceneView(dom.canvas, dom.overlay, dom.compass, this.holograms, (id, kind, signal) => this.files.image(id, kind, signal), (p) => this.picked(p));
    this.timeline = new Timeline((range) => this.setRange(range));
    dom.timeline.replaceChildren(this.timeline.element);
    this.elementPanel = new ElementPanel(dom.elementPanel, this.files, (id) => this.selectPhoto(id, true), () => this.clearSelection());
    this.photoPanel = new PhotoPanel(dom.photoPanel, this.files, {
      viewFromPhoto: (id) => this.selectPhoto(id, true),
      exitPhotoView: () => this.exitPhotoView(),
      openElement: (modelId, globalId) => this.selectElement(modelId, globalId, true),
      close: () => this.clearSelection(),
    });
    this.wireControls();
  }

  private wireControls(): void {
    const c = this.dom.controls;
    const signal = this.abort.signal;
    c.frustums.addEventListener('change', () => {
      this.view.frustums.setShown(c.frustums.checked);
      this.view.requestRender();
    }, { signal });
    c.images.addEventListener('change', () => this.refreshQuads(), { signal });
    c.opacity.addEventListener('input', () => {
      const o = Number(c.opacity.value);
      this.view.quads.setOpacity(o);
      this.view.setOverlayOpacity(o);
      this.view.requestRender();
    }, { signal });
    c.distance.addEventListener('change', () => {
      const d = Number(c.distance.value);
      if (!(d > 0 && d <= 1000)) return;
      this.view.frustums.setDepth(d);
      this.view.quads.setDistance(d);
      this.view.requestRender();
    }, { signal });
    c.hidden.addEventListener('input', () => {
      this.holograms.setHiddenOpacity(Number(c.hidden.value));
      this.view.requestRender();
    }, { signal });
    const o = Number(c.opacity.value);
    this.view.quads.setOpacity(o);
    this.view.setOverlayOpacity(o);
    this.view.frustums.setDepth(Number(c.distance.value) || 5);
  }

  /** Resolves the link to a scene, loads it (or takes `prefetched`, started by the page) and applies the link. */
  async open(prefetched: SceneData | null = null): Promise<void> {
    let sceneId = this.link.sceneId;
    try {
      if (!sceneId && this.link.modelId) sceneId = (await this.api.model(this.link.modelId)).scene_id;
      if (!sceneId && this.link.photoId) {
        const photo = await this.api.image(this.link.photoId);
        sceneId = photo.scene_id;
        if (!sceneId) throw new Error(say.noScene);
      }
      if (!sceneId) throw new Error(say.noScene);
      this.link = { ...this.link, sceneId };
      const data = prefetched ?? fetchScene(this.api, sceneId, this.abort.signal);
      const [scene, models] = await Promise.all([data.scene, data.models]);
      performance.mark('campata:scene-data');
      this.scene = scene;
      // What this person may do here is their role in the scene's organisation.
      if (scene.your_role !== undefined) this.role = scene.your_role ?? '';
      this.models = models;
      document.title = `${scene.name} · ${t('app.title')}`;
      this.dom.sceneName.textContent = scene.name;
      history.replaceState(null, '', this.address());
      this.renderModelList();
      // The models load (download, parse or cache) while the photos' list arrives.
      this.origin = sceneOrigin(models);
      const loading = this.loadModels().then(() => performance.mark('campata:models-loaded'));
      const photos = await data.photos;
      this.origin ??= this.photoOrigin(photos);
      this.setPhotos(photos);
      this.mountInbox();
      this.mountSessions();
      const range = { from_ms: parseDate(this.link.from), to_ms: parseDate(this.link.to, true) };
      if (range.from_ms !== null || range.to_ms !== null) this.timeline.setRange(range);
      performance.mark('campata:photos-placed');
      await loading;
      this.frameInitial();
      this.view.onRender(() => {
        if (this.interactiveMs === null) {
          this.interactiveMs = performance.now(); // performance.timeOrigin is the navigation's start
          performance.mark('campata:interactive');
          document.body.dataset.interactive = 'true';
        }
      });
      this.view.requestRender();
      await this.applyLink();
    } catch (error) {
      tell(this.dom.message, errorText(error), true);
      document.body.dataset.interactive = 'failed';
    }
  }

  private photoOrigin(photos: ImagePublic[]): Geodetic | null {
    const p = photos.find((x) => x.pose);
    if (!p?.pose) return null;
    return { lat_deg: p.pose.latitude_deg, lon_deg: p.pose.longitude_deg, h_ellipsoid_m: (p.pose.altitude_m ?? HAND_HELD_HEIGHT_M) - HAND_HELD_HEIGHT_M };
  }

  // ---- models ---------------------------------------------------------------------------------

  private renderModelList(): void {
    this.dom.modelList.replaceChildren(...this.models.map((m) => {
      const box = h('input', { attrs: { type: 'checkbox', 'aria-label': m.name } });
      box.checked = !this.hiddenModels.has(m.id);
      box.disabled = !this.placeable(m);
      box.addEventListener('change', () => {
        if (box.checked) this.hiddenModels.delete(m.id);
        else this.hiddenModels.add(m.id);
        const placed = this.holograms.get(m.id);
        if (placed) placed.model.object.visible = box.checked;
        this.view.requestRender();
      });
      const name = h('button', { className: 'link', text: m.name, attrs: { type: 'button' } });
      name.addEventListener('click', () => this.frameModel(m.id));
      const state = h('span', { className: 'meta', text: say.modelStatus[m.status] ?? m.status, dataset: { role: 'state' } });
      const li = h('li', { dataset: { modelId: m.id, status: m.status } }, [box, name, state]);
      if (m.message) li.title = m.message;
      return li;
    }));
  }

  private placeable(m: ModelPublic): boolean {
    return m.status === 'ready' && m.georeference !== null;
  }

  private modelState(id: string, text: string, state: string): void {
    const li = this.dom.modelList.querySelector<HTMLElement>(`li[data-model-id="${CSS.escape(id)}"]`);
    if (!li) return;
    li.dataset.load = state;
    li.querySelector('[data-role=state]')!.textContent = text;
  }

  private async loadModels(): Promise<void> {
    const origin = this.origin;
    const wanted = this.models.filter((m) => this.placeable(m));
    for (const m of this.models.filter((x) => !this.placeable(x))) {
      if (m.message) tell(this.dom.viewMessage, say.modelNotShown(m.name, m.message));
    }
    if (!origin) return;
    let span = 0;
    await Promise.all(wanted.map(async (m) => {
      try {
        const bim = await this.loader.load({ id: m.id, sha256: m.sha256, size_bytes: m.size_bytes, name: m.name }, {
          signal: this.abort.signal,
          onProgress: (p) => this.modelState(m.id, say.modelLoading('', p.stage, p.fraction).replace(/^: /, ''), 'loading'),
        });
        this.holograms.add(bim, m.georeference!);
        const placed = this.holograms.get(m.id)!;
        const matrix = modelToScene(m.georeference!, bim.offset_m, origin);
        placed.matrix = matrix;
        bim.object.matrix.fromArray(matrix);
        bim.object.matrixWorldNeedsUpdate = true;
        bim.object.visible = !this.hiddenModels.has(m.id);
        this.modelState(m.id, say.modelStatus.ready!, 'loaded');
        bim.object.updateMatrixWorld(true);
        const box = new THREE.Box3().setFromObject(bim.object);
        span = Math.max(span, box.getSize(new THREE.Vector3()).length(), box.min.length(), box.max.length());
        this.view.requestRender();
      } catch (error) {
        if (this.abort.signal.aborted) return;
        this.modelState(m.id, errorText(error), 'failed');
        tell(this.dom.viewMessage, say.modelNotShown(m.name, errorText(error)), true);
      }
    }));
    this.holograms.setHiddenOpacity(Number(this.dom.controls.hidden.value));
    this.view.setGround(span || 100);
  }

  private frameModel(id: string): void {
    this.view.frameBox(this.view.modelsBox([id]));
  }

  private frameInitial(): void {
    const box = this.view.modelsBox();
    if (this.link.modelId && this.holograms.get(this.link.modelId)) return this.frameModel(this.link.modelId);
    if (box.isEmpty()) {
      for (const p of this.photos.values()) {
        if (p.cameraToScene) box.expandByPoint(new THREE.Vector3(p.cameraToScene[12], p.cameraToScene[13], p.cameraToScene[14]));
      }
      box.expandByScalar(5);
    }
    this.view.frameBox(box);
  }

  // ---- photos ---------------------------------------------------------------------------------

  private place(record: ImagePublic): PlacedPhoto {
    const t_ms = record.captured_at ? Date.parse(record.captured_at) : null;
    const matrix = this.origin && record.pose ? cameraToScene(record.pose, this.origin) : null;
    return { record, captured_ms: Number.isFinite(t_ms) ? t_ms : null, cameraToScene: matrix };
  }

  private setPhotos(records: ImagePublic[]): void {
    this.photos.clear();
    for (const r of records) {
      this.known.set(r.id, r);
      this.photos.set(r.id, this.place(r));
    }
    this.timeline.setTimes([...this.photos.values()].map((p) => p.captured_ms));
    this.updateFrustums();
  }

  private addPhoto(record: ImagePublic): void {
    this.known.set(record.id, record);
    this.photos.set(record.id, this.place(record));
    this.timeline.setTimes([...this.photos.values()].map((p) => p.captured_ms));
    this.updateFrustums();
  }

  private updateFrustums(): void {
    const inspections = this.timeline.inspectionList;
    const drawn: FrustumPhoto[] = [];
    for (const p of this.photos.values()) {
      if (!p.cameraToScene) continue;
      drawn.push({ id: p.record.id, cameraToScene: p.cameraToScene, intrinsics: p.record.intrinsics, colour: colourAt(inspections, p.captured_ms) });
    }
    this.view.frustums.set(drawn);
    this.view.frustums.setVisible(this.visibleIds());
    const shown = [...this.photos.values()].filter((p) => inRange(this.range, p.captured_ms)).length;
    this.dom.photoCount.textContent = say.photosShown(shown, this.photos.size);
    this.refreshQuads();
    this.view.requestRender();
  }

  private visibleIds(): Set<string> | null {
    if (this.range.from_ms === null && this.range.to_ms === null) return null;
    const ids = new Set<string>();
    for (const p of this.photos.values()) if (inRange(this.range, p.captured_ms)) ids.add(p.record.id);
    return ids;
  }

  private setRange(range: TimeRange): void {
    this.range = range;
    this.updateFrustums();
    history.replaceState(null, '', this.address());
  }

  /** Quads: the selected photo's web image; with "photos as images", thumbnails of the shown photos nearest the view. */
  private refreshQuads(): void {
    const quads = this.view.quads;
    if (this.dom.controls.images.checked) {
      const target = this.view.controls.target;
      const shown = [...this.photos.values()]
        .filter((p) => p.cameraToScene && inRange(this.range, p.captured_ms) && p.record.id !== this.selectedPhoto)
        .map((p) => ({ p, d: target.distanceToSquared(new THREE.Vector3(p.cameraToScene![12], p.cameraToScene![13], p.cameraToScene![14])) }))
        .sort((a, b) => a.d - b.d)
        .map(({ p }) => ({ id: p.record.id, cameraToScene: p.cameraToScene!, intrinsics: p.record.intrinsics }));
      quads.showThumbnails(shown, this.selectedPhoto);
    } else {
      quads.clear(this.selectedPhoto);
    }
    const sel = this.selectedPhoto ? this.photos.get(this.selectedPhoto) : undefined;
    if (sel?.cameraToScene) quads.showWeb({ id: sel.record.id, cameraToScene: sel.cameraToScene, intrinsics: sel.record.intrinsics });
    quads.setShown(!this.view.inPhotoView);
    this.view.requestRender();
  }

  private mountInbox(): void {
    const canMove = (ROLE_RANK[this.role] ?? 0) >= ROLE_RANK.inspector!;
    const inbox = new Inbox(this.api, this.scene!.id, this.files, (photos) => photos.forEach((p) => this.known.set(p.id, p)), (moved) => {
      if (moved.scene_id === this.scene!.id) this.addPhoto(moved);
    }, canMove);
    this.dom.inbox.replaceChildren(inbox.element);
  }

  private mountSessions(): void {
    this.sessions?.dispose();
    this.sessions = new SessionList(this.api, this.scene!.id);
    this.dom.sessions.replaceChildren(this.sessions.element);
    void this.sessions.load();
  }

  // ---- selection ------------------------------------------------------------------------------

  private picked(p: ViewPick): void {
    if (p.kind === 'element') void this.selectElement(p.pick.modelId, p.pick.globalId, false);
    else if (p.kind === 'photo') this.selectPhoto(p.id, true);
    else if (!this.view.inPhotoView) this.clearSelection();
  }

  async selectElement(modelId: string, globalId: string, frame: boolean): Promise<void> {
    const placed = this.holograms.get(modelId);
    const info = placed?.model.elements.get(globalId);
    if (this.view.inPhotoView) this.exitPhotoView();
    this.selectedPhoto = null;
    this.photoPanel.hide();
    this.selectedElement = { modelId, globalId };
    const pick: Pick = { modelId, globalId, point: new THREE.Vector3(), distance: 0 };
    this.holograms.highlight(pick);
    if (frame && placed && info) {
      const box = new THREE.Box3(new THREE.Vector3(...info.box_model_m.min), new THREE.Vector3(...info.box_model_m.max));
      // Model-frame box -> world: the model object holds geometry -> world with the offset inside.
      const toWorld = placed.model.object.matrix.clone().multiply(new THREE.Matrix4().makeTranslation(-placed.model.offset_m[0], -placed.model.offset_m[1], -placed.model.offset_m[2]));
      this.view.frameBox(box.applyMatrix4(toWorld).expandByScalar(6));
    }
    history.replaceState(null, '', this.address());
    const model = this.models.find((m) => m.id === modelId);
    const photos = this.api.allImages({ scene_id: this.scene!.id, element: globalId, model_id: modelId, order: 'oldest' }).then((own) => {
      own.forEach((p) => this.known.set(p.id, p));
      this.view.frustums.setSelected(null, own.map((p) => p.id));
      this.view.requestRender();
      return own;
    });
    this.refreshQuads();
    this.view.requestRender();
    await this.elementPanel.show(model?.name ?? modelId, globalId, info?.ifcClass ?? null, this.api.element(modelId, globalId), photos);
  }

  selectPhoto(id: string, fromPose: boolean): void {
    const record = this.known.get(id);
    if (!record) return;
    const placed = this.photos.get(id);
    this.selectedPhoto = id;
    this.elementPanel.hide();
    this.selectedElement = null;
    this.holograms.highlight(null);
    this.view.frustums.setSelected(id);
    if (fromPose && placed?.cameraToScene) {
      this.view.enterPhotoView({ id, cameraToScene: placed.cameraToScene, intrinsics: record.intrinsics }, null);
      void this.files.url(id, 'thumbnail').then((u) => { if (this.view.inPhotoView === id) this.view.setOverlayImage(u); }).then(() => this.files.url(id, 'web'))
        .then((u) => { if (this.view.inPhotoView === id && u) this.view.setOverlayImage(u); }).catch(() => undefined);
    }
    this.photoPanel.show(record, this.view.inPhotoView === id);
    this.refreshQuads();
    history.replaceState(null, '', this.address());
    // The list leaves the element links out: the panel gets them from the photo's own record.
    if (!record.depicts) {
      void this.api.image(id).then((full) => {
        this.known.set(id, full);
        if (this.selectedPhoto === id) this.photoPanel.show(full, this.view.inPhotoView === id);
      }).catch(() => undefined);
    }
  }

  exitPhotoView(): void {
    this.view.exitPhotoView();
    const record = this.selectedPhoto ? this.known.get(this.selectedPhoto) : undefined;
    if (record) this.photoPanel.show(record, false);
    this.refreshQuads();
  }

  clearSelection(): void {
    if (this.view.inPhotoView) this.view.exitPhotoView();
    this.selectedElement = null;
    this.selectedPhoto = null;
    this.holograms.highlight(null);
    this.view.frustums.setSelected(null);
    this.elementPanel.hide();
    this.photoPanel.hide();
    this.refreshQuads();
    history.replaceState(null, '', this.address());
  }

  private async applyLink(): Promise<void> {
    const l = this.link;
    if (l.photoId) {
      if (!this.known.has(l.photoId)) {
        try {
          this.known.set(l.photoId, await this.api.image(l.photoId));
        } catch {
          return;
        }
      }
      this.selectPhoto(l.photoId, true);
    } else if (l.elementId) {
      const modelId = l.modelId ?? this.holograms.ids.find((id) => this.holograms.get(id)!.model.elements.has(l.elementId!)) ?? null;
      if (modelId) await this.selectElement(modelId, l.elementId, true);
    }
  }

  /** The address of what is shown now. */
  address(): string {
    if (!this.scene) return location.pathname + location.search;
    const iso = (ms: number | null) => (ms === null ? null : new Date(ms).toISOString());
    return sceneUrl(this.scene.id, {
      modelId: this.selectedElement?.modelId ?? (this.selectedPhoto ? null : this.link.modelId),
      elementId: this.selectedElement?.globalId ?? null,
      photoId: this.selectedPhoto,
      from: iso(this.range.from_ms),
      to: iso(this.range.to_ms),
    });
  }

  // ---- diagnostics (tests and benchmarks read these) -------------------------------------------

  diagnostics(): Record<string, unknown> {
    return {
      origin: this.origin,
      interactiveMs: this.interactiveMs,
      models: Object.fromEntries(this.holograms.ids.map((id) => [id, { matrix: this.holograms.get(id)!.matrix, visible: this.holograms.get(id)!.model.object.visible }])),
      photos: this.photos.size,
      frustumsDrawn: this.view.frustums.count,
      quadsLoaded: this.view.quads.loaded,
      photoView: this.view.inPhotoView,
      selectedElement: this.selectedElement,
      selectedPhoto: this.selectedPhoto,
    };
  }

  photoMatrix(id: string): Mat4 | null {
    return this.photos.get(id)?.cameraToScene ?? null;
  }

  dispose(): void {
    this.abort.abort();
    this.view.dispose();
    this.loader.dispose();
    this.files.dispose();
    this.sessions?.dispose();
  }
}
