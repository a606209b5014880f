/**
 * The Nordic UART Service transport: a byte pipe on which a receiver interleaves NMEA sentences,
 * UBX frames and (when corrections are echoed or a base streams) RTCM 3 frames, split across
 * notifications at arbitrary points.
 *
 * `GnssByteStream` frames the bytes. It buffers until a frame is complete, checks it (NMEA XOR,
 * UBX Fletcher-8, RTCM 3 CRC-24Q) and on any failure drops one byte and rescans, so garbage, a
 * truncated frame, a UBX length of 65535 or a bad checksum cost the bytes of that frame only, and
 * every frame behind them is still found. Its output depends on the bytes alone, never on where
 * they were split. `NusDecoder` turns the frames into FixRecords.
 */

import type { FixOrRejection, FixRecord, FixRejection } from './fix.ts';
import { decodeNmeaBody, NmeaFixAssembler } from './nmea.ts';
import { decodeUbx, UbxFixAssembler, UBX_SYNC_1, UBX_SYNC_2 } from './ubx.ts';

/** Longest sentence accepted, `$` to the last checksum digit. NMEA 0183 allows 82 characters with
 * CR LF; high-precision vendors (Trimble, Unicore) go to ~100, so 200 leaves room without letting
 * a lost terminator swallow the stream. */
export const NMEA_MAX_LENGTH = 200;
/** Longest UBX payload accepted. The messages a rover streams are far shorter (NAV-PVT 92,
 * NAV-SAT 8+12*n, RXM-RAWX 16+32*n for n <= 128 is 4112); a larger length field is taken for
 * corruption at once, instead of holding the stream back until 64 KiB have arrived. */
export const UBX_MAX_PAYLOAD = 8192;

export type SkipReason =
  | 'garbage'
  | 'nmea-no-checksum'
  | 'nmea-bad-checksum'
  | 'nmea-malformed'
  | 'nmea-too-long'
  | 'ubx-bad-length'
  | 'ubx-bad-checksum'
  | 'rtcm-bad-crc';

export interface StreamSink {
  nmea(body: string, t: number): void;
  ubx(cls: number, id: number, payload: Uint8Array, t: number): void;
  rtcm(messageType: number, frame: Uint8Array, t: number): void;
  skip(reason: SkipReason, bytes: number, t: number): void;
}

/** CRC-24Q (RTCM 10403.3 §4.2, polynomial 0x1864CFB), used by RTCM 3 frames. */
const CRC24Q_TABLE = (() => {
  const table = new Uint32Array(256);
  for (let i = 0; i < 256; i++) {
    let crc = i << 16;
    for (let bit = 0; bit < 8; bit++) {
      crc <<= 1;
      if (crc & 0x1000000) crc ^= 0x1864cfb;
    }
    table[i] = crc & 0xffffff;
  }
  return table;
})();

export function crc24q(bytes: Uint8Array, start: number, end: number): number {
  let crc = 0;
  for (let i = start; i < end; i++) {
    crc = ((crc << 8) & 0xffffff) ^ (CRC24Q_TABLE[((crc >> 16) ^ (bytes[i] as number)) & 0xff] as number);
  }
  return crc;
}

const DOLLAR = 0x24, STAR = 0x2a, CR = 0x0d, LF = 0x0a, RTCM_PREAMBLE = 0xd3;

const hexValue = (b: number): number => {
  if (b >= 0x30 && b <= 0x39) return b - 0x30;
  if (b >= 0x41 && b <= 0x46) return b - 0x37;
  if (b >= 0x61 && b <= 0x66) return b - 0x57;
  return -1;
};

/** Sentence types whose text is decoded; others are verified and counted only. */
const DECODED_NMEA = new Set(['GGA', 'GST', 'RMC', 'GSA']);

export interface StreamCounters {
  bytes: number;
  nmea: number;
  ubx: number;
  rtcm: number;
  skippedBytes: number;
  skips: Partial<Record<SkipReason, number>>;
}

export class GnssByteStream {
  private buf = new Uint8Array(4096);
  private start = 0;
  private end = 0;
  private garbageRun = 0;
  readonly counters: StreamCounters = { bytes: 0, nmea: 0, ubx: 0, rtcm: 0, skippedBytes: 0, skips: {} };

  /** Appends a chunk and reports every frame it completes, in stream order. */
  push(chunk: Uint8Array, t: number, sink: StreamSink): void {
    this.counters.bytes += chunk.length;
    this.append(chunk);
    this.scan(t, sink);
  }

