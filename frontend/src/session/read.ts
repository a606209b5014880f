/**
 * Reading session logs (JSON Lines, version 1): parse each line, validate it against the record
 * shapes of session-log.schema.json, and hand back typed records.
 *
 * Guarantees: a line that is not JSON raises `SessionParseError` naming its line number (nothing is
 * guessed); a line that is JSON but not a valid record is skipped and reported in `invalid` with its
 * line number and the reason, so a replay can go on and say how many it dropped. Pure: no I/O.
 */
import type { FixType, SessionRecord, MetaRecord } from './types.ts';
import { SESSION_FORMAT, SESSION_VERSION } from './types.ts';

/** A line of the log is not JSON (or the log has no meta line). */
export class SessionParseError extends Error {
  constructor(
    message: string,
    readonly line: number,
  ) {
    super(line > 0 ? `line ${line}: ${message}` : message);
    this.name = 'SessionParseError';
  }
}

export interface InvalidLine {
  line: number;
  reason: string;
}

export interface ParsedSession {
  meta: MetaRecord | null;
  records: SessionRecord[];
  invalid: InvalidLine[];
}

const FIX_TYPES: ReadonlySet<string> = new Set<FixType>(['none', 'single', 'dgps', 'float', 'fixed', 'dead-reckoning']);

type Obj = Record<string, unknown>;

function isObj(v: unknown): v is Obj {
  return typeof v === 'object' && v !== null && !Array.isArray(v);
}
function isNum(v: unknown): v is number {
  return typeof v === 'number' && Number.isFinite(v);
}
function onlyKeys(o: Obj, allowed: readonly string[]): string | null {
  for (const k of Object.keys(o)) if (!allowed.includes(k)) return `unexpected property "${k}"`;
  return null;
}
function checkVec3(v: unknown, name: string): string | null {
  if (!isObj(v)) return `${name} must be an object`;
  for (const k of ['x', 'y', 'z']) if (!isNum(v[k])) return `${name}.${k} must be a finite number`;
  return onlyKeys(v, ['x', 'y', 'z']);
}
function checkQuat(v: unknown, name: string): string | null {
  if (!isObj(v)) return `${name} must be an object`;
  for (const k of ['x', 'y', 'z', 'w']) if (!isNum(v[k])) return `${name}.${k} must be a finite number`;
  const n = Math.hypot(v.x as number, v.y as number, v.z as number, v.w as number);
  if (n < 1e-6) return `${name} is a zero quaternion`;
  return onlyKeys(v, ['x', 'y', 'z', 'w']);
}
function checkT(o: Obj): string | null {
  if (!isNum(o.t) || o.t < 0) return 't must be a finite number >= 0';
  return null;
}
function nullableNum(v: unknown, name: string, min?: number): string | null {
  if (v === undefined || v === null) return null;
  if (!isNum(v)) return `${name} must be a finite number or null`;
  if (min !== undefined && v < min) return `${name} must be >= ${min}`;
  return null;
}
function checkLatLon(o: Obj): string | null {
  if (!isNum(o.lat) || o.lat < -90 || o.lat > 90) return 'lat must be a number in [-90, 90]';
  if (!isNum(o.lon) || o.lon < -180 || o.lon > 180) return 'lon must be a number in [-180, 180]';
  return null;
}

/**
 * Validate one parsed JSON value as a session record (the rules of session-log.schema.json, plus
 * finiteness: JSON cannot carry NaN, but a hand-built object can). Returns null when valid, else
 * the reason.
 */
