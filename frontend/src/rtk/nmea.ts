/**
 * NMEA 0183 sentences a GNSS receiver sends over a byte link (NUS), and their assembly into fixes.
 *
 * Sentence level (NMEA 0183 v4.11 §5.2): `$` + talker (2 letters) + type + `,`-separated fields
 * + `*` + two hex digits, the XOR of every character between `$` and `*`. Campata REJECTS a
 * sentence without checksum: over a radio link a missing checksum cannot be told apart from a
 * truncated sentence, and every receiver we target (u-blox, Trimble, Septentrio, Unicore) sends one.
 *
 * Fix level: GGA gives position, fix quality, satellites and height; GST (same epoch, matched by
 * UTC time) gives the accuracy; RMC gives the date for `gnss_time`; GSA is read and verified but
 * adds nothing a FixRecord carries.
 *
 * Accuracy from GST: `hacc = sqrt(sigma_lat^2 + sigma_lon^2)` and `vacc = sigma_alt`. GST gives the
 * 1-sigma errors along north and east; their root sum square is the RMS radial (2D) error, "DRMS",
 * the same kind of figure as a u-blox hAcc and the one the paper thresholds (3 cm). For a
 * circular normal error, DRMS = sqrt(2) sigma and P(r <= DRMS) = 1 - e^-1, about 63 % of fixes
 * (a circle of radius sigma would hold only 1 - e^-0.5, 39 %). The semi-major axis alone would
 * understate the error by up to a factor sqrt(2).
 */

import { isoUtc, validateFix, type FixOrRejection, type FixType } from './fix.ts';

/** Talkers accepted for position sentences: GPS, multi-GNSS, GLONASS, Galileo, BeiDou, QZSS, NavIC. */
export const NMEA_TALKERS: ReadonlySet<string> = new Set(['GP', 'GN', 'GL', 'GA', 'GB', 'BD', 'GQ', 'GI']);

export interface GgaMessage {
  type: 'GGA'; talker: string;
  /** UTC time of day, seconds; null when the field is empty. */
  time_s: number | null;
  lat: number | null; lon: number | null;
  quality: number;
  satellites: number | null;
  hdop: number | null;
  /** Antenna height above mean sea level (geoid), metres. */
  alt_msl_m: number | null;
  /** Geoid separation N (ellipsoid minus geoid), metres. */
  geoid_separation_m: number | null;
  /** Age of differential corrections, seconds. */
  diff_age_s: number | null;
}

export interface GstMessage {
  type: 'GST'; talker: string;
  time_s: number | null;
  rms_m: number | null;
  sigma_major_m: number | null; sigma_minor_m: number | null; orientation_deg: number | null;
  sigma_lat_m: number | null; sigma_lon_m: number | null; sigma_alt_m: number | null;
}

export interface RmcMessage {
  type: 'RMC'; talker: string;
  time_s: number | null;
  valid: boolean;
  lat: number | null; lon: number | null;
  speed_mps: number | null; course_deg: number | null;
  /** UTC date as [year, month, day], or null. */
  date: [number, number, number] | null;
  /** NMEA 2.3 mode indicator (A autonomous, D differential, R RTK fixed, F RTK float, E dead reckoning, N none). */
  mode: string | null;
}

export interface GsaMessage {
  type: 'GSA'; talker: string;
  /** 1 no fix, 2 2D, 3 3D. */
  fix_mode: number | null;
  satellites_used: number[];
  pdop: number | null; hdop: number | null; vdop: number | null;
}

export type NmeaMessage = GgaMessage | GstMessage | RmcMessage | GsaMessage;

export type NmeaDecodeError =
  | { error: 'nmea-no-checksum' | 'nmea-bad-checksum' | 'nmea-malformed' | 'nmea-not-position'; detail: string };

/** XOR of the characters between `$` and `*` (NMEA 0183 §5.2.1). */
export function nmeaChecksum(body: string): number {
  let sum = 0;
  for (let i = 0; i < body.length; i++) sum ^= body.charCodeAt(i);
  return sum;
}

const num = (field: string | undefined): number | null => {
  if (field === undefined || field === '') return null;
  const value = Number(field);
  return Number.isFinite(value) ? value : NaN;
};

/** "hhmmss.ss" -> seconds of the UTC day, null when empty, NaN when malformed. */
export function parseNmeaTime(field: string | undefined): number | null {
  if (field === undefined || field === '') return null;
  if (!/^\d{6}(\.\d+)?$/.test(field)) return NaN;
  const h = Number(field.slice(0, 2)), m = Number(field.slice(2, 4)), s = Number(field.slice(4));
  if (h > 23 || m > 59 || s >= 61) return NaN;
  return h * 3600 + m * 60 + s;
}

/**
 * "ddmm.mmmm" / "dddmm.mmmm" plus hemisphere -> signed degrees; null when empty, NaN when the
 * minutes are 60 or more or the text is not a number. Degrees above 90/180 pass through, so the
 * fix check can refuse them with a reason.
 */
