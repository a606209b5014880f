import fc from 'fast-check';
import { describe, expect, it } from 'vitest';
import { ascii } from './test-support.ts';
import {
  crc16CcittFalse, decodeRtkCharacteristic, encodeRtkCharacteristic, RtkCharacteristicDecoder, RtkCharacteristicError,
} from './rtk-characteristic.ts';

/**
 * The example of spec/rtk-characteristic.md, packed by hand from the layout table (Python
 * struct '<BBBBIiiiibbbbIIHBBBBBBH' and binascii.crc_hqx(body, 0xFFFF) as an independent CRC):
 * RTK fixed, 24 SV, iTOW 293433250, lon 142680987 + 61e-9, lat 408518123 + 45e-9,
 * height 70123 mm + 0.4 mm, hMSL 22000 mm, hAcc 14.0 mm, vAcc 21.0 mm, 2024-06-12 09:30:15.250, seq 7.
 */
const EXAMPLE = Uint8Array.from([
  0x01, 0x04, 0x03, 0x18, 0xa2, 0x6f, 0x7d, 0x11, 0x9b, 0x23, 0x81, 0x08, 0xeb, 0x7d, 0x59, 0x18,
  0xeb, 0x11, 0x01, 0x00, 0xf0, 0x55, 0x00, 0x00, 0x3d, 0x2d, 0x04, 0x00, 0x8c, 0x00, 0x00, 0x00,
  0xd2, 0x00, 0x00, 0x00, 0xe8, 0x07, 0x06, 0x0c, 0x09, 0x1e, 0x0f, 0x07, 0xfa, 0x00, 0x78, 0x7e,
]);

describe('RTK characteristic layout v1', () => {
  it('uses CRC-16/CCITT-FALSE with its published check value', () => {
    expect(crc16CcittFalse(ascii('123456789'))).toBe(0x29b1);
  });

  it('decodes the spec example to full precision', () => {
    const value = decodeRtkCharacteristic(EXAMPLE);
    expect(value).toMatchObject({ version: 1, fixType: 4, utcValid: true, highPrecision: true, numSV: 24, iTOW_ms: 293433250, seq: 7 });
    expect(value.lat_deg).toBeCloseTo(40.851812345, 12);
    expect(value.lon_deg).toBeCloseTo(14.268098761, 12);
    expect(value.height_m).toBeCloseTo(70.1234, 9);
    expect(value.hMSL_m).toBeCloseTo(22.0, 9);
    expect(value.hAcc_m).toBeCloseTo(0.014, 12);
    expect(value.vAcc_m).toBeCloseTo(0.021, 12);
    expect(value.utc).toEqual({ year: 2024, month: 6, day: 12, hour: 9, min: 30, sec: 15, ms: 250 });
  });

  it('becomes an RTK fixed FixRecord with both heights and the UTC time', () => {
    const [result] = new RtkCharacteristicDecoder().push(EXAMPLE, 3.5);
    expect(result?.fix).toMatchObject({
      type: 'fix', t: 3.5, fix: 'fixed', satellites: 24, gnss_time: '2024-06-12T09:30:15.250Z', source: 'rtk-characteristic',
    });
    expect(result?.fix?.alt).toBeCloseTo(22.0, 9);
    expect(result?.fix?.alt_ellipsoid).toBeCloseTo(70.1234, 9);
    expect(result?.fix?.hacc).toBeCloseTo(0.014, 12);
  });

  it('encodes the spec example byte for byte', () => {
    const encoded = encodeRtkCharacteristic({
      fixType: 4, numSV: 24, iTOW_ms: 293433250, lat_deg: 40.851812345, lon_deg: 14.268098761,
      height_m: 70.1234, hMSL_m: 22.0, hAcc_m: 0.014, vAcc_m: 0.021,
      utc: { year: 2024, month: 6, day: 12, hour: 9, min: 30, sec: 15, ms: 250 }, seq: 7,
    });
    expect([...encoded]).toEqual([...EXAMPLE]);
  });

  it('refuses a wrong length, a wrong version and a corrupted byte', () => {
    const reasons = (bytes: Uint8Array) => {
      try {
        decodeRtkCharacteristic(bytes);
        return 'accepted';
      } catch (error) {
        return (error as RtkCharacteristicError).reason;
      }
    };
    expect(reasons(EXAMPLE.subarray(0, 47))).toBe('length');
    const v2 = EXAMPLE.slice();
    v2[0] = 2;
    expect(reasons(v2)).toBe('version');
    fc.assert(fc.property(fc.integer({ min: 1, max: 47 }), fc.integer({ min: 1, max: 255 }), (index, flip) => {
      const damaged = EXAMPLE.slice();
      damaged[index] = (damaged[index] as number) ^ flip;
      expect(reasons(damaged)).toBe('crc');
    }));
  });

  it('refuses latitude 91 and "no fix" with reasons, and drops a value read twice', () => {
    const base = { fixType: 4, numSV: 10, iTOW_ms: 1, lon_deg: 14, height_m: 1, hMSL_m: 1, hAcc_m: 0.01, vAcc_m: 0.01, utc: null };
    const decoder = new RtkCharacteristicDecoder();
    expect(decoder.push(encodeRtkCharacteristic({ ...base, lat_deg: 91, seq: 1 }), 0)[0]?.rejection?.reason).toBe('latitude-out-of-range');
    expect(decoder.push(encodeRtkCharacteristic({ ...base, lat_deg: 40, fixType: 0, seq: 2 }), 0)[0]?.rejection?.reason).toBe('no-fix');
    const value = encodeRtkCharacteristic({ ...base, lat_deg: 40, seq: 3 });
    expect(decoder.push(value, 0)[0]?.fix?.lat).toBeCloseTo(40, 12);
    expect(decoder.push(value, 1)).toEqual([]);
    decoder.push(encodeRtkCharacteristic({ ...base, lat_deg: 40, seq: 6 }), 2);
    expect(decoder.lostEpochs).toBe(2);
  });
});