export function validateRecord(v: unknown): string | null {
  if (!isObj(v)) return 'record must be a JSON object';
  const o = v;
  switch (o.type) {
    case 'meta':
      if (o.format !== SESSION_FORMAT) return `meta.format must be "${SESSION_FORMAT}"`;
      if (o.version !== SESSION_VERSION) return `unsupported session log version ${String(o.version)}`;
      if (!['device', 'simulator', 'import'].includes(o.source as string)) return 'meta.source must be device, simulator or import';
      return null;
    case 'xr':
      return checkT(o) ?? checkVec3(o.position, 'position') ?? checkQuat(o.orientation, 'orientation') ??
        (o.emulated_position !== undefined && typeof o.emulated_position !== 'boolean' ? 'emulated_position must be boolean' : null) ??
        onlyKeys(o, ['type', 't', 'position', 'orientation', 'emulated_position']);
    case 'reset': {
      const e = checkT(o);
      if (e) return e;
      if (o.transform !== undefined) {
        if (!isObj(o.transform)) return 'transform must be an object';
        const te = checkVec3(o.transform.position, 'transform.position') ?? checkQuat(o.transform.orientation, 'transform.orientation') ??
          onlyKeys(o.transform, ['position', 'orientation']);
        if (te) return te;
      }
      return onlyKeys(o, ['type', 't', 'transform']);
    }
    case 'fix': {
      const e = checkT(o) ?? checkLatLon(o);
      if (e) return e;
      if (!('alt' in o)) return 'alt is required (number or null)';
      if (!('hacc' in o)) return 'hacc is required (number or null)';
      if (typeof o.fix !== 'string' || !FIX_TYPES.has(o.fix)) return 'fix must be one of none, single, dgps, float, fixed, dead-reckoning';
      const n = nullableNum(o.alt, 'alt') ?? nullableNum(o.alt_ellipsoid, 'alt_ellipsoid') ?? nullableNum(o.hacc, 'hacc', 0) ??
        nullableNum(o.vacc, 'vacc', 0);
      if (n) return n;
      if (o.satellites !== undefined && o.satellites !== null && !(Number.isInteger(o.satellites) && (o.satellites as number) >= 0)) {
        return 'satellites must be a non-negative integer or null';
      }
      if (o.gnss_time !== undefined && o.gnss_time !== null && typeof o.gnss_time !== 'string') return 'gnss_time must be a string or null';
      if (o.source !== undefined && typeof o.source !== 'string') return 'source must be a string';
      return onlyKeys(o, ['type', 't', 'lat', 'lon', 'alt', 'alt_ellipsoid', 'hacc', 'vacc', 'fix', 'gnss_time', 'satellites', 'source']);
    }
    case 'ble': {
      const e = checkT(o);
      if (e) return e;
      for (const k of ['service', 'characteristic', 'data']) if (typeof o[k] !== 'string') return `${k} must be a string`;
      if (!/^[A-Za-z0-9+/]*={0,2}$/.test(o.data as string)) return 'data must be base64';
      return onlyKeys(o, ['type', 't', 'service', 'characteristic', 'data']);
    }
    case 'capture': {
      const e = checkT(o);
      if (e) return e;
      if (typeof o.id !== 'string') return 'id must be a string';
      if (o.file !== undefined && typeof o.file !== 'string') return 'file must be a string';
      if (o.sha256 !== undefined && !(typeof o.sha256 === 'string' && /^[0-9a-f]{64}$/.test(o.sha256))) return 'sha256 must be 64 hex digits';
      return onlyKeys(o, ['type', 't', 'id', 'file', 'sha256']);
    }
    case 'truth':
      return checkT(o) ?? checkLatLon(o) ?? (isNum(o.alt) ? null : 'alt must be a finite number') ??
        checkQuat(o.q_viewer_to_enu, 'q_viewer_to_enu') ?? onlyKeys(o, ['type', 't', 'lat', 'lon', 'alt', 'q_viewer_to_enu']);
    default:
      return `unknown record type ${JSON.stringify(o.type)}`;
  }
}

/**
 * Parse one line. Returns null for a blank line; throws SessionParseError when the line is not JSON.
 * `lineNo` is 1-based and only used in messages.
 */
export function parseLine(line: string, lineNo: number): unknown {
  const s = line.trim();
  if (s === '') return null;
  try {
    return JSON.parse(s) as unknown;
  } catch (err) {
    const why = err instanceof Error ? err.message : String(err);
    throw new SessionParseError(`not valid JSON (${why})`, lineNo);
  }
}

/**
 * Parse a whole session log. The first non-blank line must be a valid meta record, else
 * SessionParseError. Records keep file order.
 */
export function parseSession(text: string): ParsedSession {
  const out: ParsedSession = { meta: null, records: [], invalid: [] };
  let start = 0;
  let lineNo = 0;
  const n = text.length;
  while (start < n) {
    let end = text.indexOf('\n', start);
    if (end < 0) end = n;
    lineNo++;
    const value = parseLine(text.slice(start, end), lineNo);
    start = end + 1;
    if (value === null) continue;
    const reason = validateRecord(value);
    if (out.meta === null) {
      if (reason !== null || (value as Obj).type !== 'meta') {
        throw new SessionParseError(`the first record must be a valid meta record (${reason ?? 'got ' + String((value as Obj).type)})`, lineNo);
      }
      out.meta = value as MetaRecord;
      out.records.push(out.meta);
      continue;
    }
    if (reason !== null) {
      out.invalid.push({ line: lineNo, reason });
      continue;
    }
    out.records.push(value as SessionRecord);
  }
  if (out.meta === null) throw new SessionParseError('empty session log: no meta record', 0);
  return out;
}
