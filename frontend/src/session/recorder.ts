/**
 * Records the AR page's session in the session-log format (write.ts): the receiver's raw values and
 * parsed fixes, the XR viewer poses, reference-space resets and photo captures, in IndexedDB
 * (database `campata-recordings`) in chunks of `chunkRecords` lines, so an hour at 60 Hz (some
 * 250,000 lines) never sits in the page's memory and survives a reload.
 *
 * Records come from several sources whose clocks are the same (the page's) but whose arrival order
 * is not quite the order of their times (a receiver value stamped just after a frame's time arrives
 * before that frame's callback): they wait in a buffer for `reorder_s` of record time and are
 * written sorted by time (stable: equal times keep their arrival order). One later than that is
 * counted in `late` and not written (the log must not go back in time).
 *
 * A recording stays on the device until `discard` (the page discards it once the platform has it);
 * the latest one's id is kept in localStorage, so it can be uploaded after a reload, and every kept
 * one is listed by `kept()` (store `recordings`: id, start, size, lines), so none is left behind.
 *
 * Size: an hour at 60 Hz with an NMEA receiver at 1 Hz is 42 MiB of log (262,800 records, measured
 * by e2e/ar/recorder.spec.ts). A recording stops at `maxBytes` (default 256 MiB, under the platform's
 * 512 MiB upload limit) and says so (`full`); the log up to there is whole. Before a recording
 * starts, the kept ones beyond `keepBytes` in all (default 1 GiB, room for `maxBytes` included) are
 * pruned oldest first, and `pruned` lists them: the device never fills up with old recordings.
 * Sizes are counted in characters of JSON text (bytes, as the log is ASCII). A chunk the device
 * refuses (its storage full) ends the recording whole at the last chunk written (`writeError`).
 */

import type { MetaRecord, SessionRecord } from './types.ts';
import { formatRecord } from './write.ts';

const DB_NAME = 'campata-recordings';
/** localStorage key of the latest recording's id, so it can still be uploaded after a reload. */
const LAST_KEY = 'campata.recording';
const CHUNKS = 'chunks';
/** One entry per recording: RecordingInfo. */
const RECORDINGS = 'recordings';

export interface RecordingInfo {
  id: string;
  /** When it started (ISO 8601), the order of pruning. */
  started: string;
  /** Characters of JSON Lines stored so far (bytes: the log is ASCII). */
  bytes: number;
  lines: number;
}

type Body = Exclude<SessionRecord, MetaRecord>;

