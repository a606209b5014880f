/**
 * `BleFixDecoder`: raw BLE values (the `ble` records of a session log) -> FixRecords.
 *
 * It routes each record by service and characteristic UUID to its transport parser (NUS byte
 * stream of NMEA/UBX/RTCM, LNS Location and Speed / Position Quality, the Campata RTK
 * characteristic) and keeps one parser state per characteristic, so a log interleaving several
 * receivers decodes each stream on its own. The live connection (connection.ts) and the replay
 * CLI use this same class: a recorded session decodes to the fixes the page saw.
 *
 *     const decoder = new BleFixDecoder();
 *     for (const record of bleRecords) fixes.push(...decoder.push(record));
 *     fixes.push(...decoder.flush());
 */

import type { BleRecord, FixRecord } from '../session/types.ts';
import type { FixOrRejection, FixRejection } from './fix.ts';
import { LnsDecoder } from './lns.ts';
import { NusDecoder, type StreamProblem } from './nus.ts';
import { RtkCharacteristicDecoder } from './rtk-characteristic.ts';
import {
  LNS_LOCATION_AND_SPEED, LNS_POSITION_QUALITY, LNS_SERVICE, normalizeUuid, NUS_SERVICE,
  NUS_TX_CHARACTERISTIC, RTK_CHARACTERISTIC, RTK_SERVICE,
} from './uuids.ts';

export type Transport = 'nus' | 'lns' | 'rtk-characteristic';

export interface DecoderStats {
  /** BLE values pushed, per transport. */
  values: Record<Transport | 'unrouted', number>;
  /** Complete verified messages: NMEA sentences, UBX frames, RTCM frames, LNS and RTK values. */
  messages: number;
  fixes: number;
  rejections: number;
  skippedBytes: number;
}

export interface BleFixDecoderOptions {
  /** Called for every candidate fix that was refused, with its reason. */
  onRejection?(rejection: FixRejection): void;
  /** Called for every stretch of stream bytes that was skipped (garbage, bad checksum...). */
  onSkip?(problem: StreamProblem & { characteristic: string }): void;
  /** Called for every verified message (for a messages-per-second figure). */
  onMessage?(t: number): void;
}

/** Standard base64 (RFC 4648 §4) -> bytes, in browsers and Node alike. */
export function base64ToBytes(text: string): Uint8Array {
  const binary = atob(text);
  const out = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; i++) out[i] = binary.charCodeAt(i);
  return out;
}

export function bytesToBase64(bytes: Uint8Array): string {
  let binary = '';
  for (let i = 0; i < bytes.length; i += 0x8000) {
    binary += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  }
  return btoa(binary);
}

/** Which transport a service/characteristic pair belongs to, or null when Campata does not read it. */
export function transportOf(service: string, characteristic: string): Transport | null {
  const s = normalizeUuid(service), c = normalizeUuid(characteristic);
  if (s === NUS_SERVICE && c === NUS_TX_CHARACTERISTIC) return 'nus';
  if (s === LNS_SERVICE && (c === LNS_LOCATION_AND_SPEED || c === LNS_POSITION_QUALITY)) return 'lns';
  if (s === RTK_SERVICE && c === RTK_CHARACTERISTIC) return 'rtk-characteristic';
  return null;
}

export class BleFixDecoder {
  /** Routing of each service/characteristic pair seen, with the normalised UUIDs. */
  private readonly routes = new Map<string, { transport: Transport | null; service: string; characteristic: string }>();
  private readonly nus = new Map<string, NusDecoder>();
  private readonly lns = new Map<string, LnsDecoder>();
  private readonly rtk = new Map<string, RtkCharacteristicDecoder>();
  /** The latest refused candidate, for a status line. */
  lastRejection: FixRejection | null = null;
  readonly stats: DecoderStats = {
    values: { nus: 0, lns: 0, 'rtk-characteristic': 0, unrouted: 0 },
    messages: 0, fixes: 0, rejections: 0, skippedBytes: 0,
  };

  constructor(private readonly options: BleFixDecoderOptions = {}) {}

  /** Decodes one record; returns the fixes it completes (often none, sometimes several). */
  push(record: BleRecord): FixRecord[] {
    return this.pushBytes(record.service, record.characteristic, base64ToBytes(record.data), record.t);
  }

  /** As `push`, for a value already in bytes (the live connection). */
  pushBytes(service: string, characteristic: string, bytes: Uint8Array, t: number): FixRecord[] {
    const key = `${service}|${characteristic}`;
    let route = this.routes.get(key);
    if (!route) {
      route = { transport: transportOf(service, characteristic), service: normalizeUuid(service), characteristic: normalizeUuid(characteristic) };
      this.routes.set(key, route);
    }
    const { transport, service: s, characteristic: c } = route;
    if (transport === null) {
      this.stats.values.unrouted++;
      return [];
    }
    this.stats.values[transport]++;
    switch (transport) {
      case 'nus': {
        const fixes = this.nusFor(s, c).push(bytes, t);
        this.stats.fixes += fixes.length;
        return fixes;
      }
      case 'lns': {
        const decoder = this.lnsFor(s);
        this.message(t);
        const results = c === LNS_POSITION_QUALITY ? decoder.pushPositionQuality(bytes, t) : decoder.pushLocationAndSpeed(bytes, t);
        return this.collect(results);
      }
      case 'rtk-characteristic': {
        let decoder = this.rtk.get(c);
        if (!decoder) this.rtk.set(c, (decoder = new RtkCharacteristicDecoder('rtk-characteristic')));
        this.message(t);
        return this.collect(decoder.push(bytes, t));
      }
    }
  }

  /** Emits epochs still waiting for a companion message (end of a recorded log). */
  flush(): FixRecord[] {
    const out: FixRecord[] = [];
    for (const decoder of this.nus.values()) out.push(...decoder.flush());
    this.stats.fixes += out.length;
    return out;
  }

  /** The link to a receiver dropped: partial frames of its streams are discarded. */
  reset(t = 0): void {
    for (const decoder of this.nus.values()) decoder.reset(t);
    for (const decoder of this.lns.values()) decoder.reset();
    for (const decoder of this.rtk.values()) decoder.reset();
  }

  private message(t: number): void {
    this.stats.messages++;
    this.options.onMessage?.(t);
  }

  private nusFor(service: string, characteristic: string): NusDecoder {
    const key = `${service}/${characteristic}`;
    let decoder = this.nus.get(key);
    if (!decoder) {
      decoder = new NusDecoder({
        onRejection: (rejection) => this.reject(rejection),
        onSkip: (problem) => {
          this.stats.skippedBytes += problem.bytes;
          this.options.onSkip?.({ ...problem, characteristic });
        },
        onMessage: (_kind, t) => this.message(t),
      }, 'nus');
      this.nus.set(key, decoder);
    }
    return decoder;
  }

  private lnsFor(service: string): LnsDecoder {
    let decoder = this.lns.get(service);
    if (!decoder) this.lns.set(service, (decoder = new LnsDecoder('lns')));
    return decoder;
  }

  private reject(rejection: FixRejection): void {
    this.stats.rejections++;
    this.lastRejection = rejection;
    this.options.onRejection?.(rejection);
  }

  private collect(results: FixOrRejection[]): FixRecord[] {
    const fixes: FixRecord[] = [];
    for (const result of results) {
      if (result.fix) fixes.push(result.fix);
      else if (result.rejection) this.reject(result.rejection);
    }
    this.stats.fixes += fixes.length;
    return fixes;
  }
}
