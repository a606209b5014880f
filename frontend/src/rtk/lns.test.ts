import { describe, expect, it } from 'vitest';
import { decodeLocationAndSpeed, decodePositionQuality, LnsDecoder } from './lns.ts';

/** Location and Speed, packed by hand from the GSS field table: flags 0x00CC = Location (bit 2)
 * + Elevation (bit 3) + UTC Time (bit 6) + Position Status 1 "position ok" (bits 7-8);
 * lat 40.8518000 deg = 408518000 = 0x18597D70, lon 14.2681000 = 142681000 = 0x088123A8,
 * elevation 22.12 m = 2212 = 0x0008A4 (sint24), UTC 2024-06-12 09:30:15 (year 0x07E8). */
const LOCATION = Uint8Array.from([
  0xcc, 0x00, 0x70, 0x7d, 0x59, 0x18, 0xa8, 0x23, 0x81, 0x08, 0xa4, 0x08, 0x00,
  0xe8, 0x07, 0x06, 0x0c, 0x09, 0x1e, 0x0f,
]);
/** Position Quality: flags 0x0018 = EHPE (bit 3) + EVPE (bit 4); EHPE 1.40 m = 140, EVPE 2.10 m = 210. */
const QUALITY = Uint8Array.from([0x18, 0x00, 0x8c, 0x00, 0x00, 0x00, 0xd2, 0x00, 0x00, 0x00]);

describe('LNS Location and Speed (0x2A67)', () => {
  it('reads the fields its flags announce, in GSS order', () => {
    expect(decodeLocationAndSpeed(LOCATION)).toMatchObject({
      lat: 40.8518, lon: 14.2681, elevation_m: 22.12, utc: '2024-06-12T09:30:15.000Z', positionStatus: 1,
      speed_mps: null, heading_deg: null,
    });
  });

  it('skips speed, distance, heading and rolling time when they are present', () => {
    // flags 0x00B7: speed (bit 0), total distance (1), location (2), heading (4), rolling time (5), status 1
    const bytes = Uint8Array.from([
      0xb7, 0x00, 0x2c, 0x01, /* 3.00 m/s */ 0x10, 0x27, 0x00, /* 1000.0 m */
      0x70, 0x7d, 0x59, 0x18, 0xa8, 0x23, 0x81, 0x08, 0x28, 0x23, /* 90.00 deg */ 0x05,
    ]);
    expect(decodeLocationAndSpeed(bytes)).toMatchObject({
      speed_mps: 3, totalDistance_m: 1000, lat: 40.8518, lon: 14.2681, heading_deg: 90, rollingTime_s: 5, elevation_m: null,
    });
  });

  it('reads a negative elevation as sint24', () => {
    const bytes = Uint8Array.from([0x8c, 0x00, 0x70, 0x7d, 0x59, 0x18, 0xa8, 0x23, 0x81, 0x08, 0x2e, 0xfb, 0xff]);
    expect(decodeLocationAndSpeed(bytes).elevation_m).toBe(-12.34);
  });
});

describe('LNS decoder', () => {
  it('gives a fix with EHPE/EVPE of the latest Position Quality as hacc/vacc', () => {
    expect(decodePositionQuality(QUALITY)).toMatchObject({ ehpe_m: 1.4, evpe_m: 2.1 });
    const decoder = new LnsDecoder();
    expect(decoder.pushPositionQuality(QUALITY, 1)).toEqual([]);
    const [result] = decoder.pushLocationAndSpeed(LOCATION, 2);
    expect(result?.fix).toMatchObject({ lat: 40.8518, lon: 14.2681, alt: 22.12, hacc: 1.4, vacc: 2.1, fix: 'single', gnss_time: '2024-06-12T09:30:15.000Z' });
  });

  it('does not apply a Position Quality older than five seconds', () => {
    const decoder = new LnsDecoder();
    decoder.pushPositionQuality(QUALITY, 0);
    expect(decoder.pushLocationAndSpeed(LOCATION, 10)[0]?.fix?.hacc).toBeNull();
  });

  it('refuses a value shorter than its flags say, "no position" and "last known" with reasons', () => {
    const decoder = new LnsDecoder();
    expect(decoder.pushLocationAndSpeed(LOCATION.subarray(0, 8), 0)[0]?.rejection?.reason).toBe('malformed');
    const noPosition = LOCATION.slice();
    noPosition[0] = 0x4c; // status bits 0
    expect(decoder.pushLocationAndSpeed(noPosition, 0)[0]?.rejection?.reason).toBe('no-fix');
    const lastKnown = LOCATION.slice();
    lastKnown[0] = 0xcc;
    lastKnown[1] = 0x01; // status 3 = bits 7 and 8
    expect(decoder.pushLocationAndSpeed(lastKnown, 0)[0]?.rejection?.reason).toBe('stale-position');
  });

  it('refuses latitude 91 with a reason', () => {
    const bytes = LOCATION.slice();
    new DataView(bytes.buffer).setInt32(2, 910000000, true);
    expect(new LnsDecoder().pushLocationAndSpeed(bytes, 0)[0]?.rejection?.reason).toBe('latitude-out-of-range');
  });
});
