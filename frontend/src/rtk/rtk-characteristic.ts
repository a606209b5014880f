/**
 * The Campata RTK characteristic: one 48-byte little-endian value per epoch, layout version 1,
 * defined in spec/rtk-characteristic.md (the paper's "RTK characteristic", §3.1). Decoding checks
 * length, version and CRC-16/CCITT-FALSE; the encoder is what a receiver simulator or a test
 * receiver uses to serve it.
 */

import { isoUtc, validateFix, type FixOrRejection, type FixType } from './fix.ts';

export const RTK_CHARACTERISTIC_VERSION = 1;
export const RTK_CHARACTERISTIC_LENGTH = 48;

/** fixType codes of the spec, index -> session-log fix type (0: no position). */
export const RTK_FIX_TYPES: readonly (FixType | null)[] = [null, 'single', 'dgps', 'float', 'fixed', 'dead-reckoning'];

export class RtkCharacteristicError extends Error {
  override name = 'RtkCharacteristicError';
  constructor(readonly reason: 'length' | 'version' | 'crc' | 'fix-type', message: string) {
    super(message);
  }
}

/** CRC-16/CCITT-FALSE: polynomial 0x1021, init 0xFFFF, not reflected, no final XOR ("123456789" -> 0x29B1). */
export function crc16CcittFalse(bytes: Uint8Array, start = 0, end = bytes.length): number {
  let crc = 0xffff;
  for (let i = start; i < end; i++) {
    crc ^= (bytes[i] as number) << 8;
    for (let bit = 0; bit < 8; bit++) crc = crc & 0x8000 ? ((crc << 1) ^ 0x1021) & 0xffff : (crc << 1) & 0xffff;
  }
  return crc;
}

export interface RtkCharacteristicValue {
  version: number;
  /** 0 none, 1 single, 2 dgps, 3 float, 4 fixed, 5 dead reckoning. */
  fixType: number;
  utcValid: boolean;
  highPrecision: boolean;
  numSV: number;
  iTOW_ms: number;
  /** Full-precision degrees (1e-7 part + 1e-9 part). */
  lat_deg: number;
  lon_deg: number;
  /** Full-precision metres (mm part + 0.1 mm part). */
  height_m: number;
  hMSL_m: number;
  hAcc_m: number;
  vAcc_m: number;
  utc: { year: number; month: number; day: number; hour: number; min: number; sec: number; ms: number };
  seq: number;
}

/** Decodes and checks one value; throws RtkCharacteristicError on length, version or CRC. */
export function decodeRtkCharacteristic(bytes: Uint8Array | DataView): RtkCharacteristicValue {
  const u8 = bytes instanceof DataView ? new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength) : bytes;
  if (u8.length !== RTK_CHARACTERISTIC_LENGTH) {
    throw new RtkCharacteristicError('length', `RTK characteristic value is ${u8.length} bytes, expected ${RTK_CHARACTERISTIC_LENGTH}`);
  }
  const v = new DataView(u8.buffer, u8.byteOffset, u8.byteLength);
  const version = v.getUint8(0);
  if (version !== RTK_CHARACTERISTIC_VERSION) {
    throw new RtkCharacteristicError('version', `RTK characteristic layout version ${version}, this reader knows ${RTK_CHARACTERISTIC_VERSION}`);
  }
  const crc = crc16CcittFalse(u8, 0, 46);
  const given = v.getUint16(46, true);
  if (crc !== given) {
    throw new RtkCharacteristicError('crc', `RTK characteristic CRC 0x${given.toString(16)} != computed 0x${crc.toString(16)}`);
  }
  const flags = v.getUint8(2);
  return {
    version,
    fixType: v.getUint8(1),
    utcValid: (flags & 0x01) !== 0,
    highPrecision: (flags & 0x02) !== 0,
    numSV: v.getUint8(3),
    iTOW_ms: v.getUint32(4, true),
    // Full precision as UBX-NAV-HPPOSLLH: lon = lon*1e-7 + lonHp*1e-9 deg; height = (height + heightHp*0.1) mm.
    // Summed in integer 1e-9 degree and 0.1 mm units, divided once.
    lon_deg: (v.getInt32(8, true) * 100 + v.getInt8(24)) / 1e9,
    lat_deg: (v.getInt32(12, true) * 100 + v.getInt8(25)) / 1e9,
    height_m: (v.getInt32(16, true) * 10 + v.getInt8(26)) / 10000,
    hMSL_m: (v.getInt32(20, true) * 10 + v.getInt8(27)) / 10000,
    hAcc_m: v.getUint32(28, true) / 10000,
    vAcc_m: v.getUint32(32, true) / 10000,
    utc: {
      year: v.getUint16(36, true), month: v.getUint8(38), day: v.getUint8(39),
      hour: v.getUint8(40), min: v.getUint8(41), sec: v.getUint8(42), ms: v.getUint16(44, true),
    },
    seq: v.getUint8(43),
  };
}

