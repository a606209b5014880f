/**
 * The page side of the NTRIP corrections relay (backend: campata.api.routes.ntrip).
 *
 * Opens `WebSocket /api/ntrip/stream` with the API token as a `Sec-WebSocket-Protocol` value
 * (browsers cannot set headers on a WebSocket), sends the caster, mountpoint and credentials in
 * the first message (never in the URL), and hands every RTCM 3 frame to `onRtcm`, typically
 * `RtkConnection.writeRtcm`. A dropped stream is reopened with backoff; a refusal (bad token,
 * bad caster credentials, unknown mountpoint) is not retried and says why.
 *
 *     const relay = new NtripRelayClient({ token, caster: 'caster.example:2101', mountpoint: 'NAPL0',
 *       username, password, onRtcm: (frame) => rtk.writeRtcm(frame), onStatus: show });
 *     relay.start();
 */

import type { FixRecord } from '../session/types.ts';
import { nmeaChecksum } from './nmea.ts';

export const NTRIP_SUBPROTOCOL = 'campata.ntrip.v1';

export type RelayState = 'idle' | 'connecting' | 'streaming' | 'reconnecting' | 'failed' | 'stopped';

export interface RelayStatus {
  state: RelayState;
  frames: number;
  bytes: number;
  /** Error code from the relay (e.g. "caster-unauthorized") and its message. */
  lastCode: string | null;
  lastError: string | null;
  attempt: number;
  text: string;
}

export interface NtripRelayOptions {
  /** ws(s)://host/api/ntrip/stream; by default the page's own origin. */
  url?: string;
  /** An API token; empty: the signed-in person's session cookie. */
  token: string;
  caster: string;
  mountpoint: string;
  username?: string;
  password?: string;
  version?: 1 | 2;
  tls?: boolean;
  /** First GGA for casters that need the rover position (source table `nmea` = 1). */
  gga?: string;
  onRtcm(frame: Uint8Array): void;
  onStatus?(status: RelayStatus): void;
  reconnect?: { initialDelay_ms?: number; maxDelay_ms?: number; maxAttempts?: number };
  /** WebSocket constructor (tests in Node pass the `ws` package's). */
  WebSocketImpl?: typeof WebSocket;
}

/** Relay error codes that retrying cannot fix. */
const FINAL_CODES = new Set(['unauthorized', 'forbidden', 'bad-request', 'caster-unauthorized', 'mountpoint-unknown']);

export class NtripRelayClient {
  private socket: WebSocket | null = null;
  private stopped = false;
  private readonly s: Omit<RelayStatus, 'text'> = { state: 'idle', frames: 0, bytes: 0, lastCode: null, lastError: null, attempt: 0 };
  private timer: ReturnType<typeof setTimeout> | null = null;

  constructor(private readonly options: NtripRelayOptions) {}

  get status(): RelayStatus {
    return { ...this.s, text: relayText(this.s, this.options) };
  }

  start(): void {
    this.stopped = false;
    this.open();
  }

  stop(): void {
    this.stopped = true;
    if (this.timer !== null) clearTimeout(this.timer);
    this.socket?.close(1000, 'stopped');
    this.socket = null;
    this.update({ state: 'stopped' });
  }

  /** Sends the rover position upstream (network RTK casters). */
  sendGga(sentence: string): void {
    if (this.socket?.readyState === 1) this.socket.send(JSON.stringify({ type: 'gga', sentence }));
  }

  private url(): string {
    if (this.options.url) return this.options.url;
    const origin = location.origin.replace(/^http/, 'ws');
    return `${origin}/api/ntrip/stream`;
  }

