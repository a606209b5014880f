/**
 * The platform's REST API as the pages use it: signing in (a person's name and password give an
 * HttpOnly session cookie, sent by the browser itself; the page sends back the session's CSRF token,
 * from the `campata_csrf` cookie, as `X-CSRF-Token`), or an API token kept in localStorage for the
 * next visit (programs, the replay harness: it wins over the cookie), the signed-in user, nearby
 * models, a model, an element's details, a model's georeference revisions and field corrections.
 * Errors are a
 * `PlatformError` with the platform's own message (`{"detail": ...}`), its status, and whether the
 * platform could be reached at all (`offline`), so a page can fall back to what it has cached.
 */

import type { ModelGeoreference } from '../xr/placement.ts';

export interface UserPublic {
  name: string;
  /** 'admin' for a platform admin, else the highest role held in an organisation; null in none. */
  role: string | null;
  memberships?: { organisation: string; role: string }[];
}

export interface ModelPublic {
  id: string;
  scene_id: string;
  name: string;
  filename: string;
  sha256: string;
  size_bytes: number;
  status: string;
  message: string | null;
  ifc_schema: string | null;
  element_count: number | null;
  georeference: (ModelGeoreference & { source: string; crs: string | null }) | null;
  extent: { min_lat: number; min_lon: number; max_lat: number; max_lon: number } | null;
}

export interface NearbyModel { model: ModelPublic; distance_m: number }

export interface ElementDetails {
  global_id: string;
  ifc_class: string;
  name: string | null;
  [field: string]: unknown;
}

/** A revision of a model's georeference (GET /api/models/{id}/georeference/revisions). */
export interface GeoreferenceRevision {
  number: number;
  kind: 'correction' | 'revert';
  author: string;
  created_at: string;
  georeference: ModelGeoreference;
  previous: ModelGeoreference;
  height_offset_m: number;
  yaw_offset_deg: number;
  registration: Record<string, unknown>;
  reverts: number | null;
  reverted_by: number | null;
}

export interface CorrectionCreate {
  height_offset_m: number;
  yaw_offset_deg: number;
  registration: Record<string, unknown>;
  expected_revision: number;
}

export interface RevisionCreated { revision: GeoreferenceRevision; model: ModelPublic; job: { id: string; status: string } | null }

export class PlatformError extends Error {
  constructor(message: string, readonly status: number | null, readonly offline: boolean) {
    super(message);
    this.name = 'PlatformError';
  }
}

const TOKEN_KEY = 'campata.token';
export const CSRF_COOKIE = 'campata_csrf';
export const CSRF_HEADER = 'X-CSRF-Token';

/** The CSRF token of this browser's session, from its (readable) cookie; null when not signed in. */
export function csrfToken(cookies: string | null = typeof document === 'undefined' ? null : document.cookie): string | null {
  for (const part of (cookies ?? '').split(';')) {
    const [name, ...value] = part.trim().split('=');
    if (name === CSRF_COOKIE && value.length) return decodeURIComponent(value.join('='));
  }
  return null;
}

/** The platform's message from an error answer (`{"detail": ...}`, FastAPI's validation list joined), or `fallback`. */
export function errorDetail(body: unknown, fallback: string): string {
  if (body && typeof body === 'object' && 'detail' in body) {
    const detail = (body as { detail: unknown }).detail;
    if (typeof detail === 'string') return detail;
    if (Array.isArray(detail)) return detail.map((d) => (d && typeof d === 'object' && 'msg' in d ? String(d.msg) : String(d))).join('; ');
  }
  return fallback;
}

export class PlatformClient {
  private token: string | null;

  constructor(private readonly base = '', private readonly storage: Storage | null = typeof localStorage === 'undefined' ? null : localStorage) {
    this.token = storage?.getItem(TOKEN_KEY) ?? null;
  }

  /** A kept API token, or a session cookie (as far as the page can tell: `me()` confirms it). */
  get signedIn(): boolean {
    return this.token !== null || csrfToken() !== null;
  }

  /** Whether an API token is kept (rather than a session cookie). */
  get hasToken(): boolean {
    return this.token !== null;
  }

