/**
 * u-blox UBX messages (u-blox F9 HPG interface description, §3.2 frame structure, §3.4 checksum;
 * UBX-NAV-PVT §3.15.13, UBX-NAV-HPPOSLLH §3.15.7, UBX-NAV-EOE §3.15.5) and their assembly into fixes.
 *
 * Frame: 0xB5 0x62, class, id, length (u16 LE), payload, CK_A, CK_B, where CK is the 8-bit
 * Fletcher checksum over class, id, length and payload. NAV-PVT gives the fix type (carrSoln:
 * RTK float/fixed), accuracies in mm and heights; NAV-HPPOSLLH of the same epoch (same iTOW)
 * refines position to 1e-9 degree and 0.1 mm and accuracies to 0.1 mm.
 */

import { isoUtc, validateFix, type FixOrRejection, type FixType } from './fix.ts';

export const UBX_SYNC_1 = 0xb5;
export const UBX_SYNC_2 = 0x62;
export const UBX_CLASS_NAV = 0x01;
export const UBX_NAV_PVT = 0x07;
export const UBX_NAV_HPPOSLLH = 0x14;
export const UBX_NAV_EOE = 0x61;
export const UBX_NAV_PVT_LENGTH = 92;
export const UBX_NAV_HPPOSLLH_LENGTH = 36;

/** 8-bit Fletcher checksum over `bytes[start, end)` (UBX interface description §3.4). */
export function ubxChecksum(bytes: Uint8Array, start: number, end: number): [number, number] {
  let a = 0, b = 0;
  for (let i = start; i < end; i++) {
    a = (a + (bytes[i] as number)) & 0xff;
    b = (b + a) & 0xff;
  }
  return [a, b];
}

/** Wraps a payload into a complete UBX frame (for tests and the receiver simulator). */
export function ubxFrame(cls: number, id: number, payload: Uint8Array): Uint8Array {
  const frame = new Uint8Array(payload.length + 8);
  frame[0] = UBX_SYNC_1; frame[1] = UBX_SYNC_2; frame[2] = cls; frame[3] = id;
  frame[4] = payload.length & 0xff; frame[5] = payload.length >> 8;
  frame.set(payload, 6);
  const [a, b] = ubxChecksum(frame, 2, 6 + payload.length);
  frame[6 + payload.length] = a; frame[7 + payload.length] = b;
  return frame;
}

export interface NavPvt {
  type: 'NAV-PVT';
  iTOW_ms: number;
  utc: { year: number; month: number; day: number; hour: number; min: number; sec: number; nano: number };
  validDate: boolean; validTime: boolean; fullyResolved: boolean;
  /** 0 no fix, 1 dead reckoning only, 2 2D, 3 3D, 4 GNSS + dead reckoning, 5 time only. */
  fixType: number;
  gnssFixOK: boolean; diffSoln: boolean;
  /** 0 none, 1 RTK float, 2 RTK fixed. */
  carrSoln: number;
  numSV: number;
  lon_deg: number; lat_deg: number;
  /** Height above the ellipsoid, mm. */
  height_mm: number;
  /** Height above mean sea level, mm. */
  hMSL_mm: number;
  hAcc_mm: number; vAcc_mm: number;
  gSpeed_mmps: number;
  pDOP: number;
  invalidLlh: boolean;
}

export interface NavHpposllh {
  type: 'NAV-HPPOSLLH';
  version: number;
  invalidLlh: boolean;
  iTOW_ms: number;
  /** lon + lonHp, degrees (1e-7 and 1e-9 degree parts added). */
  lon_deg: number; lat_deg: number;
  /** height + heightHp, mm (0.1 mm part added). */
  height_mm: number; hMSL_mm: number;
  /** 0.1 mm units converted to mm. */
  hAcc_mm: number; vAcc_mm: number;
}

export interface NavEoe { type: 'NAV-EOE'; iTOW_ms: number }

export type UbxMessage = NavPvt | NavHpposllh | NavEoe;

/**
 * Decodes a checksum-verified UBX payload of a class/id Campata reads; null for other messages,
 * `{error}` when a known message has the wrong length.
 */
