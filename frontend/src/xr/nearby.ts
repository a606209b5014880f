/**
 * Which models the AR page shows: those within S_max of the inspector (the paper's proximity
 * range, Section 4; 200 m by default), asked of the platform at the first fix, again after 25 m
 * walked or 30 s (on the fixes' own clock), loading what came into range and unloading what left.
 *
 * Offline, the models this device has seen are remembered (their records, in localStorage; their
 * geometry is in the loader's IndexedDB cache) and the range is decided here from their extents.
 */

import { geodesicDistance_m } from '../geo/index.ts';
import { PlatformError, type ModelPublic, type NearbyModel } from '../api/platform.ts';
import { backgroundWork } from './background-work.ts';

export const S_MAX_M = 200;
export const REQUERY_DISTANCE_M = 25;
export const REQUERY_INTERVAL_S = 30;

export interface NearbyChange {
  /** Models now in range, nearest first. */
  inRange: NearbyModel[];
  load: ModelPublic[];
  unload: string[];
  /** The platform could not be asked: the range came from the remembered models. */
  offline: boolean;
}

export interface NearbyOptions {
  query: (lat: number, lon: number, radius_m: number) => Promise<NearbyModel[]>;
  memory?: ModelMemory;
  radius_m?: number;
}

/** Model records this device has shown, for offline use. */
export class ModelMemory {
  private static readonly KEY = 'campata.models';
  constructor(private readonly storage: Storage | null = typeof localStorage === 'undefined' ? null : localStorage) {}

  all(): ModelPublic[] {
    try {
      const raw = this.storage?.getItem(ModelMemory.KEY);
      const parsed: unknown = raw ? JSON.parse(raw) : [];
      return Array.isArray(parsed) ? (parsed as ModelPublic[]).filter((m) => m && typeof m.id === 'string' && m.georeference) : [];
    } catch {
      return [];
    }
  }

  remember(models: readonly ModelPublic[]): void {
    const byId = new Map(this.all().map((m) => [m.id, m]));
    for (const m of models) byId.set(m.id, m);
    try {
      this.storage?.setItem(ModelMemory.KEY, JSON.stringify([...byId.values()]));
    } catch {
      // Storage full or disabled: offline use just knows fewer models.
    }
  }
}

/** Geodesic distance from a point to a model's extent (0 inside), metres. */
export function distanceToExtent_m(lat: number, lon: number, m: ModelPublic): number {
  const e = m.extent;
  if (!e) {
    const g = m.georeference!;
    return geodesicDistance_m(lat, lon, g.latitude_deg, g.longitude_deg);
  }
  const clampedLat = Math.min(Math.max(lat, e.min_lat), e.max_lat);
  const clampedLon = e.min_lon <= e.max_lon ? Math.min(Math.max(lon, e.min_lon), e.max_lon) : lon;
  return clampedLat === lat && clampedLon === lon ? 0 : geodesicDistance_m(lat, lon, clampedLat, clampedLon);
}

/**
 * Whether a model can be shown: georeferenced and parsed. A model the platform is processing again
 * (queued or parsing after a georeference correction) keeps its file, its georeference in force
 * and its extent meanwhile, so it stays on the screen; one never parsed (no extent yet) does not.
 */
export function showable(m: ModelPublic): boolean {
  if (!m.georeference) return false;
  return m.status === 'ready' || ((m.status === 'queued' || m.status === 'parsing') && m.extent !== null);
}

export class NearbyModels {
  radius_m: number;
  private last: { lat: number; lon: number; t: number } | null = null;
  private shown = new Map<string, ModelPublic>();
  private inFlight = false;

  constructor(private readonly options: NearbyOptions) {
    this.radius_m = options.radius_m ?? S_MAX_M;
  }

  /** Whether a fix at (lat, lon, t) calls for a new query. */
  due(lat: number, lon: number, t: number): boolean {
    if (this.inFlight) return false;
    if (!this.last) return true;
    return t - this.last.t >= REQUERY_INTERVAL_S || geodesicDistance_m(this.last.lat, this.last.lon, lat, lon) >= REQUERY_DISTANCE_M;
  }

  /** Forget the last query (the range changed): the next fix asks again. */
  invalidate(): void {
    this.last = null;
  }

  /** Asks for the models around (lat, lon) and says what to load and unload. */
  async update(lat: number, lon: number, t: number): Promise<NearbyChange> {
    this.inFlight = true;
    this.last = { lat, lon, t };
    let inRange: NearbyModel[];
    let offline = false;
    try {
      inRange = (await backgroundWork(this.options.query(lat, lon, this.radius_m))).filter((n) => showable(n.model));
      this.options.memory?.remember(inRange.map((n) => n.model));
    } catch (error) {
      if (!(error instanceof PlatformError && error.offline)) throw error;
      offline = true;
      inRange = (this.options.memory?.all() ?? [])
        .map((model) => ({ model, distance_m: distanceToExtent_m(lat, lon, model) }))
        .filter((n) => n.distance_m <= this.radius_m)
        .sort((a, b) => a.distance_m - b.distance_m);
    } finally {
      this.inFlight = false;
    }
    const now = new Map(inRange.map((n) => [n.model.id, n.model]));
    const load = [...now.values()].filter((m) => !this.shown.has(m.id) || this.shown.get(m.id)!.sha256 !== m.sha256);
    const unload = [...this.shown.keys()].filter((id) => !now.has(id) || now.get(id)!.sha256 !== this.shown.get(id)!.sha256);
    this.shown = now;
    return { inRange, load, unload, offline };
  }
}
