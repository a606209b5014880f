/**
 * The reference firmware's portable core (infra/firmware/campata-rtk-ble/rtk_packet.cpp), built
 * for the host with g++ and fed a real ZED-F9P log: every value it would notify must decode with
 * this page's RTK characteristic reader to what pyubx2 and gpsd decode from the same log, and the
 * receiver configuration it sends must be the UBX-CFG-VALSET frame pyubx2 builds.
 */

import { execFileSync } from 'node:child_process';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { decodeRtkCharacteristic, RtkCharacteristicDecoder } from './rtk-characteristic.ts';
import { gnssLogPath, gpsdTpvs, pythonExecutable, referenceDecode } from './test-support.ts';

const firmwareDir = resolve(fileURLToPath(import.meta.url), '../../../../infra/firmware');
describe('reference firmware core (host build)', () => {
  // g++ is a CI dependency: without it the build below throws and the suite fails, never skips.
  const binary = join(mkdtempSync(join(tmpdir(), 'campata-fw-')), 'rtk_packet_host');
  execFileSync('g++', ['-std=c++17', '-Wall', '-Wextra', '-Werror', '-O2', '-o', binary,
    join(firmwareDir, 'host/rtk_packet_host.cpp'), join(firmwareDir, 'campata-rtk-ble/rtk_packet.cpp')]);
  const log = 'gpsd-testlogs/ublox-zed-f9p-hp.log';
  const lines = execFileSync(binary, [gnssLogPath(log)], { encoding: 'utf8' }).trim().split('\n');
  const values = lines.filter((l) => !l.startsWith('cfg ')).map((hex) => Uint8Array.from(Buffer.from(hex, 'hex')));
  const reference = referenceDecode(log);

  it('packs one value per epoch with the NAV-HPPOSLLH position pyubx2 reads', () => {
    expect(values).toHaveLength(reference.pvt.length);
    const hppos = new Map(reference.hppos.map((h) => [h.iTOW, h]));
    for (const bytes of values) {
      const value = decodeRtkCharacteristic(bytes); // checks length, version, CRC
      const h = hppos.get(value.iTOW_ms)!;
      expect(value.highPrecision).toBe(true);
      expect(Math.abs(value.lat_deg - h.lat)).toBeLessThan(1e-9);
      expect(Math.abs(value.lon_deg - h.lon)).toBeLessThan(1e-9);
      expect(value.height_m).toBeCloseTo(h.height_mm / 1000, 7);
      expect(value.hMSL_m).toBeCloseTo(h.hMSL_mm / 1000, 7);
      expect(value.hAcc_m).toBeCloseTo(h.hAcc_mm / 1000, 7);
      expect(value.vAcc_m).toBeCloseTo(h.vAcc_mm / 1000, 7);
    }
    expect(values.map((v) => v[43])).toEqual(values.map((_, i) => i)); // seq counts epochs
  });

  it('stamps each value with the UTC time gpsd gives the epoch', () => {
    const times = new Set(gpsdTpvs('ublox-zed-f9p-hp.log').map((t) => t.time));
    const decoder = new RtkCharacteristicDecoder();
    const fixes = values.flatMap((v, i) => decoder.push(v, i)).map((r) => r.fix!);
    expect(fixes.every((f) => f.fix === 'single')).toBe(true);
    expect(fixes.filter((f) => times.has(f.gnss_time as string)).length).toBeGreaterThanOrEqual(fixes.length - 1);
  });

  it('configures the ZED-F9P with the CFG-VALSET frame pyubx2 builds', () => {
    const cfg = lines.find((l) => l.startsWith('cfg '))!.slice(4);
    const expected = execFileSync(pythonExecutable(), ['-c', [
      'from pyubx2 import UBXMessage, SET_LAYER_RAM, SET_LAYER_BBR',
      "keys = [('CFG_MSGOUT_UBX_NAV_PVT_UART1', 1), ('CFG_MSGOUT_UBX_NAV_HPPOSLLH_UART1', 1), ('CFG_MSGOUT_UBX_NAV_EOE_UART1', 1), ('CFG_UART1INPROT_RTCM3X', 1)]",
      'print(UBXMessage.config_set(SET_LAYER_RAM | SET_LAYER_BBR, 0, keys).serialize().hex())',
    ].join('\n')], { encoding: 'utf8' }).trim();
    expect(cfg).toBe(expected);
  });
});