export function parseNmeaAngle(field: string | undefined, hemisphere: string | undefined): number | null {
  if (field === undefined || field === '') return null;
  if (!/^\d+(\.\d*)?$/.test(field)) return NaN;
  const dot = field.indexOf('.');
  const minutesStart = (dot < 0 ? field.length : dot) - 2;
  if (minutesStart < 0) return NaN;
  const degrees = Number(field.slice(0, minutesStart) || '0');
  const minutes = Number(field.slice(minutesStart));
  if (minutes >= 60) return NaN;
  const value = degrees + minutes / 60;
  if (hemisphere === 'S' || hemisphere === 'W') return -value;
  if (hemisphere === 'N' || hemisphere === 'E') return value;
  return NaN;
}

/**
 * Verifies and decodes one sentence (`$...*HH`, optional trailing CR LF). Sentences of other types
 * or talkers give `nmea-not-position` (verified, but nothing to decode).
 */
export function parseNmeaSentence(text: string): NmeaMessage | NmeaDecodeError {
  const line = text.replace(/[\r\n]+$/, '');
  if (line[0] !== '$') return { error: 'nmea-malformed', detail: 'does not start with $' };
  const star = line.lastIndexOf('*');
  if (star < 0) return { error: 'nmea-no-checksum', detail: line.slice(0, 12) };
  const given = line.slice(star + 1);
  if (!/^[0-9A-Fa-f]{2}$/.test(given)) return { error: 'nmea-malformed', detail: `checksum field "${given}"` };
  const body = line.slice(1, star);
  const computed = nmeaChecksum(body);
  if (computed !== parseInt(given, 16)) {
    return { error: 'nmea-bad-checksum', detail: `${body.slice(0, 5)} *${given} != ${computed.toString(16).toUpperCase().padStart(2, '0')}` };
  }
  return decodeNmeaBody(body);
}

/** Decodes a checksum-verified body (between `$` and `*`). */
export function decodeNmeaBody(body: string): NmeaMessage | NmeaDecodeError {
  const f = body.split(',');
  const address = f[0] ?? '';
  const talker = address.slice(0, 2);
  const kind = address.slice(2);
  if (!NMEA_TALKERS.has(talker)) return { error: 'nmea-not-position', detail: address };
  switch (kind) {
    case 'GGA':
      return {
        type: 'GGA', talker,
        time_s: parseNmeaTime(f[1]),
        lat: parseNmeaAngle(f[2], f[3]), lon: parseNmeaAngle(f[4], f[5]),
        quality: f[6] === undefined || f[6] === '' ? 0 : Number(f[6]),
        satellites: num(f[7]), hdop: num(f[8]),
        alt_msl_m: num(f[9]), geoid_separation_m: num(f[11]), diff_age_s: num(f[13]),
      };
    case 'GST':
      return {
        type: 'GST', talker,
        time_s: parseNmeaTime(f[1]), rms_m: num(f[2]),
        sigma_major_m: num(f[3]), sigma_minor_m: num(f[4]), orientation_deg: num(f[5]),
        sigma_lat_m: num(f[6]), sigma_lon_m: num(f[7]), sigma_alt_m: num(f[8]),
      };
    case 'RMC': {
      const speedKnots = num(f[7]);
      const d = f[9] ?? '';
      const date: [number, number, number] | null = /^\d{6}$/.test(d)
        ? [2000 + Number(d.slice(4, 6)), Number(d.slice(2, 4)), Number(d.slice(0, 2))]
        : null;
      return {
        type: 'RMC', talker,
        time_s: parseNmeaTime(f[1]), valid: f[2] === 'A',
        lat: parseNmeaAngle(f[3], f[4]), lon: parseNmeaAngle(f[5], f[6]),
        // 1 knot = 1852 m / 3600 s (international nautical mile).
        speed_mps: speedKnots === null ? null : (speedKnots * 1852) / 3600,
        course_deg: num(f[8]), date, mode: f[12] ? f[12] : null,
      };
    }
    case 'GSA': {
      const used: number[] = [];
      for (let i = 3; i <= 14; i++) {
        const sv = f[i];
        if (sv) used.push(Number(sv));
      }
      return {
        type: 'GSA', talker, fix_mode: num(f[2]), satellites_used: used,
        pdop: num(f[15]), hdop: num(f[16]), vdop: num(f[17]),
      };
    }
    default:
      return { error: 'nmea-not-position', detail: address };
  }
}

/** GGA fix quality (NMEA 0183 v4.11 GGA field 6) -> session-log fix type; null: no position. */
export function ggaQualityToFix(quality: number): FixType | null {
  switch (quality) {
    case 1: return 'single';
    case 2: return 'dgps';
    case 3: return 'single'; // PPS (precise positioning service) fix: a single-point solution
    case 4: return 'fixed';
    case 5: return 'float';
    case 6: return 'dead-reckoning';
    default: return null; // 0 invalid, 7 manual input, 8 simulator: no measured position
  }
}

const timeKey = (time_s: number | null): number | null => (time_s === null || Number.isNaN(time_s) ? null : Math.round(time_s * 1000));

