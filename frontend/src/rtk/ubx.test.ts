import { describe, expect, it } from 'vitest';
import type { FixRecord } from '../session/types.ts';
import type { FixRejection } from './fix.ts';
import { NusDecoder } from './nus.ts';
import { concatBytes, gnssLog, gpsdTpvs, referenceDecode } from './test-support.ts';
import { ubxChecksum, ubxFrame } from './ubx.ts';

function decodeAll(bytes: Uint8Array): { fixes: FixRecord[]; rejections: FixRejection[]; decoder: NusDecoder } {
  const rejections: FixRejection[] = [];
  const decoder = new NusDecoder({ onRejection: (r) => rejections.push(r) });
  const fixes = [...decoder.push(bytes, 0), ...decoder.flush()];
  return { fixes, rejections, decoder };
}

/** The NAV-PVT frames of a real log, as found by pyubx2. */
function navPvtFrames(log: string): Uint8Array[] {
  const bytes = gnssLog(log);
  const reference = referenceDecode(log);
  return reference.frames
    .map(([offset, length]) => bytes.slice(offset, offset + length))
    .filter((f) => f[0] === 0xb5 && f[2] === 0x01 && f[3] === 0x07);
}

describe('UBX checksum', () => {
  it('matches the Fletcher-8 bytes of every NAV-PVT frame of a real ZED-F9P log', () => {
    const frames = navPvtFrames('gpsd-testlogs/ublox-zed-f9p-rtk.log');
    expect(frames).toHaveLength(10);
    for (const frame of frames) {
      expect(ubxChecksum(frame, 2, frame.length - 2)).toEqual([frame[frame.length - 2], frame[frame.length - 1]]);
    }
  });
});

describe('NAV-PVT against pyubx2 and gpsd (ZED-F9P RTK float, Austria)', () => {
  const log = 'gpsd-testlogs/ublox-zed-f9p-rtk.log';
  const { fixes } = decodeAll(gnssLog(log));
  const reference = referenceDecode(log).pvt;

  it('decodes every NAV-PVT with pyubx2 values and RTK float from carrSoln', () => {
    expect(fixes).toHaveLength(reference.length);
    fixes.forEach((fix, i) => {
      const ref = reference[i]!;
      expect(ref.carrSoln).toBe(1);
      expect(fix.fix).toBe('float');
      expect(Math.abs(fix.lat - ref.lat)).toBeLessThan(1e-10);
      expect(Math.abs(fix.lon - ref.lon)).toBeLessThan(1e-10);
      expect(fix.alt_ellipsoid).toBeCloseTo(ref.height_mm / 1000, 9);
      expect(fix.alt).toBeCloseTo(ref.hMSL_mm / 1000, 9);
      expect(fix.hacc).toBeCloseTo(ref.hAcc_mm / 1000, 9);
      expect(fix.vacc).toBeCloseTo(ref.vAcc_mm / 1000, 9);
      expect(fix.satellites).toBe(ref.numSV);
    });
  });

  it('agrees with gpsd on time, position, heights, hAcc and RTK float status', () => {
    const tpvs = new Map(gpsdTpvs('ublox-zed-f9p-rtk.log').filter((t) => t.time).map((t) => [t.time, t]));
    let compared = 0;
    for (const fix of fixes) {
      const tpv = tpvs.get(fix.gnss_time as string);
      if (!tpv) continue;
      compared++;
      expect(tpv.status).toBe(4); // gpsd STATUS_RTK_FLT
      expect(Math.abs(fix.lat - (tpv.lat as number))).toBeLessThan(1e-9);
      expect(Math.abs(fix.lon - (tpv.lon as number))).toBeLessThan(1e-9);
      expect(Math.abs((fix.alt_ellipsoid as number) - (tpv.altHAE as number))).toBeLessThan(1e-4);
      expect(Math.abs((fix.alt as number) - (tpv.altMSL as number))).toBeLessThan(1e-4);
      expect(Math.abs((fix.hacc as number) - (tpv.eph as number))).toBeLessThan(1e-4);
    }
    expect(compared).toBeGreaterThanOrEqual(9);
  });
});