export function decodeUbx(cls: number, id: number, payload: Uint8Array): UbxMessage | { error: 'ubx-bad-length'; detail: string } | null {
  if (cls !== UBX_CLASS_NAV) return null;
  const view = new DataView(payload.buffer, payload.byteOffset, payload.byteLength);
  switch (id) {
    case UBX_NAV_PVT:
      if (payload.length !== UBX_NAV_PVT_LENGTH) return { error: 'ubx-bad-length', detail: `NAV-PVT length ${payload.length}` };
      return decodeNavPvt(view);
    case UBX_NAV_HPPOSLLH:
      if (payload.length !== UBX_NAV_HPPOSLLH_LENGTH) return { error: 'ubx-bad-length', detail: `NAV-HPPOSLLH length ${payload.length}` };
      return decodeNavHpposllh(view);
    case UBX_NAV_EOE:
      if (payload.length !== 4) return { error: 'ubx-bad-length', detail: `NAV-EOE length ${payload.length}` };
      return { type: 'NAV-EOE', iTOW_ms: view.getUint32(0, true) };
    default:
      return null;
  }
}

/** UBX-NAV-PVT payload (92 bytes), offsets per the interface description. */
export function decodeNavPvt(v: DataView): NavPvt {
  const valid = v.getUint8(11);
  const flags = v.getUint8(21);
  return {
    type: 'NAV-PVT',
    iTOW_ms: v.getUint32(0, true),
    utc: {
      year: v.getUint16(4, true), month: v.getUint8(6), day: v.getUint8(7),
      hour: v.getUint8(8), min: v.getUint8(9), sec: v.getUint8(10), nano: v.getInt32(16, true),
    },
    validDate: (valid & 0x01) !== 0, validTime: (valid & 0x02) !== 0, fullyResolved: (valid & 0x04) !== 0,
    fixType: v.getUint8(20),
    gnssFixOK: (flags & 0x01) !== 0, diffSoln: (flags & 0x02) !== 0, carrSoln: (flags >> 6) & 0x03,
    numSV: v.getUint8(23),
    lon_deg: v.getInt32(24, true) / 1e7, lat_deg: v.getInt32(28, true) / 1e7,
    height_mm: v.getInt32(32, true), hMSL_mm: v.getInt32(36, true),
    hAcc_mm: v.getUint32(40, true), vAcc_mm: v.getUint32(44, true),
    gSpeed_mmps: v.getInt32(60, true),
    pDOP: v.getUint16(76, true) * 0.01,
    invalidLlh: (v.getUint8(78) & 0x01) !== 0,
  };
}

/** UBX-NAV-HPPOSLLH payload (36 bytes): lon/lat in 1e-7 deg plus lonHp/latHp in 1e-9 deg, heights in mm plus 0.1 mm. */
export function decodeNavHpposllh(v: DataView): NavHpposllh {
  return {
    type: 'NAV-HPPOSLLH',
    version: v.getUint8(0),
    invalidLlh: (v.getUint8(3) & 0x01) !== 0,
    iTOW_ms: v.getUint32(4, true),
    // Sum in integer 1e-9 degree / 0.1 mm units, then divide once: exact to the last bit.
    lon_deg: (v.getInt32(8, true) * 100 + v.getInt8(24)) / 1e9,
    lat_deg: (v.getInt32(12, true) * 100 + v.getInt8(25)) / 1e9,
    height_mm: (v.getInt32(16, true) * 10 + v.getInt8(26)) / 10,
    hMSL_mm: (v.getInt32(20, true) * 10 + v.getInt8(27)) / 10,
    hAcc_mm: v.getUint32(28, true) / 10,
    vAcc_mm: v.getUint32(32, true) / 10,
  };
}

/** NAV-PVT fix type and carrier solution -> session-log fix type; null: no position. */
export function navPvtFixType(pvt: NavPvt): FixType | null {
  if (!pvt.gnssFixOK || pvt.fixType === 0 || pvt.fixType === 5) return null;
  if (pvt.fixType === 1) return 'dead-reckoning';
  if (pvt.carrSoln === 2) return 'fixed';
  if (pvt.carrSoln === 1) return 'float';
  if (pvt.diffSoln) return 'dgps';
  return 'single';
}

