/**
 * Bluetooth Location and Navigation Service (LNS, 0x1819) values, per the GATT Specification
 * Supplement (GSS), characteristics Location and Speed (0x2A67) and Position Quality (0x2A69).
 *
 * Location and Speed: a 16-bit flags field says which fields follow, in this order:
 *   bit 0 Instantaneous Speed   uint16, 1/100 m/s
 *   bit 1 Total Distance        uint24, 1/10 m
 *   bit 2 Location              sint32 latitude, sint32 longitude, 1e-7 degree
 *   bit 3 Elevation             sint24, 1/100 m
 *   bit 4 Heading               uint16, 1/100 degree
 *   bit 5 Rolling Time          uint8, s
 *   bit 6 UTC Time              date_time: uint16 year, uint8 month, day, hours, minutes, seconds
 *   bits 7-8 Position Status: 0 no position, 1 position ok, 2 estimated position, 3 last known position
 *   bits 11-12 Elevation Source: 0 positioning system, 1 barometric, 2 database, 3 other
 * Position Quality (read, not notified): flags, then
 *   bit 0 Number of Beacons in Solution uint8; bit 1 in View uint8; bit 2 Time to First Fix uint16 1/10 s;
 *   bit 3 EHPE uint32 1/100 m; bit 4 EVPE uint32 1/100 m; bit 5 HDOP uint8 0.2; bit 6 VDOP uint8 0.2;
 *   bits 7-8 Position Status as above.
 *
 * Mapping to a FixRecord: latitude/longitude as given; Elevation is taken as height above mean sea
 * level (the GSS leaves its datum to the Elevation Source; GNSS receivers fill it from the GGA
 * altitude); hacc = EHPE and vacc = EVPE of the latest Position Quality read within
 * `LNS_QUALITY_MAX_AGE_S`. LNS has no RTK status: "position ok" maps to 'single' and "estimated"
 * to 'dead-reckoning'; the accuracy is what tells an RTK fix apart.
 */

import { isoUtc, validateFix, type FixOrRejection } from './fix.ts';

/** A Position Quality older than this (device seconds) is not applied to a new location. */
export const LNS_QUALITY_MAX_AGE_S = 5;

export interface LocationAndSpeed {
  flags: number;
  speed_mps: number | null;
  totalDistance_m: number | null;
  lat: number | null;
  lon: number | null;
  elevation_m: number | null;
  heading_deg: number | null;
  rollingTime_s: number | null;
  utc: string | null;
  positionStatus: number;
  elevationSource: number;
}

export interface PositionQuality {
  flags: number;
  beaconsInSolution: number | null;
  beaconsInView: number | null;
  timeToFirstFix_s: number | null;
  ehpe_m: number | null;
  evpe_m: number | null;
  hdop: number | null;
  vdop: number | null;
  positionStatus: number;
}

export class LnsFormatError extends Error {
  override name = 'LnsFormatError';
}

class Reader {
  private offset = 0;
  constructor(private readonly view: DataView, private readonly what: string) {}
  private need(n: number): void {
    if (this.offset + n > this.view.byteLength) {
      throw new LnsFormatError(`${this.what}: value of ${this.view.byteLength} bytes ends inside a field the flags announce`);
    }
  }
  u8(): number { this.need(1); return this.view.getUint8(this.offset++); }
  u16(): number { this.need(2); const v = this.view.getUint16(this.offset, true); this.offset += 2; return v; }
  u24(): number { this.need(3); const v = this.view.getUint16(this.offset, true) | (this.view.getUint8(this.offset + 2) << 16); this.offset += 3; return v; }
  s24(): number { const v = this.u24(); return v & 0x800000 ? v - 0x1000000 : v; }
  s32(): number { this.need(4); const v = this.view.getInt32(this.offset, true); this.offset += 4; return v; }
  u32(): number { this.need(4); const v = this.view.getUint32(this.offset, true); this.offset += 4; return v; }
}

const asView = (bytes: Uint8Array | DataView): DataView =>
  bytes instanceof DataView ? bytes : new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);

