import { describe, expect, it } from 'vitest';
import type { BleRecord, FixRecord } from '../session/types.ts';
import { BleFixDecoder, bytesToBase64, transportOf } from './decoder.ts';
import { NusDecoder } from './nus.ts';
import { encodeRtkCharacteristic } from './rtk-characteristic.ts';
import { gnssLog } from './test-support.ts';
import { LNS_LOCATION_AND_SPEED, LNS_SERVICE, NUS_SERVICE, NUS_TX_CHARACTERISTIC, RTK_CHARACTERISTIC, RTK_SERVICE } from './uuids.ts';

const ble = (t: number, service: string, characteristic: string, bytes: Uint8Array): BleRecord => ({
  type: 'ble', t, service, characteristic, data: bytesToBase64(bytes),
});

describe('BleFixDecoder', () => {
  it('routes short and long UUID forms alike', () => {
    expect(transportOf('0x1819', '2A67')).toBe('lns');
    expect(transportOf(LNS_SERVICE, LNS_LOCATION_AND_SPEED)).toBe('lns');
    expect(transportOf(NUS_SERVICE.toUpperCase(), NUS_TX_CHARACTERISTIC)).toBe('nus');
    expect(transportOf(RTK_SERVICE, RTK_CHARACTERISTIC)).toBe('rtk-characteristic');
    expect(transportOf('180f', '2a19')).toBeNull();
  });

  it('decodes a session log interleaving a NUS stream, RTK characteristic values and foreign records', () => {
    const log = gnssLog('gpsd-testlogs/ublox-zed-f9p-rtk.log');
    const records: BleRecord[] = [];
    let t = 0;
    for (let i = 0; i < log.length; i += 20) {
      records.push(ble((t += 0.01), NUS_SERVICE, NUS_TX_CHARACTERISTIC, log.subarray(i, i + 20)));
      if (i % 2000 === 0) {
        records.push(ble((t += 0.01), RTK_SERVICE, RTK_CHARACTERISTIC, encodeRtkCharacteristic({
          fixType: 4, numSV: 20, iTOW_ms: i, lat_deg: 40.85, lon_deg: 14.26, height_m: 70, hMSL_m: 22, hAcc_m: 0.014, vAcc_m: 0.02, utc: null, seq: i / 2000,
        })));
        records.push(ble((t += 0.01), '180f', '2a19', Uint8Array.of(99)));
      }
    }
    const decoder = new BleFixDecoder();
    const fixes: FixRecord[] = [];
    for (const record of records) fixes.push(...decoder.push(record));
    fixes.push(...decoder.flush());

    const nusAlone = new NusDecoder();
    const expectedNus = [...nusAlone.push(log, 0), ...nusAlone.flush()];
    const fromNus = fixes.filter((f) => f.source?.startsWith('nus/'));
    expect(fromNus.map((f) => [f.lat, f.lon, f.hacc])).toEqual(expectedNus.map((f) => [f.lat, f.lon, f.hacc]));
    expect(fixes.filter((f) => f.source === 'rtk-characteristic')).toHaveLength(5);
    expect(decoder.stats.values.unrouted).toBe(5);
    // Each fix carries the arrival time of the record that completed it.
    for (const fix of fixes) expect(records.some((r) => r.t === fix.t)).toBe(true);
  });

  it('reports a refused fix through lastRejection', () => {
    const decoder = new BleFixDecoder();
    const bad = encodeRtkCharacteristic({ fixType: 4, numSV: 1, iTOW_ms: 0, lat_deg: 91, lon_deg: 0, height_m: 0, hMSL_m: 0, hAcc_m: 0, vAcc_m: 0, seq: 0 });
    expect(decoder.push(ble(1, RTK_SERVICE, RTK_CHARACTERISTIC, bad))).toEqual([]);
    expect(decoder.lastRejection?.reason).toBe('latitude-out-of-range');
    expect(decoder.stats.rejections).toBe(1);
  });
});