interface PendingPvt { pvt: NavPvt; t: number }

/**
 * Assembles NAV-PVT (+ NAV-HPPOSLLH of the same iTOW) into FixRecords.
 *
 * Until a NAV-HPPOSLLH or NAV-EOE has been seen, each NAV-PVT is emitted at once. Once one has, a NAV-PVT waits
 * for the NAV-HPPOSLLH of its epoch, and is emitted without it when NAV-EOE of its epoch, a NAV-PVT
 * of a later epoch, or `flush` comes first. A NAV-HPPOSLLH alone gives no fix (it carries no fix type).
 */
export class UbxFixAssembler {
  private pending: PendingPvt | null = null;
  private lastHp: NavHpposllh | null = null;
  private seenHp = false;
  private seenEoe = false;

  constructor(private readonly sourcePrefix = 'ubx') {}

  push(message: UbxMessage, t: number): FixOrRejection[] {
    const out: FixOrRejection[] = [];
    switch (message.type) {
      case 'NAV-PVT': {
        if (this.pending) out.push(this.emit(this.take(), null));
        if (this.lastHp && this.lastHp.iTOW_ms === message.iTOW_ms) {
          out.push(this.emit({ pvt: message, t }, this.lastHp));
          this.lastHp = null;
        } else if (this.seenHp || this.seenEoe) {
          this.pending = { pvt: message, t };
        } else {
          out.push(this.emit({ pvt: message, t }, null));
        }
        break;
      }
      case 'NAV-HPPOSLLH': {
        this.seenHp = true;
        if (this.pending && this.pending.pvt.iTOW_ms === message.iTOW_ms) {
          out.push(this.emit({ ...this.take(), t }, message));
        } else {
          if (this.pending) out.push(this.emit(this.take(), null));
          this.lastHp = message;
        }
        break;
      }
      case 'NAV-EOE':
        this.seenEoe = true;
        if (this.pending && this.pending.pvt.iTOW_ms === message.iTOW_ms) out.push(this.emit(this.take(), null));
        break;
    }
    return out;
  }

  flush(): FixOrRejection[] {
    return this.pending ? [this.emit(this.take(), null)] : [];
  }

  reset(): void {
    this.pending = null;
    this.lastHp = null;
    this.seenHp = false;
    this.seenEoe = false;
  }

  private take(): PendingPvt {
    const pending = this.pending as PendingPvt;
    this.pending = null;
    return pending;
  }

  private emit({ pvt, t }: PendingPvt, hp: NavHpposllh | null): FixOrRejection {
    const source = `${this.sourcePrefix}:NAV-PVT${hp ? '+HPPOSLLH' : ''}`;
    const fixType = navPvtFixType(pvt);
    if (fixType === null) {
      return { rejection: { reason: 'no-fix', source, detail: `fixType ${pvt.fixType} gnssFixOK ${pvt.gnssFixOK}`, t } };
    }
    if (pvt.invalidLlh || (hp && hp.invalidLlh)) {
      return { rejection: { reason: 'invalid-flagged', source, detail: 'invalidLlh set', t } };
    }
    const p = hp ?? pvt;
    const time = pvt.validDate && pvt.validTime
      ? isoUtc(pvt.utc.year, pvt.utc.month, pvt.utc.day, pvt.utc.hour, pvt.utc.min, pvt.utc.sec, 0)
      : null;
    return validateFix({
      t,
      lat: p.lat_deg, lon: p.lon_deg,
      alt: p.hMSL_mm / 1000, alt_ellipsoid: p.height_mm / 1000,
      hacc: p.hAcc_mm / 1000, vacc: p.vAcc_mm / 1000,
      fix: fixType,
      gnss_time: time === null ? null : withNano(time, pvt.utc.nano),
      satellites: pvt.numSV,
      source,
    });
  }
}

/** Adds NAV-PVT's signed nanosecond correction to a whole-second ISO time, rounded to 1 ms. */
function withNano(isoWholeSecond: string, nano: number): string {
  const ms = Date.parse(isoWholeSecond) + Math.round(nano / 1e6);
  return new Date(ms).toISOString();
}