describe('NAV-HPPOSLLH combined with NAV-PVT (ZED-F9P HPG, Dunedin)', () => {
  const log = 'gpsd-testlogs/ublox-zed-f9p-hp.log';
  const { fixes } = decodeAll(gnssLog(log));
  const hppos = new Map(referenceDecode(log).hppos.map((h) => [h.iTOW, h]));

  it('uses the high-precision position, heights and accuracies of the same epoch', () => {
    const combined = fixes.filter((f) => f.source?.endsWith('+HPPOSLLH'));
    // The first epoch goes out before the stream has shown NAV-HPPOSLLH or NAV-EOE.
    expect(combined).toHaveLength(fixes.length - 1);
    const references = [...hppos.values()].slice(1);
    combined.forEach((fix, i) => {
      const ref = references[i]!;
      expect(Math.abs(fix.lat - ref.lat)).toBeLessThan(1e-9);
      expect(Math.abs(fix.lon - ref.lon)).toBeLessThan(1e-9);
      expect(fix.alt_ellipsoid).toBeCloseTo(ref.height_mm / 1000, 7);
      expect(fix.alt).toBeCloseTo(ref.hMSL_mm / 1000, 7);
      expect(fix.hacc).toBeCloseTo(ref.hAcc_mm / 1000, 7);
      expect(fix.vacc).toBeCloseTo(ref.vAcc_mm / 1000, 7);
    });
  });

  it('agrees with gpsd on the 1e-9 degree position', () => {
    const tpvs = new Map(gpsdTpvs('ublox-zed-f9p-hp.log').filter((t) => t.time).map((t) => [t.time, t]));
    let compared = 0;
    for (const fix of fixes.slice(1)) {
      const tpv = tpvs.get(fix.gnss_time as string);
      if (!tpv) continue;
      compared++;
      expect(Math.abs(fix.lat - (tpv.lat as number))).toBeLessThan(1e-9);
      expect(Math.abs(fix.lon - (tpv.lon as number))).toBeLessThan(1e-9);
      expect(Math.abs((fix.hacc as number) - (tpv.eph as number))).toBeLessThan(1e-3);
    }
    expect(compared).toBeGreaterThan(20);
  });
});

describe('UBX bad input', () => {
  const [pvtA, pvtB] = navPvtFrames('gpsd-testlogs/ublox-zed-f9p-rtk.log') as [Uint8Array, Uint8Array];

  it('keeps the frames pyubx2 accepts in its deliberately corrupted capture', () => {
    const log = 'pyubx2-testdata/pygpsdata-BADCK2.log';
    const { decoder, fixes } = decodeAll(gnssLog(log));
    const reference = referenceDecode(log);
    expect(decoder.stream.counters.ubx).toBe(reference.counts.ubx);
    expect(fixes).toHaveLength(reference.pvt.length);
  });

  it('skips a UBX header announcing 65535 bytes without holding back the frames after it', () => {
    const bogus = Uint8Array.from([0xb5, 0x62, 0x01, 0x07, 0xff, 0xff, 1, 2, 3, 4, 5]);
    const decoder = new NusDecoder();
    expect(decoder.push(concatBytes([bogus, pvtA]), 1)).toHaveLength(1);
    expect(decoder.stream.pendingBytes).toBe(0);
    expect(decoder.push(pvtB, 2)).toHaveLength(1);
  });

  it('recovers the next frame after a truncated one', () => {
    const { fixes } = decodeAll(concatBytes([pvtA.subarray(0, 40), pvtB]));
    expect(fixes).toHaveLength(1);
    expect(fixes[0]!.gnss_time).not.toBeNull();
  });

  it('skips a frame with one flipped payload bit', () => {
    const broken = pvtA.slice();
    broken[30] = (broken[30] as number) ^ 0x10;
    const { fixes, decoder } = decodeAll(concatBytes([broken, pvtB]));
    expect(fixes).toHaveLength(1);
    expect(decoder.stream.counters.skips['ubx-bad-checksum']).toBeGreaterThan(0);
  });

  it('refuses latitude 91 and a fix the receiver flags as not OK, with reasons', () => {
    const payload = pvtA.slice(6, 6 + 92);
    const view = new DataView(payload.buffer);
    view.setInt32(28, 910000000, true);
    const noFix = pvtA.slice(6, 6 + 92);
    noFix[21] = (noFix[21] as number) & ~0x01; // gnssFixOK cleared
    const { fixes, rejections } = decodeAll(concatBytes([ubxFrame(1, 7, payload), ubxFrame(1, 7, noFix)]));
    expect(fixes).toEqual([]);
    expect(rejections.map((r) => r.reason)).toEqual(['latitude-out-of-range', 'no-fix']);
  });

  it('refuses a NAV-PVT of the wrong length', () => {
    const { fixes } = decodeAll(ubxFrame(1, 7, pvtA.slice(6, 6 + 84)));
    expect(fixes).toEqual([]);
  });
});