  /** Forgets buffered bytes (the link dropped: what follows is a new stream). */
  reset(t: number, sink?: StreamSink): void {
    const pending = this.end - this.start;
    if (pending > 0 && sink) this.skip('garbage', pending, t, sink);
    this.flushGarbage(t, sink);
    this.start = this.end = 0;
  }

  /** Bytes held while waiting for the rest of a frame. */
  get pendingBytes(): number {
    return this.end - this.start;
  }

  private append(chunk: Uint8Array): void {
    const pending = this.end - this.start;
    if (this.end + chunk.length > this.buf.length) {
      if (pending + chunk.length <= this.buf.length && this.start > 0) {
        this.buf.copyWithin(0, this.start, this.end);
      } else {
        const grown = new Uint8Array(Math.max(this.buf.length * 2, pending + chunk.length));
        grown.set(this.buf.subarray(this.start, this.end));
        this.buf = grown;
      }
      this.start = 0;
      this.end = pending;
    }
    this.buf.set(chunk, this.end);
    this.end += chunk.length;
  }

  private skip(reason: SkipReason, bytes: number, t: number, sink: StreamSink | undefined): void {
    this.counters.skippedBytes += bytes;
    this.counters.skips[reason] = (this.counters.skips[reason] ?? 0) + bytes;
    sink?.skip(reason, bytes, t);
  }

  private flushGarbage(t: number, sink: StreamSink | undefined): void {
    if (this.garbageRun > 0) {
      this.skip('garbage', this.garbageRun, t, sink);
      this.garbageRun = 0;
    }
  }

  private scan(t: number, sink: StreamSink): void {
    const buf = this.buf;
    let i = this.start;
    const end = this.end;
    scanning: while (i < end) {
      const b = buf[i] as number;
      if (b === DOLLAR) {
        // NMEA: printable characters up to '*' and two hex digits.
        let sum = 0;
        let j = i + 1;
        for (; ; j++) {
          if (j >= end) break scanning; // incomplete: wait for more bytes
          const c = buf[j] as number;
          if (c === STAR) break;
          if (c === CR || c === LF) {
            this.flushGarbage(t, sink);
            this.skip('nmea-no-checksum', j - i, t, sink);
            i = j;
            continue scanning;
          }
          if (c < 0x20 || c > 0x7e || c === DOLLAR || j - i >= NMEA_MAX_LENGTH) {
            this.flushGarbage(t, sink);
            this.skip(j - i >= NMEA_MAX_LENGTH ? 'nmea-too-long' : 'nmea-malformed', j - i, t, sink);
            i = j;
            continue scanning;
          }
          sum ^= c;
        }
        if (j + 2 >= end) break; // checksum digits not here yet
        const hi = hexValue(buf[j + 1] as number), lo = hexValue(buf[j + 2] as number);
        this.flushGarbage(t, sink);
        if (hi < 0 || lo < 0) {
          this.skip('nmea-malformed', j + 1 - i, t, sink);
          i = j + 1;
          continue;
        }
        if (((hi << 4) | lo) !== sum) {
          this.skip('nmea-bad-checksum', j + 3 - i, t, sink);
          i = j + 3;
          continue;
        }
        this.counters.nmea++;
        // Address field: talker (2) + type (3) at i+1..i+5, then ','.
        if (j - i > 6 && DECODED_NMEA.has(String.fromCharCode(buf[i + 3] as number, buf[i + 4] as number, buf[i + 5] as number))) {
          let body = '';
          for (let k = i + 1; k < j; k++) body += String.fromCharCode(buf[k] as number);
          sink.nmea(body, t);
        }
        i = j + 3;
        continue;
      }
      if (b === UBX_SYNC_1) {
        if (i + 1 >= end) break;
        if (buf[i + 1] === UBX_SYNC_2) {
          if (i + 6 > end) break;
          const length = (buf[i + 4] as number) | ((buf[i + 5] as number) << 8);
          if (length > UBX_MAX_PAYLOAD) {
            this.flushGarbage(t, sink);
            this.skip('ubx-bad-length', 1, t, sink);
            i += 1;
            continue;
          }
          const total = length + 8;
          if (i + total > end) break;
          let a = 0, c = 0;
          for (let k = i + 2; k < i + 6 + length; k++) {
            a = (a + (buf[k] as number)) & 0xff;
            c = (c + a) & 0xff;
          }
          this.flushGarbage(t, sink);
          if (a !== buf[i + 6 + length] || c !== buf[i + 7 + length]) {
            this.skip('ubx-bad-checksum', 1, t, sink);
            i += 1;
            continue;
          }
          this.counters.ubx++;
          sink.ubx(buf[i + 2] as number, buf[i + 3] as number, buf.subarray(i + 6, i + 6 + length), t);
          i += total;
          continue;
        }
      } else if (b === RTCM_PREAMBLE) {
        if (i + 3 > end) break;
        const b1 = buf[i + 1] as number;
        if ((b1 & 0xfc) === 0) {
          const length = ((b1 & 0x03) << 8) | (buf[i + 2] as number);
          const total = length + 6;
          if (i + total > end) break;
          const crc = crc24q(buf, i, i + 3 + length);
          const given = ((buf[i + 3 + length] as number) << 16) | ((buf[i + 4 + length] as number) << 8) | (buf[i + 5 + length] as number);
          this.flushGarbage(t, sink);
          if (crc !== given) {
            this.skip('rtcm-bad-crc', 1, t, sink);
            i += 1;
            continue;
          }
          this.counters.rtcm++;
          const messageType = length >= 2 ? (((buf[i + 3] as number) << 4) | ((buf[i + 4] as number) >> 4)) : 0;
          sink.rtcm(messageType, buf.subarray(i, i + total), t);
          i += total;
          continue;
        }
      }
      // Not the start of any frame: one byte of garbage (CR/LF between sentences included).
      if (b !== CR && b !== LF) this.garbageRun++;
      i++;
    }
    this.flushGarbage(t, sink);
    this.start = i;
    if (this.start === this.end) this.start = this.end = 0;
  }
}

