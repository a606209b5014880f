/**
 * The platform API as the scene browser uses it, on top of the pages' `PlatformClient` (token in
 * localStorage `campata.token`, `PlatformError` with the platform's own message): scenes, models,
 * IFC upload with upload progress (XMLHttpRequest: fetch reports no upload progress), the parse
 * job followed as server-sent events (read from fetch so the token goes with it; polling when the
 * stream breaks), photos of a scene, of an element and of the inbox, moving a photo, the
 * georeference of a model, and the field sessions recorded at a scene.
 */

import { errorDetail, PlatformClient, PlatformError, type ElementDetails, type ModelPublic as BaseModel } from '../api/platform.ts';
import type { Quaternion } from '../imagepose/orientation.ts';
import type { ModelGeoreference } from '../xr/placement.ts';
import type { Extent, PhotoIntrinsics } from './scene-frame.ts';
import { SseParser } from './sse.ts';

export { PlatformClient, PlatformError, type ElementDetails };

export interface ScenePublic {
  id: string;
  name: string;
  description: string;
  created_at: string;
  model_count: number;
  /** The organisation it belongs to, and the signed-in user's role there. */
  organisation?: string;
  your_role?: string | null;
  /** Photos in the scene (registered or not). */
  photo_count?: number;
  /** Capture time of the newest photo, ISO 8601: the date of the latest inspection. */
  latest_capture_at?: string | null;
  first_capture_at?: string | null;
  /** The scene's models in brief, for the overview map. */
  models?: SceneModelBrief[];
}

export interface SceneModelBrief {
  id: string;
  name: string;
  status: string;
  extent: Extent | null;
  footprint_model_m?: [number, number][] | null;
  georeference?: ModelGeoreference | null;
}

export interface ModelPublic extends BaseModel {
  warnings?: string[];
  job_id?: string | null;
  created_at?: string;
  updated_at?: string;
  /** Model-frame outline (x, y metres), when the platform gives one. */
  footprint_model_m?: [number, number][] | null;
}

export interface JobPublic {
  id: string;
  kind: string;
  model_id: string | null;
  status: 'queued' | 'running' | 'done' | 'failed';
  stage: string;
  percent: number;
  message: string | null;
}

export interface DepictedPublic {
  model_id: string;
  global_id: string;
  ifc_class: string | null;
  name: string | null;
  score: number;
  coverage: number;
  visibility: number;
  distance_m: number;
}

export interface PosePublic {
  latitude_deg: number;
  longitude_deg: number;
  altitude_m: number | null;
  registration_mode: string;
  position_uncertainty_m: number;
  orientation: string;
  q_cameraToEnu: Quaternion | null;
  heading_deg: number | null;
  [field: string]: unknown;
}

export interface ImagePublic {
  id: string;
  scene_id: string | null;
  status: 'registered' | 'unregistered';
  problem: string | null;
  filename: string;
  size_bytes: number;
  width_px: number;
  height_px: number;
  captured_at: string | null;
  uploaded_at: string;
  author: string | null;
  latitude_deg: number | null;
  longitude_deg: number | null;
  altitude_m: number | null;
  pose: PosePublic | null;
  intrinsics: PhotoIntrinsics & { hfov_deg?: number; vfov_deg?: number; source?: string };
  /** Absent from lists asked for with `depicts=false`. */
  depicts?: DepictedPublic[];
  urls: { original: string; web: string; thumbnail: string };
}

export interface Page<T> { data: T[]; count: number }

/** A recorded field session (`GET /api/sessions`): who uploaded it, and its log's meta line in brief. */
export interface SessionPublic {
  /** The SHA-256 of the log's bytes. */
  id: string;
  author: string;
  uploaded_at: string;
  size_bytes: number;
  duration_s: number;
  /** Records by type (xr, fix, ble, capture, reset). */
  records: Record<string, number>;
  source: string;
  /** When the recording started (the meta line's `created`, ISO 8601). */
  created: string | null;
  /** Free-form, as the page wrote it: transport, name. */
  receiver: Record<string, unknown> | null;
  /** Free-form: userAgent, viewport. */
  device: Record<string, unknown> | null;
  start_latitude_deg: number | null;
  start_longitude_deg: number | null;
  scene_id: string | null;
  /** The log, byte for byte (needs the token). */
  url: string;
}