export interface RtkCharacteristicInput {
  fixType: number;
  numSV: number;
  iTOW_ms: number;
  lat_deg: number;
  lon_deg: number;
  height_m: number;
  hMSL_m: number;
  hAcc_m: number;
  vAcc_m: number;
  utc?: { year: number; month: number; day: number; hour: number; min: number; sec: number; ms: number } | null;
  seq: number;
}

/** Splits x (in units of `fine`) into a coarse integer in units of `coarse` and a fine remainder, as HPPOSLLH does. */
function split(value: number, coarse: number, fine: number): [number, number] {
  const totalFine = Math.round(value / fine);
  const ratio = Math.round(coarse / fine);
  const coarsePart = Math.trunc(totalFine / ratio);
  return [coarsePart, totalFine - coarsePart * ratio];
}

/** Encodes one value (high-precision parts filled, flags bit 1 set). */
export function encodeRtkCharacteristic(input: RtkCharacteristicInput): Uint8Array {
  const out = new Uint8Array(RTK_CHARACTERISTIC_LENGTH);
  const v = new DataView(out.buffer);
  const [lon, lonHp] = split(input.lon_deg, 1e-7, 1e-9);
  const [lat, latHp] = split(input.lat_deg, 1e-7, 1e-9);
  const [height, heightHp] = split(input.height_m * 1000, 1, 0.1);
  const [hMSL, hMSLHp] = split(input.hMSL_m * 1000, 1, 0.1);
  v.setUint8(0, RTK_CHARACTERISTIC_VERSION);
  v.setUint8(1, input.fixType);
  v.setUint8(2, (input.utc ? 0x01 : 0) | 0x02);
  v.setUint8(3, input.numSV);
  v.setUint32(4, input.iTOW_ms, true);
  v.setInt32(8, lon, true);
  v.setInt32(12, lat, true);
  v.setInt32(16, height, true);
  v.setInt32(20, hMSL, true);
  v.setInt8(24, lonHp);
  v.setInt8(25, latHp);
  v.setInt8(26, heightHp);
  v.setInt8(27, hMSLHp);
  v.setUint32(28, Math.round(input.hAcc_m * 10000), true);
  v.setUint32(32, Math.round(input.vAcc_m * 10000), true);
  const utc = input.utc;
  if (utc) {
    v.setUint16(36, utc.year, true);
    v.setUint8(38, utc.month); v.setUint8(39, utc.day); v.setUint8(40, utc.hour);
    v.setUint8(41, utc.min); v.setUint8(42, utc.sec);
    v.setUint16(44, utc.ms, true);
  }
  v.setUint8(43, input.seq & 0xff);
  v.setUint16(46, crc16CcittFalse(out, 0, 46), true);
  return out;
}

/** RTK characteristic values -> FixRecords; counts epochs lost according to `seq`. */
export class RtkCharacteristicDecoder {
  private lastSeq: number | null = null;
  /** Epochs missing between received values, from gaps in `seq`. */
  lostEpochs = 0;

  constructor(private readonly source = 'rtk-characteristic') {}

  push(bytes: Uint8Array | DataView, t: number): FixOrRejection[] {
    let value: RtkCharacteristicValue;
    try {
      value = decodeRtkCharacteristic(bytes);
    } catch (error) {
      if (!(error instanceof RtkCharacteristicError)) throw error;
      return [{ rejection: { reason: 'malformed', source: this.source, detail: error.message, t } }];
    }
    if (this.lastSeq !== null) {
      const gap = (value.seq - this.lastSeq + 256) % 256;
      if (gap > 1) this.lostEpochs += gap - 1;
      if (gap === 0) return []; // the same value read twice (polling faster than the epoch rate)
    }
    this.lastSeq = value.seq;
    const fix = RTK_FIX_TYPES[value.fixType];
    if (fix === undefined || fix === null) {
      return [{ rejection: { reason: 'no-fix', source: this.source, detail: `fixType ${value.fixType}`, t } }];
    }
    const u = value.utc;
    return [validateFix({
      t,
      lat: value.lat_deg, lon: value.lon_deg,
      alt: value.hMSL_m, alt_ellipsoid: value.height_m,
      hacc: value.hAcc_m, vacc: value.vAcc_m,
      fix,
      gnss_time: value.utcValid ? isoUtc(u.year, u.month, u.day, u.hour, u.min, u.sec, u.ms) : null,
      satellites: value.numSV,
      source: this.source,
    })];
  }

  reset(): void {
    this.lastSeq = null;
  }
}