  /** Signs a person in: the platform sets the session cookie; a kept token is forgotten. */
  async signIn(name: string, password: string): Promise<UserPublic> {
    this.setToken(null);
    const answer = await this.json<{ user: UserPublic }>('/api/auth/session', {
      method: 'POST', body: JSON.stringify({ name, password }), headers: { 'Content-Type': 'application/json' },
    });
    return answer.user;
  }

  /** Forgets the token and ends the browser's session on the platform (offline: the cookie stays until it expires). */
  async signOut(): Promise<void> {
    this.setToken(null);
    if (csrfToken() === null) return;
    try {
      await this.json('/api/auth/session', { method: 'DELETE' });
    } catch (error) {
      if (!(error instanceof PlatformError) || error.status !== 401) throw error;
    }
  }

  /** Keeps the token for the next visit. */
  setToken(token: string | null): void {
    this.token = token && token.trim() ? token.trim() : null;
    if (this.token) this.storage?.setItem(TOKEN_KEY, this.token);
    else this.storage?.removeItem(TOKEN_KEY);
  }

  /** The credentials of every request: the API token, else the session's CSRF token (the cookie goes by itself). */
  headers(): Record<string, string> {
    if (this.token) return { Authorization: `Bearer ${this.token}` };
    const csrf = csrfToken();
    return csrf ? { [CSRF_HEADER]: csrf } : {};
  }

  async json<T>(path: string, init: RequestInit = {}): Promise<T> {
    let response: Response;
    try {
      response = await fetch(this.base + path, { ...init, headers: { Accept: 'application/json', ...this.headers(), ...(init.headers ?? {}) } });
    } catch (error) {
      throw new PlatformError(`the platform cannot be reached (${error instanceof Error ? error.message : String(error)})`, null, true);
    }
    let body: unknown = null;
    try {
      body = await response.json();
    } catch {
      body = null;
    }
    if (!response.ok) throw new PlatformError(errorDetail(body, `${response.status} ${response.statusText}`), response.status, false);
    return body as T;
  }

  me(): Promise<UserPublic> {
    return this.json<UserPublic>('/api/users/me');
  }

  async nearby(lat: number, lon: number, radius_m: number): Promise<NearbyModel[]> {
    const q = new URLSearchParams({ lat: String(lat), lon: String(lon), radius_m: String(radius_m) });
    return (await this.json<{ data: NearbyModel[] }>(`/api/models/nearby?${q}`)).data;
  }

  model(id: string): Promise<ModelPublic> {
    return this.json<ModelPublic>(`/api/models/${encodeURIComponent(id)}`);
  }

  /** The model's georeference revisions, newest first. */
  async georeferenceRevisions(modelId: string): Promise<GeoreferenceRevision[]> {
    return (await this.json<{ data: GeoreferenceRevision[] }>(`/api/models/${encodeURIComponent(modelId)}/georeference/revisions`)).data;
  }

  /** A field correction of the model's georeference (inspector), against the latest revision the page knows. */
  correctGeoreference(modelId: string, body: CorrectionCreate): Promise<RevisionCreated> {
    return this.json<RevisionCreated>(`/api/models/${encodeURIComponent(modelId)}/georeference/corrections`, {
      method: 'POST', body: JSON.stringify(body), headers: { 'Content-Type': 'application/json' },
    });
  }

  /** Reverts the correction in force (manager). */
  revertGeoreference(modelId: string, revision: number, expectedRevision: number): Promise<RevisionCreated> {
    return this.json<RevisionCreated>(`/api/models/${encodeURIComponent(modelId)}/georeference/revisions/${revision}/revert`, {
      method: 'POST', body: JSON.stringify({ expected_revision: expectedRevision }), headers: { 'Content-Type': 'application/json' },
    });
  }

  /** Uploads a recorded session log (JSON Lines); the platform names it by its SHA-256. */
  uploadSession(log: string): Promise<{ id: string; duration_s: number; records: Record<string, number> }> {
    return this.json('/api/sessions', { method: 'POST', body: log, headers: { 'Content-Type': 'application/jsonl' } });
  }

  element(modelId: string, globalId: string): Promise<ElementDetails> {
    return this.json<ElementDetails>(`/api/models/${encodeURIComponent(modelId)}/elements/${encodeURIComponent(globalId)}`);
  }
}
