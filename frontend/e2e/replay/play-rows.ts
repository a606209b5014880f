/**
 * The rows the harness sends the in-page runtime's `play`: a stretch of session records as flat
 * number arrays, cheap to pass over DevTools. Each row is [kind, t_s, ...]; an XR row goes on with
 * the viewer position (x, y, z), orientation (x, y, z, w) and 1 while tracking is lost, else 0; a
 * receiver row with the record's length in bytes (the bytes go to the emulated receiver, not here).
 */

import type { BleRecord, SessionRecord } from '../../src/session/types.ts';

export const PLAY_XR = 0, PLAY_BLE = 1, PLAY_RESET = 2;

/** The row of an `xr`, `ble` or `reset` record. */
export function playRow(r: SessionRecord): number[] | null {
  if (r.type === 'xr') {
    const p = r.position, q = r.orientation;
    return [PLAY_XR, r.t, p.x, p.y, p.z, q.x, q.y, q.z, q.w, r.emulated_position ? 1 : 0];
  }
  if (r.type === 'ble') return [PLAY_BLE, r.t, recordBytes(r).length];
  if (r.type === 'reset') return [PLAY_RESET, r.t];
  return null;
}

export function recordBytes(r: BleRecord): Uint8Array {
  return new Uint8Array(Buffer.from(r.data, 'base64'));
}

/** The longest attribute value a read returns (Bluetooth Core 5.4, Vol 3, Part F, 3.2.9). */
export const MAX_ATTRIBUTE_BYTES = 512;

/**
 * The receiver records' bytes as the values of successive reads: consecutive records joined while
 * they fit one attribute value (a longer record is a value of its own).
 */
export function readValues(records: readonly SessionRecord[]): Uint8Array[] {
  const values: Uint8Array[] = [];
  let parts: Uint8Array[] = [], size = 0;
  const close = (): void => {
    if (!parts.length) return;
    const value = new Uint8Array(size);
    let at = 0;
    for (const p of parts) { value.set(p, at); at += p.length; }
    values.push(value);
    parts = [];
    size = 0;
  };
  for (const r of records) {
    if (r.type !== 'ble') continue;
    const bytes = recordBytes(r);
    if (size + bytes.length > MAX_ATTRIBUTE_BYTES) close();
    parts.push(bytes);
    size += bytes.length;
  }
  close();
  return values;
}