export interface ImageQuery {
  scene_id?: string;
  /** false: leave each photo's element links out (the scene view loads them per photo). */
  depicts?: boolean;
  inbox?: boolean;
  element?: string;
  model_id?: string;
  order?: 'newest' | 'oldest';
  from?: string;
  to?: string;
  limit?: number;
  offset?: number;
}

export interface UploadFields {
  name?: string;
  lat?: number;
  lon?: number;
  alt?: number;
  azimuth?: number;
}

export type UploadResult = ModelPublic & { created: boolean };

export interface ClientSettings {
  basemap: { url: string | null; attribution: string };
}

const PAGE_LIMIT = 1000;

export class BrowserApi {
  constructor(readonly client: PlatformClient = new PlatformClient()) {}

  get signedIn(): boolean {
    return this.client.signedIn;
  }

  headers(): Record<string, string> {
    return this.client.headers();
  }

  /** The platform's settings for its pages (no token needed): the overview map's basemap. */
  clientSettings(): Promise<ClientSettings> {
    return this.client.json<ClientSettings>('/api/client-settings');
  }

  scenes(): Promise<Page<ScenePublic>> {
    return this.client.json<Page<ScenePublic>>('/api/scenes');
  }

  scene(id: string): Promise<ScenePublic> {
    return this.client.json<ScenePublic>(`/api/scenes/${encodeURIComponent(id)}`);
  }

  createScene(name: string, description = ''): Promise<ScenePublic> {
    return this.client.json<ScenePublic>('/api/scenes', {
      method: 'POST', body: JSON.stringify({ name, description }), headers: { 'Content-Type': 'application/json' },
    });
  }

  async models(sceneId: string): Promise<ModelPublic[]> {
    return (await this.client.json<Page<ModelPublic>>(`/api/scenes/${encodeURIComponent(sceneId)}/models`)).data;
  }

  model(id: string): Promise<ModelPublic> {
    return this.client.json<ModelPublic>(`/api/models/${encodeURIComponent(id)}`);
  }

  element(modelId: string, globalId: string): Promise<ElementDetails> {
    return this.client.element(modelId, globalId);
  }