function request<T>(req: IDBRequest<T>): Promise<T> {
  return new Promise((resolve, reject) => {
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

export interface RecorderOptions {
  /** Lines per IndexedDB chunk (default 4096). */
  chunkRecords?: number;
  /** Buffered records that trigger sorting and formatting (default 60: once a second at 60 Hz, so no frame pays for thousands). */
  settleEvery?: number;
  reorder_s?: number;
  /** A recording stops at this size, in characters (default 256 MiB). */
  maxBytes?: number;
  /** Called once when the running recording reaches `maxBytes`. */
  onFull?: () => void;
  /** Called once when the device refuses a chunk (storage full); the recording stops there. */
  onWriteFailed?: (why: string) => void;
  /** The kept recordings together are pruned, oldest first, to this size when one starts (default 1 GiB). */
  keepBytes?: number;
}

export class SessionRecorder {
  private id: string | null = null;
  private pending: Body[] = [];
  private chunk: string[] = [];
  private chunkNo = 0;
  private lastT = -Infinity;
  private maxT = -Infinity;
  private writes: Promise<void> = Promise.resolve();
  records = 0;
  late = 0;
  /** Characters of the running recording so far (settled records). */
  bytes = 0;
  /** The running recording reached `maxBytes` and takes no more records. */
  full = false;
  /** The recordings the last `start()` pruned to stay within `keepBytes`. */
  pruned: RecordingInfo[] = [];
  private info: RecordingInfo | null = null;
  private readonly chunkRecords: number;
  private readonly settleEvery: number;
  private readonly reorder_s: number;
  private readonly maxBytes: number;
  private readonly keepBytes: number;
  private readonly onFull: (() => void) | undefined;
  private readonly onWriteFailed: ((why: string) => void) | undefined;
  /** Why the device refused a chunk of the running recording, or null. */
  writeError: string | null = null;

  private constructor(private readonly db: IDBDatabase, options: RecorderOptions) {
    this.lastId = typeof localStorage === 'undefined' ? null : localStorage.getItem(LAST_KEY);
    this.chunkRecords = options.chunkRecords ?? 4096;
    this.settleEvery = options.settleEvery ?? 60;
    this.reorder_s = options.reorder_s ?? 1;
    this.maxBytes = options.maxBytes ?? 256 * 2 ** 20;
    this.keepBytes = options.keepBytes ?? 2 ** 30;
    this.onFull = options.onFull;
    this.onWriteFailed = options.onWriteFailed;
  }

  static async open(options: RecorderOptions = {}): Promise<SessionRecorder> {
    if (typeof indexedDB === 'undefined') throw new Error('this browser has no IndexedDB to record the session in');
    const req = indexedDB.open(DB_NAME, 2);
    req.onupgradeneeded = (event) => {
      const db = req.result;
      if (event.oldVersion < 1) db.createObjectStore(CHUNKS);
      if (event.oldVersion < 2) {
        // Version 1 kept chunks only: each of its recordings gets its entry from them.
        const recordings = db.createObjectStore(RECORDINGS, { keyPath: 'id' });
        if (event.oldVersion < 1) return;
        const found = new Map<string, RecordingInfo>();
        const cursor = req.transaction!.objectStore(CHUNKS).openCursor();
        cursor.onsuccess = () => {
          const c = cursor.result;
          if (!c) {
            for (const info of found.values()) recordings.put(info);
            return;
          }
          const id = String(c.key).split(':')[0]!;
          const text = String(c.value);
          const info = found.get(id) ?? { id, started: new Date(0).toISOString(), bytes: 0, lines: 0 };
          info.bytes += text.length;
          info.lines += text.split('\n').length - 1;
          found.set(id, info);
          c.continue();
        };
      }
    };
    const db = await request(req);
    db.onversionchange = () => db.close();
    return new SessionRecorder(db, options);
  }

  /** The recordings kept on this device, oldest first (the running one included). */
  async kept(): Promise<RecordingInfo[]> {
    await this.writes;
    return this.readKept();
  }

  private async readKept(): Promise<RecordingInfo[]> {
    const all = await request(this.db.transaction(RECORDINGS, 'readonly').objectStore(RECORDINGS).getAll()) as RecordingInfo[];
    return all.sort((a, b) => a.started.localeCompare(b.started));
  }

  /** The running recording's id, or null. */
  get current(): string | null {
    return this.id;
  }

  get recording(): boolean {
    return this.id !== null;
  }

  /** The latest recording's id (kept after `stop()` until the next `start()`), or null. */
  lastId: string | null = null;

  /**
   * Starts a new recording (the previous ones are kept until `discard`); first the oldest kept
   * ones beyond `keepBytes` (with room for this one's `maxBytes`) are pruned, into `pruned`.
   */
  start(meta: MetaRecord): Promise<RecordingInfo[]> {
    this.id = crypto.randomUUID();
    this.lastId = this.id;
    if (typeof localStorage !== 'undefined') localStorage.setItem(LAST_KEY, this.id);
    const first = formatRecord(meta);
    this.pending = [];
    this.chunk = [first];
    this.chunkNo = 0;
    this.lastT = this.maxT = -Infinity;
    this.records = 0;
    this.late = 0;
    this.bytes = first.length;
    this.full = false;
    this.writeError = null;
    this.pruned = [];
    const info: RecordingInfo = { id: this.id, started: new Date().toISOString(), bytes: 0, lines: 0 };
    this.info = info;
    const pruning = this.writes.then(async () => {
      const kept = await this.readKept();
      let total = kept.reduce((n, r) => n + r.bytes, 0) + this.maxBytes;
      for (const old of kept) {
        if (total <= this.keepBytes) break;
        await this.deleteRecording(old.id);
        this.pruned.push(old);
        total -= old.bytes;
      }
      await this.put(RECORDINGS, info);
      return this.pruned;
    });
    this.writes = pruning.then(() => undefined);
    return pruning;
  }

  /** One record (any order within `reorder_s`). Costs a push; sorting and writing happen in batches. */
  append(record: Body): void {
    if (!this.id || this.full) return;
    this.pending.push(record);
    if (record.t > this.maxT) this.maxT = record.t;
    if (this.pending.length >= this.settleEvery) this.settle(this.maxT - this.reorder_s);
  }

  /** Writes the buffered records with t <= until, sorted; flushes full chunks to IndexedDB. */
  private settle(until: number): void {
    const ready: Body[] = [];
    const keep: Body[] = [];
    for (const r of this.pending) (r.t <= until ? ready : keep).push(r);
    this.pending = keep;
    ready.sort((a, b) => a.t - b.t);
    for (const r of ready) {
      if (r.t < this.lastT) {
        this.late++;
        continue;
      }
      const line = formatRecord(r);
      if (this.bytes + line.length > this.maxBytes) {
        // Full: the log ends whole at the last record that fitted.
        this.full = true;
        this.pending = [];
        this.onFull?.();
        break;
      }
      this.chunk.push(line);
      this.bytes += line.length;
      this.lastT = r.t;
      this.records++;
      if (this.chunk.length >= this.chunkRecords) this.flushChunk();
    }
  }

  private flushChunk(): void {
    const info = this.info;
    if (!this.id || !info || this.chunk.length === 0) return;
    const key = `${this.id}:${String(this.chunkNo++).padStart(6, '0')}`;
    const text = this.chunk.join('');
    const lines = this.chunk.length;
    this.chunk = [];
    // The chunk and the recording's size in one transaction: the entry never counts a chunk that is not there.
    this.writes = this.writes.then(() => new Promise<void>((resolve, reject) => {
      if (this.writeError !== null) return resolve(); // stopped at an earlier failed chunk
      const tx = this.db.transaction([CHUNKS, RECORDINGS], 'readwrite');
      tx.objectStore(CHUNKS).put(text, key);
      tx.objectStore(RECORDINGS).put({ ...info, bytes: info.bytes + text.length, lines: info.lines + lines });
      tx.oncomplete = () => {
        info.bytes += text.length;
        info.lines += lines;
        resolve();
      };
      tx.onerror = () => reject(tx.error);
      tx.onabort = () => reject(tx.error ?? new Error('the chunk write was aborted'));
    })).catch((error: unknown) => {
      // The device refused the chunk (its storage is full): the recording ends whole at the last
      // chunk written, and takes no more records.
      this.writeError = error instanceof Error ? (error.message ? `${error.name}: ${error.message}` : error.name) : String(error);
      this.full = true;
      this.pending = [];
      this.chunk = [];
      this.onWriteFailed?.(this.writeError);
    });
  }

  private put(store: string, value: unknown): Promise<void> {
    const tx = this.db.transaction(store, 'readwrite');
    tx.objectStore(store).put(value);
    return new Promise<void>((resolve, reject) => {
      tx.oncomplete = () => resolve();
      tx.onerror = () => reject(tx.error);
    });
  }

  private deleteRecording(id: string): Promise<void> {
    const tx = this.db.transaction([CHUNKS, RECORDINGS], 'readwrite');
    tx.objectStore(CHUNKS).delete(IDBKeyRange.bound(`${id}:`, `${id}:\uffff`));
    tx.objectStore(RECORDINGS).delete(id);
    return new Promise<void>((resolve, reject) => {
      tx.oncomplete = () => resolve();
      tx.onerror = () => reject(tx.error);
    });
  }

  /** Ends the recording: everything buffered is written. */
  async stop(): Promise<void> {
    if (!this.id) return;
    this.settle(Infinity);
    this.flushChunk();
    this.id = null;
    this.info = null;
    await this.writes;
  }

  /** The whole log of recording `id` (default: the latest) as JSON Lines text. */
  async text(id: string | null = this.lastId): Promise<string> {
    if (!id) return '';
    if (id === this.id) {
      // A snapshot of a recording still running: what is settled so far.
      this.settle(this.maxT - this.reorder_s);
      this.flushChunk();
    }
    await this.writes;
    const range = IDBKeyRange.bound(`${id}:`, `${id}:\uffff`);
    const chunks = await request(this.db.transaction(CHUNKS, 'readonly').objectStore(CHUNKS).getAll(range)) as string[];
    return chunks.join('');
  }

  /** Deletes recording `id` (after the platform has it). */
  async discard(id: string): Promise<void> {
    if (id === this.lastId && !this.recording) {
      this.lastId = null;
      if (typeof localStorage !== 'undefined') localStorage.removeItem(LAST_KEY);
    }
    await this.writes;
    await this.deleteRecording(id);
  }
}