/** Decodes a Location and Speed value; throws LnsFormatError when it is shorter than its flags say. */
export function decodeLocationAndSpeed(bytes: Uint8Array | DataView): LocationAndSpeed {
  const r = new Reader(asView(bytes), 'Location and Speed');
  const flags = r.u16();
  const result: LocationAndSpeed = {
    flags, speed_mps: null, totalDistance_m: null, lat: null, lon: null, elevation_m: null,
    heading_deg: null, rollingTime_s: null, utc: null,
    positionStatus: (flags >> 7) & 0x03, elevationSource: (flags >> 11) & 0x03,
  };
  if (flags & 0x0001) result.speed_mps = r.u16() / 100;
  if (flags & 0x0002) result.totalDistance_m = r.u24() / 10;
  if (flags & 0x0004) {
    // Divide (not multiply by 1e-7) so the double is the one nearest the decimal value.
    result.lat = r.s32() / 1e7;
    result.lon = r.s32() / 1e7;
  }
  if (flags & 0x0008) result.elevation_m = r.s24() / 100;
  if (flags & 0x0010) result.heading_deg = r.u16() / 100;
  if (flags & 0x0020) result.rollingTime_s = r.u8();
  if (flags & 0x0040) {
    const year = r.u16(), month = r.u8(), day = r.u8(), hour = r.u8(), minute = r.u8(), second = r.u8();
    result.utc = isoUtc(year, month, day, hour, minute, second, 0);
  }
  return result;
}

/** Decodes a Position Quality value; throws LnsFormatError when it is shorter than its flags say. */
export function decodePositionQuality(bytes: Uint8Array | DataView): PositionQuality {
  const r = new Reader(asView(bytes), 'Position Quality');
  const flags = r.u16();
  const result: PositionQuality = {
    flags, beaconsInSolution: null, beaconsInView: null, timeToFirstFix_s: null, ehpe_m: null,
    evpe_m: null, hdop: null, vdop: null, positionStatus: (flags >> 7) & 0x03,
  };
  if (flags & 0x0001) result.beaconsInSolution = r.u8();
  if (flags & 0x0002) result.beaconsInView = r.u8();
  if (flags & 0x0004) result.timeToFirstFix_s = r.u16() / 10;
  if (flags & 0x0008) result.ehpe_m = r.u32() / 100;
  if (flags & 0x0010) result.evpe_m = r.u32() / 100;
  if (flags & 0x0020) result.hdop = r.u8() * 0.2;
  if (flags & 0x0040) result.vdop = r.u8() * 0.2;
  return result;
}

/** LNS characteristic values -> FixRecords, keeping the latest Position Quality. */
export class LnsDecoder {
  private quality: { value: PositionQuality; t: number } | null = null;

  constructor(private readonly source = 'lns') {}

  pushPositionQuality(bytes: Uint8Array | DataView, t: number): FixOrRejection[] {
    try {
      this.quality = { value: decodePositionQuality(bytes), t };
      return [];
    } catch (error) {
      if (!(error instanceof LnsFormatError)) throw error;
      return [{ rejection: { reason: 'malformed', source: `${this.source}:position-quality`, detail: error.message, t } }];
    }
  }

  pushLocationAndSpeed(bytes: Uint8Array | DataView, t: number): FixOrRejection[] {
    const source = `${this.source}:location-and-speed`;
    let value: LocationAndSpeed;
    try {
      value = decodeLocationAndSpeed(bytes);
    } catch (error) {
      if (!(error instanceof LnsFormatError)) throw error;
      return [{ rejection: { reason: 'malformed', source, detail: error.message, t } }];
    }
    if (value.lat === null || value.lon === null) return []; // speed/distance only: not a fix
    if (value.positionStatus === 0) return [{ rejection: { reason: 'no-fix', source, detail: 'position status 0 (no position)', t } }];
    if (value.positionStatus === 3) return [{ rejection: { reason: 'stale-position', source, detail: 'position status 3 (last known position)', t } }];
    const quality = this.quality && t - this.quality.t <= LNS_QUALITY_MAX_AGE_S ? this.quality.value : null;
    return [validateFix({
      t,
      lat: value.lat, lon: value.lon,
      alt: value.elevation_m, alt_ellipsoid: null,
      hacc: quality?.ehpe_m ?? null, vacc: quality?.evpe_m ?? null,
      fix: value.positionStatus === 2 ? 'dead-reckoning' : 'single',
      gnss_time: value.utc,
      satellites: quality?.beaconsInSolution ?? null,
      source: quality ? `${source}+position-quality` : source,
    })];
  }

  reset(): void {
    this.quality = null;
  }
}