  setGeoreference(modelId: string, g: ModelGeoreference): Promise<ModelPublic & { job: JobPublic | null }> {
    return this.client.json(`/api/models/${encodeURIComponent(modelId)}`, {
      method: 'PATCH',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ georeference: g }),
    });
  }

  job(id: string): Promise<JobPublic> {
    return this.client.json<JobPublic>(`/api/jobs/${encodeURIComponent(id)}`);
  }

  images(query: ImageQuery): Promise<Page<ImagePublic>> {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(query)) if (v !== undefined && v !== null && v !== '') q.set(k, String(v));
    if (!q.has('limit')) q.set('limit', String(PAGE_LIMIT));
    return this.client.json<Page<ImagePublic>>(`/api/images?${q}`);
  }

  /** Every photo matching the query, page by page (1,000 a request). */
  async allImages(query: ImageQuery, signal?: AbortSignal): Promise<ImagePublic[]> {
    const out: ImagePublic[] = [];
    for (let offset = 0; ; offset += PAGE_LIMIT) {
      if (signal?.aborted) throw signal.reason;
      const page = await this.images({ ...query, limit: PAGE_LIMIT, offset });
      out.push(...page.data);
      if (page.data.length < PAGE_LIMIT || out.length >= page.count) return out;
    }
  }

  image(id: string): Promise<ImagePublic> {
    return this.client.json<ImagePublic>(`/api/images/${encodeURIComponent(id)}`);
  }

  moveImage(id: string, sceneId: string | null): Promise<ImagePublic> {
    return this.client.json<ImagePublic>(`/api/images/${encodeURIComponent(id)}`, {
      method: 'PATCH', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ scene_id: sceneId }),
    });
  }

  /** Field sessions recorded at this scene (the AR page's logs), newest upload first. */
  async sessions(sceneId: string): Promise<SessionPublic[]> {
    return (await this.client.json<Page<SessionPublic>>(`/api/sessions?scene_id=${encodeURIComponent(sceneId)}`)).data;
  }

  /**
   * A platform file (a photo, a session log) as an object URL: the files need the token, so an
   * `<img src>` or a download link cannot fetch them itself.
   */
  async fileBlobUrl(url: string, signal?: AbortSignal): Promise<string> {
    let response: Response;
    try {
      // Platform URLs need the token; a lake's presigned URL carries its own signature.
      const own = new URL(url, location.href).origin === location.origin;
      response = await fetch(url, { headers: own ? this.headers() : {}, signal });
    } catch (error) {
      if (signal?.aborted) throw error;
      throw new PlatformError('the platform cannot be reached', null, true);
    }
    if (!response.ok) throw new PlatformError(`${response.status} ${response.statusText}`, response.status, false);
    return URL.createObjectURL(await response.blob());
  }

  /**
   * Uploads an IFC file into a scene (multipart, part `file`), reporting bytes sent. Resolves with
   * the model (202 new, 200 when the scene already holds the same file).
   */
  uploadModel(sceneId: string, file: File, fields: UploadFields, onProgress: (sent: number, total: number) => void,
    signal?: AbortSignal): Promise<UploadResult> {
    const form = new FormData();
    for (const [k, v] of Object.entries(fields)) if (v !== undefined && v !== null && v !== '') form.set(k, String(v));
    form.set('file', file, file.name);
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open('POST', `/api/scenes/${encodeURIComponent(sceneId)}/models`);
      for (const [k, v] of Object.entries(this.headers())) xhr.setRequestHeader(k, v);
      xhr.setRequestHeader('Accept', 'application/json');
      xhr.upload.onprogress = (e) => onProgress(e.loaded, e.lengthComputable ? e.total : file.size);
      xhr.onload = () => {
        let body: unknown = null;
        try {
          body = JSON.parse(xhr.responseText);
        } catch {
          body = null;
        }
        if (xhr.status >= 200 && xhr.status < 300) resolve(body as UploadResult);
        else reject(new PlatformError(errorDetail(body, `${xhr.status} ${xhr.statusText}`), xhr.status, false));
      };
      xhr.onerror = () => reject(new PlatformError('the platform cannot be reached', null, true));
      xhr.onabort = () => reject(signal?.reason ?? new DOMException('aborted', 'AbortError'));
      signal?.addEventListener('abort', () => xhr.abort(), { once: true });
      xhr.send(form);
    });
  }

  /**
   * Follows a job until it finishes: the `/api/jobs/{id}/events` stream, or polling every
   * `poll_ms` when the stream cannot be read. Resolves with the finished job (done or failed).
   */
  async followJob(id: string, onProgress: (job: JobPublic) => void, signal?: AbortSignal, poll_ms = 500): Promise<JobPublic> {
    try {
      const finished = await this.streamJob(id, onProgress, signal);
      if (finished) return finished;
    } catch (error) {
      if (signal?.aborted) throw error;
      if (error instanceof PlatformError && error.status !== null && error.status < 500) throw error;
    }
    for (;;) {
      if (signal?.aborted) throw signal.reason;
      const job = await this.job(id);
      onProgress(job);
      if (job.status === 'done' || job.status === 'failed') return job;
      await new Promise((r) => setTimeout(r, poll_ms));
    }
  }

  private async streamJob(id: string, onProgress: (job: JobPublic) => void, signal?: AbortSignal): Promise<JobPublic | null> {
    const response = await fetch(`/api/jobs/${encodeURIComponent(id)}/events`, {
      headers: { ...this.headers(), Accept: 'text/event-stream' }, signal,
    });
    if (!response.ok || !response.body) {
      throw new PlatformError(`${response.status} ${response.statusText}`, response.status, false);
    }
    const parser = new SseParser();
    const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
    try {
      for (;;) {
        const { value, done } = await reader.read();
        if (done) return null;
        for (const event of parser.feed(value)) {
          const job = JSON.parse(event.data) as JobPublic;
          if (event.event === 'progress') onProgress(job);
          else if (event.event === 'done' || event.event === 'failed') {
            onProgress(job);
            return job;
          }
        }
      }
    } finally {
      reader.releaseLock();
    }
  }
}

