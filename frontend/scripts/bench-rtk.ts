/**
 * RTK parsing benchmark: throughput of the receiver parsers on real logs, in Node.
 *
 * For each log: (a) the NUS byte-stream decoder fed the whole file, (b) the same bytes in 20-byte
 * notifications (the default ATT payload), (c) the replay path, `BleFixDecoder.push` on base64
 * `ble` records of 20 bytes as a session log holds them (base64 decoding included). Each case runs
 * for at least 1 s after a warm-up; MB/s = megabytes (1e6 bytes) of receiver data per second.
 *
 * Run: `cd frontend && npx tsx scripts/bench-rtk.ts`; prints the figures and writes
 * bench/out/rtk_parsing.json.
 */

import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import type { BleRecord } from '../src/session/types.ts';
import { BleFixDecoder, bytesToBase64 } from '../src/rtk/decoder.ts';
import { NusDecoder } from '../src/rtk/nus.ts';
import { gnssLog } from '../src/rtk/test-support.ts';
import { NUS_SERVICE, NUS_TX_CHARACTERISTIC } from '../src/rtk/uuids.ts';

const here = dirname(fileURLToPath(import.meta.url));
const OUT = resolve(here, '../../bench/out/rtk_parsing.json');

const LOGS = [
  ['google-gps-measurement-tools/NmeaUtils/MTV.Local1.ublox-F9K.20200206-181434.nmea', 'NMEA, ZED-F9K RTK drive'],
  ['gpsd-testlogs/ublox-zed-f9r.log', 'UBX + NMEA + RTCM 3 interleaved'],
  ['pygnssutils-testdata/pygpsdata-rtcm3.log', 'base station: RTCM 3 MSM7 + UBX + NMEA'],
  ['gpsd-testlogs/ublox-zed-f9p-hp.log', 'UBX NAV-PVT + NAV-HPPOSLLH'],
] as const;

function measure(bytesPerRun: number, run: () => number): { mb_per_s: number; runs: number; fixes: number } {
  let fixes = 0;
  for (let i = 0; i < 3; i++) fixes = run(); // warm-up
  let runs = 0;
  const start = performance.now();
  let elapsed = 0;
  while (elapsed < 1000 || runs < 3) {
    run();
    runs++;
    elapsed = performance.now() - start;
  }
  return { mb_per_s: (bytesPerRun * runs) / 1e6 / (elapsed / 1000), runs, fixes };
}

const results = [];
console.log('RTK parsing throughput (Node ' + process.version + ')');
console.log(`${'log'.padEnd(44)}${'MB'.padStart(7)}${'whole MB/s'.padStart(12)}${'20 B MB/s'.padStart(12)}${'replay MB/s'.padStart(13)}${'fixes'.padStart(7)}`);
for (const [path, what] of LOGS) {
  const log = gnssLog(path);
  const pieces: Uint8Array[] = [];
  for (let i = 0; i < log.length; i += 20) pieces.push(log.subarray(i, i + 20));
  const records: BleRecord[] = pieces.map((p, i) => ({ type: 'ble', t: i * 0.01, service: NUS_SERVICE, characteristic: NUS_TX_CHARACTERISTIC, data: bytesToBase64(p) }));
  const whole = measure(log.length, () => {
    const d = new NusDecoder();
    return d.push(log, 0).length + d.flush().length;
  });
  const notifications = measure(log.length, () => {
    const d = new NusDecoder();
    let n = 0;
    for (const p of pieces) n += d.push(p, 0).length;
    return n + d.flush().length;
  });
  const replay = measure(log.length, () => {
    const d = new BleFixDecoder();
    let n = 0;
    for (const r of records) n += d.push(r).length;
    return n + d.flush().length;
  });
  const name = path.split('/').at(-1) as string;
  console.log(`${name.slice(0, 43).padEnd(44)}${(log.length / 1e6).toFixed(3).padStart(7)}${whole.mb_per_s.toFixed(1).padStart(12)}${notifications.mb_per_s.toFixed(1).padStart(12)}${replay.mb_per_s.toFixed(1).padStart(13)}${String(whole.fixes).padStart(7)}`);
  results.push({ log: path, what, bytes: log.length, fixes: whole.fixes, whole_mb_per_s: whole.mb_per_s, notifications_20b_mb_per_s: notifications.mb_per_s, replay_records_mb_per_s: replay.mb_per_s });
}
mkdirSync(dirname(OUT), { recursive: true });
writeFileSync(OUT, JSON.stringify({ benchmark: 'rtk_parsing', node: process.version, results }, null, 2));
console.log(`written ${OUT}`);
