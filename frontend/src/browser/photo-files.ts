/**
 * The photos' image files as the pages show them: fetched with the token (an `<img src>` cannot
 * send it), kept as object URLs so that a thumbnail shown in the gallery, on a quad and in the
 * overlay is fetched once, and given back in `dispose()`. Thumbnails first; the web rendition
 * only for a photo a person opens.
 */

import type { BrowserApi, ImagePublic } from './api.ts';

export type PhotoFileKind = 'thumbnail' | 'web' | 'original';

export class PhotoFiles {
  private readonly urls = new Map<string, Promise<string>>();

  constructor(private readonly api: BrowserApi, private readonly photo: (id: string) => ImagePublic | undefined) {}

  /** An object URL of the photo's file. */
  url(id: string, kind: PhotoFileKind, signal?: AbortSignal): Promise<string> {
    const key = `${kind}:${id}`;
    let found = this.urls.get(key);
    if (!found) {
      const rec = this.photo(id);
      if (!rec) return Promise.reject(new Error(`unknown photo ${id}`));
      found = this.api.fileBlobUrl(rec.urls[kind], signal);
      found.catch(() => this.urls.delete(key));
      this.urls.set(key, found);
    }
    return found;
  }

  /** The decoded image (for a texture). */
  async image(id: string, kind: PhotoFileKind, signal?: AbortSignal): Promise<HTMLImageElement> {
    const img = new Image();
    img.src = await this.url(id, kind, signal);
    await img.decode();
    return img;
  }

  /** Sets an `<img>` to the thumbnail when it scrolls into view (galleries of many photos). */
  lazy(img: HTMLImageElement, id: string, kind: PhotoFileKind = 'thumbnail'): void {
    const load = () => void this.url(id, kind).then((u) => { img.src = u; }).catch(() => img.classList.add('missing'));
    if (typeof IntersectionObserver === 'undefined') return load();
    const io = new IntersectionObserver((entries) => {
      if (entries.some((e) => e.isIntersecting)) {
        io.disconnect();
        load();
      }
    });
    io.observe(img);
  }

  dispose(): void {
    for (const p of this.urls.values()) void p.then((u) => URL.revokeObjectURL(u)).catch(() => undefined);
    this.urls.clear();
  }
}