/** A skipped stretch of bytes or a refused message, as the connection status reports it. */
export interface StreamProblem {
  reason: SkipReason | 'ubx-bad-length';
  bytes: number;
  t: number;
}

export interface NusDecoderEvents {
  onRejection?(rejection: FixRejection): void;
  onSkip?(problem: StreamProblem): void;
  onMessage?(kind: 'nmea' | 'ubx' | 'rtcm', t: number): void;
}

/**
 * NUS byte stream -> FixRecords. When the stream carries UBX NAV-PVT, fixes come from UBX only
 * (NMEA of the same epochs is verified and counted but not turned into a second, coarser record).
 */
export class NusDecoder {
  readonly stream = new GnssByteStream();
  private readonly nmea: NmeaFixAssembler;
  private readonly ubx: UbxFixAssembler;
  private seenNavPvt = false;
  private out: FixRecord[] = [];
  private readonly sink: StreamSink;

  constructor(private readonly events: NusDecoderEvents = {}, sourcePrefix = 'nus') {
    this.nmea = new NmeaFixAssembler(`${sourcePrefix}/nmea`);
    this.ubx = new UbxFixAssembler(`${sourcePrefix}/ubx`);
    this.sink = {
      nmea: (body, t) => {
        this.events.onMessage?.('nmea', t);
        const message = decodeNmeaBody(body);
        if ('error' in message) return;
        const results = this.nmea.push(message, t);
        if (!this.seenNavPvt) this.collect(results);
      },
      ubx: (cls, id, payload, t) => {
        this.events.onMessage?.('ubx', t);
        const message = decodeUbx(cls, id, payload);
        if (message === null) return;
        if ('error' in message) {
          this.events.onSkip?.({ reason: 'ubx-bad-length', bytes: payload.length + 8, t });
          return;
        }
        if (message.type === 'NAV-PVT') this.seenNavPvt = true;
        this.collect(this.ubx.push(message, t));
      },
      rtcm: (_type, _frame, t) => this.events.onMessage?.('rtcm', t),
      skip: (reason, bytes, t) => this.events.onSkip?.({ reason, bytes, t }),
    };
  }

  push(chunk: Uint8Array, t: number): FixRecord[] {
    this.out = [];
    this.stream.push(chunk, t, this.sink);
    return this.out;
  }

  /** Emits epochs still waiting for their companion message (end of a log). */
  flush(): FixRecord[] {
    this.out = [];
    this.collect(this.ubx.flush());
    const nmea = this.nmea.flush();
    if (!this.seenNavPvt) this.collect(nmea);
    return this.out;
  }

  /** The link dropped: partial frames and half-assembled epochs are discarded. */
  reset(t: number): void {
    this.stream.reset(t, this.sink);
    this.nmea.reset();
    this.ubx.reset();
  }

  private collect(results: FixOrRejection[]): void {
    for (const result of results) {
      if (result.fix) this.out.push(result.fix);
      else if (result.rejection) this.events.onRejection?.(result.rejection);
    }
  }
}
