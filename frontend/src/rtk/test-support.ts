/**
 * Test helpers for the RTK parsers (used by *.test.ts and e2e specs, never by the app): where the
 * shared sample logs are, and the independent reference decode by pyubx2/pynmeagps/pyrtcm
 * (oracle/reference_decode.py) run with the project's Python environment.
 */

import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const frontendDir = resolve(here, '../..');
const repoDir = resolve(frontendDir, '..');

/** The shared sample data folder: $CAMPATA_SHARED_DATA, else ../shared/data beside the repository. */
export function sharedDataDir(): string {
  return process.env.CAMPATA_SHARED_DATA ?? resolve(repoDir, '../shared/data');
}

export function gnssLog(relativePath: string): Uint8Array {
  return new Uint8Array(readFileSync(resolve(sharedDataDir(), 'gnss', relativePath)));
}

export function gnssLogPath(relativePath: string): string {
  return resolve(sharedDataDir(), 'gnss', relativePath);
}

export interface ReferencePvt {
  iTOW: number; lat: number; lon: number; height_mm: number; hMSL_mm: number;
  hAcc_mm: number; vAcc_mm: number; fixType: number; carrSoln: number; gnssFixOK: number; numSV: number;
}
export interface ReferenceHppos { iTOW: number; lat: number; lon: number; height_mm: number; hMSL_mm: number; hAcc_mm: number; vAcc_mm: number }
export interface ReferenceGga { talker: string; time: string; lat: number | null; lon: number | null; quality: number; alt: number | null; sep: number | null; numSV: number | null }
export interface ReferenceGst { time: string; stdLat: number | null; stdLong: number | null; stdAlt: number | null }
export interface ReferenceDecode {
  pvt: ReferencePvt[]; hppos: ReferenceHppos[]; gga: ReferenceGga[]; gst: ReferenceGst[];
  counts: { ubx: number; nmea: number; rtcm: number };
  /** [offset, length] of every accepted frame in the file. */
  frames: [number, number][];
}

export function pythonExecutable(): string {
  const venv = resolve(repoDir, '.venv/bin/python');
  return existsSync(venv) ? venv : 'python3';
}

/** pyubx2's decode of a shared log (see oracle/reference_decode.py). */
export function referenceDecode(relativePath: string): ReferenceDecode {
  const script = resolve(here, 'oracle/reference_decode.py');
  const text = execFileSync(pythonExecutable(), [script, gnssLogPath(relativePath)], { encoding: 'utf8', maxBuffer: 64 << 20 });
  return JSON.parse(text) as ReferenceDecode;
}

/** gpsd's expected TPV reports for a gpsd test log (the .chk file beside it). */
export interface GpsdTpv { status?: number; mode: number; time?: string; lat?: number; lon?: number; altHAE?: number; altMSL?: number; eph?: number; epv?: number }

export function gpsdTpvs(logName: string): GpsdTpv[] {
  const text = readFileSync(gnssLogPath(`gpsd-testlogs/${logName}.chk`), 'utf8');
  const out: GpsdTpv[] = [];
  for (const line of text.split('\n')) {
    if (!line.startsWith('{"class":"TPV"')) continue;
    out.push(JSON.parse(line) as GpsdTpv);
  }
  return out;
}

/** Splits bytes into chunks at the given cut points (sorted, deduplicated, within range). */
export function splitAt(bytes: Uint8Array, cuts: number[]): Uint8Array[] {
  const points = [...new Set(cuts.filter((c) => c > 0 && c < bytes.length))].sort((a, b) => a - b);
  const chunks: Uint8Array[] = [];
  let last = 0;
  for (const p of points) {
    chunks.push(bytes.subarray(last, p));
    last = p;
  }
  chunks.push(bytes.subarray(last));
  return chunks;
}

export function concatBytes(parts: Uint8Array[]): Uint8Array {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let offset = 0;
  for (const p of parts) {
    out.set(p, offset);
    offset += p.length;
  }
  return out;
}

export const ascii = (text: string): Uint8Array => new TextEncoder().encode(text);
