/**
 * What every transport parser produces: a candidate fix checked against the session-log contract
 * (frontend/src/session/types.ts `FixRecord`) before it leaves the parser.
 *
 * A candidate that fails a check is returned as a `FixRejection` with a reason code, never as a
 * record carrying NaN or an impossible coordinate; the connection status shows the last reason.
 */

import type { FixRecord, FixType } from '../session/types.ts';

export type { FixRecord, FixType };

/** Why a candidate fix was not emitted. */
export type FixRejectionReason =
  | 'no-fix' // the receiver says it has no position (GGA quality 0, NAV-PVT gnssFixOK clear, LNS status 0)
  | 'invalid-flagged' // the receiver flags the position itself as invalid (NAV-PVT invalidLlh)
  | 'stale-position' // a "last known" position (LNS position status 3)
  | 'non-finite' // NaN or infinity in a coordinate, height or accuracy
  | 'latitude-out-of-range' // |lat| > 90 degrees
  | 'longitude-out-of-range' // |lon| > 180 degrees
  | 'accuracy-out-of-range' // negative accuracy
  | 'malformed'; // a field that does not read as its type (e.g. NMEA minutes >= 60)

export interface FixRejection {
  reason: FixRejectionReason;
  /** Which message the candidate came from, e.g. "nmea:GNGGA" or "ubx:NAV-PVT". */
  source: string;
  detail: string;
  /** Arrival time of the bytes that completed the candidate (device monotonic seconds). */
  t: number;
}

export interface FixOrRejection {
  fix?: FixRecord;
  rejection?: FixRejection;
}

/** Candidate fields before validation; everything but lat, lon, fix may be absent. */
export interface FixCandidate {
  t: number;
  lat: number;
  lon: number;
  alt: number | null;
  alt_ellipsoid: number | null;
  hacc: number | null;
  vacc: number | null;
  fix: FixType;
  gnss_time: string | null;
  satellites: number | null;
  source: string;
}

/**
 * Checks a candidate and returns the record or the reason it is refused: a latitude of 91 gives
 * `{ rejection: { reason: 'latitude-out-of-range', ... } }`.
 */
export function validateFix(candidate: FixCandidate): FixOrRejection {
  const reject = (reason: FixRejectionReason, detail: string): FixOrRejection => ({
    rejection: { reason, detail, source: candidate.source, t: candidate.t },
  });
  const { lat, lon } = candidate;
  if (!Number.isFinite(lat) || !Number.isFinite(lon)) return reject('non-finite', `lat=${lat} lon=${lon}`);
  if (Math.abs(lat) > 90) return reject('latitude-out-of-range', `lat=${lat}`);
  if (Math.abs(lon) > 180) return reject('longitude-out-of-range', `lon=${lon}`);
  for (const key of ['alt', 'alt_ellipsoid', 'hacc', 'vacc', 'satellites'] as const) {
    const value = candidate[key];
    if (value !== null && !Number.isFinite(value)) return reject('non-finite', `${key}=${value}`);
  }
  for (const key of ['hacc', 'vacc'] as const) {
    const value = candidate[key];
    if (value !== null && value < 0) return reject('accuracy-out-of-range', `${key}=${value}`);
  }
  const fix: FixRecord = {
    type: 'fix',
    t: candidate.t,
    lat,
    lon,
    alt: candidate.alt,
    alt_ellipsoid: candidate.alt_ellipsoid,
    hacc: candidate.hacc,
    vacc: candidate.vacc,
    fix: candidate.fix,
    gnss_time: candidate.gnss_time,
    satellites: candidate.satellites,
    source: candidate.source,
  };
  return { fix };
}

/** ISO 8601 UTC text with milliseconds, or null when any part is out of range. */
export function isoUtc(
  year: number, month: number, day: number, hour: number, minute: number, second: number, ms: number,
): string | null {
  if (![year, month, day, hour, minute, second, ms].every(Number.isFinite)) return null;
  if (year < 1980 || month < 1 || month > 12 || day < 1 || day > 31 || hour > 23 || minute > 59 || second > 60) return null;
  const msRounded = Math.min(999, Math.max(0, Math.round(ms)));
  const pad = (n: number, w = 2) => String(n).padStart(w, '0');
  return `${pad(year, 4)}-${pad(month)}-${pad(day)}T${pad(hour)}:${pad(minute)}:${pad(second)}.${pad(msRounded, 3)}Z`;
}
