/**
 * The field sessions recorded at a scene (the AR page's session logs, `GET /api/sessions?scene_id`),
 * newest upload first: when each was recorded, by whom, how long, with which receiver and device,
 * and a link that downloads the log byte for byte, to replay it with `campata-replay` or the page
 * harness. The log needs the token, so the link's click fetches it and saves it from an object URL.
 */

import type { BrowserApi, SessionPublic } from './api.ts';
import { errorText, h, tell } from './dom.ts';
import { say, t } from './text.ts';

/** How long a downloaded log's object URL is kept for the browser to save it. */
const OBJECT_URL_KEEP_MS = 10_000;

export class SessionList {
  readonly element: HTMLElement;
  private readonly list: HTMLUListElement;
  private readonly status: HTMLElement;
  private readonly timers = new Set<ReturnType<typeof setTimeout>>();
  private readonly objectUrls = new Set<string>();

  constructor(private readonly api: BrowserApi, private readonly sceneId: string) {
    this.list = h('ul', { className: 'session-list', attrs: { 'data-role': 'sessions' } });
    this.status = h('p', { className: 'status meta', attrs: { role: 'status' } });
    this.element = h('div', { className: 'sessions' }, [this.status, this.list]);
  }

  async load(): Promise<void> {
    tell(this.status, '…');
    try {
      const sessions = await this.api.sessions(this.sceneId);
      tell(this.status, sessions.length === 0 ? say.sessionsNone : '');
      this.list.replaceChildren(...sessions.map((s) => this.row(s)));
    } catch (error) {
      tell(this.status, errorText(error), true);
    }
  }

  private row(s: SessionPublic): HTMLLIElement {
    const filename = `session-${s.id.slice(0, 12)}.jsonl`;
    const link = h('a', {
      className: 'button', text: say.sessionDownload(s.size_bytes),
      attrs: { href: s.url, download: filename, 'data-action': 'download' },
    });
    const problem = h('span', { className: 'meta error' });
    link.addEventListener('click', (event) => {
      // The object URL set below: the browser saves it.
      if (link.href.startsWith('blob:')) return;
      event.preventDefault();
      void this.download(s, link, problem);
    });
    const userAgent = typeof s.device?.userAgent === 'string' ? s.device.userAgent : null;
    return h('li', { dataset: { sessionId: s.id } }, [
      h('strong', { text: say.dateTime(s.created ?? s.uploaded_at), dataset: { field: 'when' } }),
      h('div', { text: say.sessionBy(s.author, s.duration_s), dataset: { field: 'who' } }),
      h('div', { className: 'meta', text: say.sessionReceiver(s.receiver), dataset: { field: 'receiver' } }),
      h('div', { className: 'meta session-device', text: userAgent ?? t('view.sessions.noDevice'), attrs: userAgent ? { title: userAgent } : {}, dataset: { field: 'device' } }),
      h('div', { className: 'meta', text: say.sessionRecords(s.records), dataset: { field: 'records' } }),
      h('div', {}, [link, problem]),
    ]);
  }

  private async download(s: SessionPublic, link: HTMLAnchorElement, problem: HTMLElement): Promise<void> {
    tell(problem, '');
    try {
      const url = await this.api.fileBlobUrl(s.url);
      this.objectUrls.add(url);
      link.href = url;
      link.click();
      const timer = setTimeout(() => {
        this.timers.delete(timer);
        link.href = s.url;
        URL.revokeObjectURL(url);
        this.objectUrls.delete(url);
      }, OBJECT_URL_KEEP_MS);
      this.timers.add(timer);
    } catch (error) {
      tell(problem, errorText(error), true);
    }
  }

  dispose(): void {
    for (const timer of this.timers) clearTimeout(timer);
    for (const url of this.objectUrls) URL.revokeObjectURL(url);
    this.timers.clear();
    this.objectUrls.clear();
  }
}
