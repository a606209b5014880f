/**
 * The models the page shows, kept in step with the nearby range: each model that came into range
 * is loaded through the `bim/` loader (progress reported per model), added to the holograms with
 * its georeference, and each that left the range is unloaded (its GPU buffers freed). A load that
 * is overtaken (the model left the range while loading) is aborted.
 */

import { ModelLoader, type LoadProgress } from '../bim/index.ts';
import type { ModelPublic } from '../api/platform.ts';
import { say } from '../ui/text.ts';
import type { ModelsState } from './hud.ts';
import type { Holograms } from './holograms.ts';
import type { NearbyChange } from './nearby.ts';
import { backgroundWork } from './background-work.ts';

/** Marked (User Timing) when a model joins the holograms; the benchmark measures from the first fix. */
export const MODEL_SHOWN_MARK = 'campata:model-shown';
/** Marked by the page at the first fix of the receiver. */
export const FIRST_FIX_MARK = 'campata:first-fix';

export class ShownModels {
  private readonly loading = new Map<string, { model: ModelPublic; abort: AbortController; progress: LoadProgress | null }>();
  private readonly failed = new Map<string, string>();
  private inRange = 0;
  private offline = false;

  constructor(
    private readonly loader: ModelLoader,
    private readonly holograms: Holograms,
    private readonly onChange: (state: ModelsState) => void,
    /** After a model was added (e.g. to place it at once). */
    private readonly onAdded: (id: string) => void = () => undefined,
  ) {}

  state(): ModelsState {
    return {
      shown: this.holograms.size,
      inRange: this.inRange,
      loading: [...this.loading.values()].map((l) => say.modelProgress(l.model.name, l.progress?.stage ?? 'download', l.progress?.fraction ?? null)),
      failed: [...this.failed.values()],
      offline: this.offline,
    };
  }

  /** Whether the model is shown or on its way. */
  has(id: string): boolean {
    return this.holograms.get(id) !== undefined || this.loading.has(id);
  }

  apply(change: NearbyChange): Promise<void> {
    this.inRange = change.inRange.length;
    this.offline = change.offline;
    for (const id of change.unload) {
      this.loading.get(id)?.abort.abort();
      this.loading.delete(id);
      this.holograms.remove(id);
      this.failed.delete(id);
    }
    for (const { model } of change.inRange) {
      if (model.georeference) this.holograms.setGeoreference(model.id, model.georeference);
    }
    const loads = change.load.filter((m) => !this.has(m.id)).map((m) => this.load(m));
    this.onChange(this.state());
    return Promise.all(loads).then(() => undefined);
  }

  private async load(model: ModelPublic): Promise<void> {
    const abort = new AbortController();
    const entry = { model, abort, progress: null as LoadProgress | null };
    this.loading.set(model.id, entry);
    this.failed.delete(model.id);
    try {
      const loaded = await backgroundWork(this.loader.load(
        { id: model.id, sha256: model.sha256, size_bytes: model.size_bytes, name: model.name },
        { signal: abort.signal, onProgress: (p) => { entry.progress = p; this.onChange(this.state()); } },
      ));
      if (abort.signal.aborted || this.loading.get(model.id) !== entry) {
        loaded.dispose();
        return;
      }
      this.holograms.add(loaded, model.georeference!);
      performance.mark(MODEL_SHOWN_MARK, { detail: { id: model.id } });
      this.onAdded(model.id);
    } catch (error) {
      if (!abort.signal.aborted) this.failed.set(model.id, say.modelFailed(model.name, error instanceof Error ? error.message : String(error)));
    } finally {
      if (this.loading.get(model.id) === entry) this.loading.delete(model.id);
      this.onChange(this.state());
    }
  }

  dispose(): void {
    for (const l of this.loading.values()) l.abort.abort();
    this.loading.clear();
    this.holograms.dispose();
  }
}
