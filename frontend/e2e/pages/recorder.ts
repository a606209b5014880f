/**
 * Test page for the AR page's session recorder (src/session/recorder.ts) in a real browser's
 * IndexedDB: `window.campataRecorder.record(walk, repeats, options)` records a walk's records
 * `repeats` times back to back (each copy later by the walk's length, as one long session), at the
 * pace of the page's frames, and reads the log back: its size, its lines by type, whether its times
 * never go back, the recordings kept and pruned, and the browser's storage estimate.
 */

import { SessionRecorder, type RecorderOptions } from '../../src/session/recorder.ts';
import type { MetaRecord, SessionRecord } from '../../src/session/types.ts';
import { newMeta } from '../../src/session/write.ts';

type Body = Exclude<SessionRecord, MetaRecord>;

async function record(walk: Body[], repeats: number, options: RecorderOptions = {}) {
  let fullCalls = 0;
  const writeFailures: string[] = [];
  const recorder = await SessionRecorder.open({ ...options, onFull: () => { fullCalls++; }, onWriteFailed: (why) => writeFailures.push(why) });
  const span = walk[walk.length - 1]!.t - walk[0]!.t + 1 / 60;
  const started = performance.now();
  const pruned = await recorder.start(newMeta('device', { created: new Date().toISOString(), device: { userAgent: navigator.userAgent } }));
  for (let k = 0; k < repeats; k++) {
    for (const r of walk) recorder.append({ ...r, t: r.t + k * span });
    // A minute of records at a time, then the event loop runs (IndexedDB writes, as between frames).
    await new Promise((resolve) => setTimeout(resolve, 0));
  }
  const id = recorder.current!;
  await recorder.stop();
  const recorded_s = (performance.now() - started) / 1000;
  const text = await recorder.text(id);
  const lines = text.split('\n');
  if (lines[lines.length - 1] === '') lines.pop();
  const counts: Record<string, number> = {};
  let lastT = -Infinity, backwards = 0;
  for (const line of lines.slice(1)) {
    const r = JSON.parse(line) as Body;
    counts[r.type] = (counts[r.type] ?? 0) + 1;
    if (r.t < lastT) backwards++;
    lastT = r.t;
  }
  const kept = await recorder.kept();
  const estimate = await navigator.storage?.estimate?.();
  return {
    id, chars: text.length, lines: lines.length, first: JSON.parse(lines[0]!).type as string, counts, lastT, backwards,
    records: recorder.records, late: recorder.late, bytes: recorder.bytes, full: recorder.full, fullCalls, recorded_s, writeFailures,
    pruned: pruned.map((p) => p.id), kept: kept.map((k) => ({ id: k.id, bytes: k.bytes, lines: k.lines })),
    usage_bytes: estimate?.usage ?? null, quota_bytes: estimate?.quota ?? null,
  };
}

/** A recording as version 1 of the database kept it (chunks only), then the recorder opened on it. */
async function fromVersion1(chunks: string[]) {
  const db = await new Promise<IDBDatabase>((resolve, reject) => {
    const req = indexedDB.open('campata-recordings', 1);
    req.onupgradeneeded = () => req.result.createObjectStore('chunks');
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
  const id = crypto.randomUUID();
  await new Promise<void>((resolve, reject) => {
    const tx = db.transaction('chunks', 'readwrite');
    chunks.forEach((text, k) => tx.objectStore('chunks').put(text, `${id}:${String(k).padStart(6, '0')}`));
    tx.oncomplete = () => resolve();
    tx.onerror = () => reject(tx.error);
  });
  db.close();
  const recorder = await SessionRecorder.open();
  return { id, kept: await recorder.kept(), text: await recorder.text(id) };
}

(window as unknown as { campataRecorder: { record: typeof record; fromVersion1: typeof fromVersion1 } }).campataRecorder = { record, fromVersion1 };