  private open(): void {
    const Impl = this.options.WebSocketImpl ?? WebSocket;
    this.update({ state: this.s.attempt ? 'reconnecting' : 'connecting' });
    // Without a token the handshake carries the page's session cookie (same origin) instead.
    const protocols = this.options.token ? [NTRIP_SUBPROTOCOL, `bearer.${this.options.token}`] : [NTRIP_SUBPROTOCOL];
    const socket = new Impl(this.url(), protocols);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    let final = false;
    socket.onopen = () => {
      const o = this.options;
      socket.send(JSON.stringify({
        caster: o.caster, mountpoint: o.mountpoint, username: o.username ?? null, password: o.password ?? null,
        version: o.version ?? 2, tls: o.tls ?? false, gga: o.gga ?? null,
      }));
    };
    socket.onmessage = (event: MessageEvent) => {
      if (typeof event.data === 'string') {
        let message: { type?: string; code?: string; message?: string; state?: string };
        try {
          message = JSON.parse(event.data);
        } catch {
          return;
        }
        if (message.type === 'status' && message.state === 'streaming') {
          this.update({ state: 'streaming', attempt: 0, lastError: null, lastCode: null });
        } else if (message.type === 'error') {
          final = FINAL_CODES.has(message.code ?? '');
          this.update({ lastCode: message.code ?? null, lastError: message.message ?? null });
        }
        return;
      }
      const frame = new Uint8Array(event.data as ArrayBuffer);
      this.s.frames++;
      this.s.bytes += frame.length;
      this.options.onRtcm(frame);
    };
    socket.onclose = (event: CloseEvent) => {
      if (this.socket !== socket || this.stopped) return;
      this.socket = null;
      if (final) {
        this.update({ state: 'failed' });
        return;
      }
      if (!this.s.lastError) this.update({ lastError: `relay closed (${event.code})` });
      this.scheduleReconnect();
    };
  }

  private scheduleReconnect(): void {
    const r = this.options.reconnect ?? {};
    const attempt = this.s.attempt + 1;
    if (attempt > (r.maxAttempts ?? Infinity)) {
      this.update({ state: 'failed' });
      return;
    }
    // Exponential backoff, 1 s doubling up to 30 s by default.
    const delay = Math.min(r.maxDelay_ms ?? 30_000, (r.initialDelay_ms ?? 1000) * 2 ** (attempt - 1));
    this.update({ state: 'reconnecting', attempt });
    this.timer = setTimeout(() => this.open(), delay);
  }

  private update(patch: Partial<RelayStatus>): void {
    Object.assign(this.s, patch);
    this.options.onStatus?.(this.status);
  }
}

function relayText(s: Omit<RelayStatus, 'text'>, o: NtripRelayOptions): string {
  const where = `${o.mountpoint} on ${o.caster}`;
  switch (s.state) {
    case 'idle': return 'Corrections off.';
    case 'connecting': return `Connecting to ${where}…`;
    case 'streaming': return `Corrections from ${where}: ${s.frames} RTCM messages, ${(s.bytes / 1024).toFixed(1)} KiB.`;
    case 'reconnecting': return `Corrections interrupted (${s.lastError ?? 'connection lost'}); retrying, attempt ${s.attempt}.`;
    case 'failed': return `No corrections: ${s.lastError ?? s.lastCode ?? 'the relay refused'}.`;
    case 'stopped': return 'Corrections stopped.';
  }
}

/**
 * A GGA sentence for the caster from a fix (NMEA 0183 GGA; VRS casters need the rover position).
 * Quality: fixed 4, float 5, dgps 2, dead reckoning 6, otherwise 1.
 */
export function ggaFromFix(fix: FixRecord, utc: Date = fix.gnss_time ? new Date(fix.gnss_time) : new Date()): string {
  const angle = (value: number, degreeDigits: number) => {
    const abs = Math.abs(value);
    const degrees = Math.floor(abs);
    const minutes = (abs - degrees) * 60;
    return `${String(degrees).padStart(degreeDigits, '0')}${minutes.toFixed(5).padStart(8, '0')}`;
  };
  const pad = (n: number, w = 2) => String(n).padStart(w, '0');
  const time = `${pad(utc.getUTCHours())}${pad(utc.getUTCMinutes())}${pad(utc.getUTCSeconds())}.${pad(Math.floor(utc.getUTCMilliseconds() / 10))}`;
  const quality = { fixed: 4, float: 5, dgps: 2, 'dead-reckoning': 6, single: 1, none: 0 }[fix.fix];
  const alt = fix.alt ?? 0;
  const separation = fix.alt_ellipsoid != null && fix.alt != null ? fix.alt_ellipsoid - fix.alt : 0;
  const body = [
    'GPGGA', time, angle(fix.lat, 2), fix.lat >= 0 ? 'N' : 'S', angle(fix.lon, 3), fix.lon >= 0 ? 'E' : 'W',
    quality, pad(Math.min(99, fix.satellites ?? 0)), '1.0', alt.toFixed(3), 'M', separation.toFixed(3), 'M', '', '',
  ].join(',');
  return `$${body}*${nmeaChecksum(body).toString(16).toUpperCase().padStart(2, '0')}`;
}