interface PendingGga { gga: GgaMessage; t: number; key: number | null }

/**
 * Assembles GGA (+ GST of the same UTC time, + the date of the latest RMC) into FixRecords.
 *
 * Until a GST has been seen, each GGA is emitted at once (hacc null). Once the stream has shown
 * GST, a GGA waits for the GST of its epoch and is emitted when that GST arrives, or without
 * accuracy when a sentence of a later epoch comes first (or on `flush`).
 */
export class NmeaFixAssembler {
  private pending: PendingGga | null = null;
  private lastGst: { gst: GstMessage; key: number } | null = null;
  private seenGst = false;
  private date: { ymd: [number, number, number]; time_s: number } | null = null;

  constructor(private readonly sourcePrefix = 'nmea') {}

  push(message: NmeaMessage, t: number): FixOrRejection[] {
    const out: FixOrRejection[] = [];
    switch (message.type) {
      case 'GGA': {
        const key = timeKey(message.time_s);
        if (this.pending) out.push(this.emit(this.takePending(), null));
        const candidate: PendingGga = { gga: message, t, key };
        if (key !== null && this.lastGst?.key === key) {
          out.push(this.emit(candidate, this.lastGst.gst));
          this.lastGst = null;
        } else if (this.seenGst && key !== null) {
          this.pending = candidate;
        } else {
          out.push(this.emit(candidate, null));
        }
        break;
      }
      case 'GST': {
        this.seenGst = true;
        const key = timeKey(message.time_s);
        if (key === null) break;
        if (this.pending && this.pending.key === key) {
          out.push(this.emit({ ...this.takePending(), t }, message));
        } else {
          if (this.pending) out.push(this.emit(this.takePending(), null));
          this.lastGst = { gst: message, key };
        }
        break;
      }
      case 'RMC': {
        if (message.date && message.time_s !== null && !Number.isNaN(message.time_s)) {
          this.date = { ymd: message.date, time_s: message.time_s };
        }
        const key = timeKey(message.time_s);
        if (this.pending && key !== null && this.pending.key !== key) out.push(this.emit(this.takePending(), null));
        break;
      }
      case 'GSA':
        break;
    }
    return out;
  }

  /** Emits a GGA still waiting for its GST (end of stream). */
  flush(): FixOrRejection[] {
    return this.pending ? [this.emit(this.takePending(), null)] : [];
  }

  reset(): void {
    this.pending = null;
    this.lastGst = null;
    this.seenGst = false;
    this.date = null;
  }

  private takePending(): PendingGga {
    const pending = this.pending as PendingGga;
    this.pending = null;
    return pending;
  }

  private emit(p: PendingGga, gst: GstMessage | null): FixOrRejection {
    const { gga } = p;
    const source = `${this.sourcePrefix}:${gga.talker}GGA${gst ? '+GST' : ''}`;
    const fixType = ggaQualityToFix(gga.quality);
    if (fixType === null || gga.lat === null || gga.lon === null) {
      return { rejection: { reason: 'no-fix', source, detail: `GGA quality ${gga.quality}`, t: p.t } };
    }
    if (Number.isNaN(gga.lat) || Number.isNaN(gga.lon) || (gga.time_s !== null && Number.isNaN(gga.time_s))) {
      return { rejection: { reason: 'malformed', source, detail: 'GGA time or coordinate does not parse', t: p.t } };
    }
    let hacc: number | null = null;
    let vacc: number | null = null;
    if (gst) {
      // DRMS: root sum square of the north and east 1-sigma errors (see the module comment).
      if (gst.sigma_lat_m !== null && gst.sigma_lon_m !== null) hacc = Math.hypot(gst.sigma_lat_m, gst.sigma_lon_m);
      vacc = gst.sigma_alt_m;
    }
    const alt = gga.alt_msl_m;
    // Ellipsoidal height h = H + N (orthometric height plus geoid separation).
    const altEllipsoid = alt !== null && gga.geoid_separation_m !== null ? alt + gga.geoid_separation_m : null;
    return validateFix({
      t: p.t, lat: gga.lat, lon: gga.lon, alt, alt_ellipsoid: altEllipsoid, hacc, vacc, fix: fixType,
      gnss_time: this.gnssTime(gga.time_s), satellites: gga.satellites, source,
    });
  }

  private gnssTime(time_s: number | null): string | null {
    if (time_s === null || this.date === null) return null;
    const [y, m, d] = this.date.ymd;
    // A GGA earlier in the day than the RMC that gave the date belongs to the next UTC day.
    let dayMs = Date.UTC(y, m - 1, d);
    if (time_s + 1 < this.date.time_s - 43200) dayMs += 86400000;
    const at = new Date(dayMs + Math.round(time_s * 1000));
    return isoUtc(at.getUTCFullYear(), at.getUTCMonth() + 1, at.getUTCDate(), at.getUTCHours(), at.getUTCMinutes(), at.getUTCSeconds(), at.getUTCMilliseconds());
  }
}
