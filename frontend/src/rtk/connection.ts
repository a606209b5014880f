/**
 * The live link to an RTK receiver over Web Bluetooth: pairing chooser, GATT, notifications with
 * a read-polling fallback, reconnect with backoff, a status the AR page shows, recording of the
 * raw values as session-log `ble` records, and RTCM corrections written to the receiver.
 *
 * Data flow: characteristic value (notification, or the answer to a read) -> `ble` record ->
 * `BleFixDecoder` -> FixRecord -> `onFix`. Both notifications and reads arrive through the
 * `characteristicvaluechanged` event (Web Bluetooth §5.6.4: readValue() fires it too), so one
 * handler serves both modes and a value is never decoded twice.
 *
 *     const support = await RtkConnection.support();
 *     if (!support.ok) show(support.reason);
 *     const rtk = new RtkConnection({ onFix, onStatus: (s) => (statusLine.textContent = s.text) });
 *     button.onclick = () => rtk.requestAndConnect();   // needs a user gesture
 */

import type { BleRecord, FixRecord, FixType } from '../session/types.ts';
import { BleFixDecoder, bytesToBase64, type Transport } from './decoder.ts';
import {
  LNS_LOCATION_AND_SPEED, LNS_POSITION_QUALITY, LNS_SERVICE, NUS_RX_CHARACTERISTIC, NUS_SERVICE,
  NUS_TX_CHARACTERISTIC, RTK_CHARACTERISTIC, RTK_SERVICE,
} from './uuids.ts';

export type ConnectionState = 'idle' | 'unsupported' | 'requesting' | 'connecting' | 'connected' | 'reconnecting' | 'disconnected' | 'failed';

export interface RtkStatus {
  state: ConnectionState;
  device: string | null;
  transport: Transport | null;
  /** How values arrive: pushed notifications, or reads the page polls. */
  mode: 'notify' | 'poll' | null;
  /** Verified messages (NMEA sentences, UBX/RTCM frames, LNS/RTK values) per second, last 5 s. */
  messagesPerSecond: number;
  fix: FixType | null;
  hacc_m: number | null;
  /** Seconds since the last fix, on the device clock; null before the first. */
  lastFixAge_s: number | null;
  fixes: number;
  lastError: string | null;
  /** Why the last candidate fix was refused (e.g. "latitude-out-of-range"). */
  lastRejection: string | null;
  reconnectAttempt: number;
  corrections: { bytesWritten: number; writes: number; droppedBytes: number };
  /** One line for a person: what is happening and what to do. */
  text: string;
}

export interface ReconnectOptions {
  initialDelay_ms: number;
  maxDelay_ms: number;
  factor: number;
  maxAttempts: number;
}

export interface RtkConnectionOptions {
  /** The Web Bluetooth entry point; navigator.bluetooth by default. */
  bluetooth?: Bluetooth;
  /** 'auto': notifications, and reads when none arrive within `notifyFallback_ms`. */
  mode?: 'auto' | 'notify' | 'poll';
  notifyFallback_ms?: number;
  /** Pause between reads in poll mode (the pending read itself waits for the receiver). */
  pollInterval_ms?: number;
  /** Pause between reads of LNS Position Quality (a read-only characteristic). */
  qualityPollInterval_ms?: number;
  /** Use this transport for fixes even when the receiver offers a preferred one. */
  transport?: Transport;
  /** List every nearby device in the chooser (for UART bridges that do not advertise NUS). */
  acceptAllDevices?: boolean;
  reconnect?: Partial<ReconnectOptions>;
  /**
   * Bytes per corrections write. Web Bluetooth does not expose the ATT MTU; 20 fits the default
   * MTU of 23, a receiver that negotiates more (Android gives 517) can be given e.g. 244.
   */
  rtcmChunk_bytes?: number;
  /** Corrections queued beyond this are dropped, oldest first (stale corrections are useless). */
  rtcmBacklog_bytes?: number;
  /** Keep every value as a `ble` record (`takeRecords()`). */
  record?: boolean;
  /** Device monotonic clock, seconds. */
  now?: () => number;
  onFix?(fix: FixRecord): void;
  onStatus?(status: RtkStatus): void;
  onRecord?(record: BleRecord): void;
}

export const DEFAULT_RECONNECT: ReconnectOptions = { initialDelay_ms: 500, maxDelay_ms: 30_000, factor: 2, maxAttempts: Infinity };

const FIX_NAMES: Record<FixType, string> = {
  none: 'no fix', single: 'single', dgps: 'DGPS', float: 'RTK float', fixed: 'RTK fixed', 'dead-reckoning': 'dead reckoning',
};

/** Fix transports in order of preference when a receiver offers several. */
const TRANSPORT_ORDER: Transport[] = ['rtk-characteristic', 'lns', 'nus'];

interface Subscription {
  service: string;
  characteristic: BluetoothRemoteGATTCharacteristic;
  handler: (event: Event) => void;
}

const sleep = (ms: number) => new Promise<void>((resolve) => setTimeout(resolve, ms));

export class RtkConnection {
  private readonly options: RtkConnectionOptions;
  private readonly reconnectOptions: ReconnectOptions;
  private decoder: BleFixDecoder;
  private device: BluetoothDevice | null = null;
  private subscriptions: Subscription[] = [];
  private rx: BluetoothRemoteGATTCharacteristic | null = null;
  /** Bumped on every (re)connection and on disconnect(): loops of an older link stop. */
  private generation = 0;
  private userDisconnected = false;
  private messageTimes: number[] = [];
  private lastFixT: number | null = null;
  /** Characteristics (uuid) that delivered a value on the current link. */
  private readonly delivered = new Set<string>();
  private records: BleRecord[] = [];
  private rtcmQueue: Uint8Array<ArrayBuffer>[] = [];
  private rtcmQueued = 0;
  private writing = false;
  private ticker: ReturnType<typeof setInterval> | null = null;
  private readonly current: Omit<RtkStatus, 'messagesPerSecond' | 'lastFixAge_s' | 'text'>;

  constructor(options: RtkConnectionOptions = {}) {
    this.options = options;
    this.reconnectOptions = { ...DEFAULT_RECONNECT, ...options.reconnect };
    this.decoder = this.newDecoder();
    this.current = {
      state: 'idle', device: null, transport: null, mode: null, fix: null, hacc_m: null, fixes: 0, lastError: null,
      lastRejection: null, reconnectAttempt: 0, corrections: { bytesWritten: 0, writes: 0, droppedBytes: 0 },
    };
  }

  /** Whether this page can use Web Bluetooth, and if not, what the person should do. */
  static async support(bluetooth?: Bluetooth): Promise<{ ok: true } | { ok: false; reason: string }> {
    if (typeof window !== 'undefined' && !window.isSecureContext) {
      return { ok: false, reason: 'Bluetooth needs a secure page: open Campata over https (or on localhost).' };
    }
    const bt = bluetooth ?? (typeof navigator !== 'undefined' ? navigator.bluetooth : undefined);
    if (!bt) {
      return { ok: false, reason: 'This browser has no Web Bluetooth. Use Chrome or Edge on Android, Windows, macOS or ChromeOS (on Linux enable chrome://flags/#enable-experimental-web-platform-features).' };
    }
    try {
      if (!(await bt.getAvailability())) return { ok: false, reason: 'No Bluetooth adapter is available: switch Bluetooth on and reload.' };
    } catch {
      // getAvailability is missing in some embeddings; requestDevice will tell.
    }
    return { ok: true };
  }

  private get bluetooth(): Bluetooth | undefined {
    return this.options.bluetooth ?? (typeof navigator !== 'undefined' ? navigator.bluetooth : undefined);
  }

  private now(): number {
    return this.options.now ? this.options.now() : performance.now() / 1000;
  }

  private newDecoder(): BleFixDecoder {
    return new BleFixDecoder({
      onMessage: (t) => this.messageTimes.push(t),
      onRejection: (rejection) => {
        this.current.lastRejection = `${rejection.reason} (${rejection.source}: ${rejection.detail})`;
      },
    });
  }

  /** Opens the browser's device chooser, then connects. Call from a user gesture (a click). */
  async requestAndConnect(): Promise<void> {
    const bt = this.bluetooth;
    if (!bt) {
      this.update({ state: 'unsupported', lastError: 'Web Bluetooth is not available in this browser' });
      return;
    }
    this.update({ state: 'requesting', lastError: null });
    let device: BluetoothDevice;
    try {
      const optionalServices = [RTK_SERVICE, LNS_SERVICE, NUS_SERVICE];
      device = await bt.requestDevice(this.options.acceptAllDevices
        ? { acceptAllDevices: true, optionalServices }
        : { filters: [{ services: [RTK_SERVICE] }, { services: [LNS_SERVICE] }, { services: [NUS_SERVICE] }], optionalServices });
    } catch (error) {
      const cancelled = error instanceof DOMException && error.name === 'NotFoundError';
      this.update({ state: cancelled ? 'idle' : 'failed', lastError: cancelled ? 'no receiver was chosen' : describe(error) });
      return;
    }
    await this.connect(device);
  }

  /** Connects to a device obtained from requestDevice (or getDevices). */
  async connect(device: BluetoothDevice): Promise<void> {
    this.device = device;
    this.userDisconnected = false;
    device.addEventListener('gattserverdisconnected', this.onDisconnected);
    this.update({ state: 'connecting', device: device.name ?? device.id, reconnectAttempt: 0 });
    try {
      await this.setUp(device);
    } catch (error) {
      this.update({ lastError: describe(error) });
      if (!this.userDisconnected) void this.reconnectLoop();
    }
  }

  /** Ends the link on purpose: no reconnect. */
  async disconnect(): Promise<void> {
    this.userDisconnected = true;
    this.generation++;
    this.stopTicker();
    this.device?.removeEventListener('gattserverdisconnected', this.onDisconnected);
    for (const s of this.subscriptions) s.characteristic.removeEventListener('characteristicvaluechanged', s.handler);
    this.subscriptions = [];
    this.rx = null;
    try {
      this.device?.gatt?.disconnect();
    } catch {
      // already gone
    }
    this.update({ state: 'disconnected' });
  }

  /** The `ble` records kept since the last call (when `record` is on). */
  takeRecords(): BleRecord[] {
    const out = this.records;
    this.records = [];
    return out;
  }

  get status(): RtkStatus {
    const now = this.now();
    const windowStart = now - 5;
    while (this.messageTimes.length && (this.messageTimes[0] as number) < windowStart) this.messageTimes.shift();
    // Messages in the last 5 s over 5 s, or over the time connected when that is shorter (>= 1 s).
    const connectedFor_s = this.connectedAt === null ? 5 : now - this.connectedAt;
    const messagesPerSecond = this.messageTimes.length / Math.min(5, Math.max(1, connectedFor_s));
    const lastFixAge_s = this.lastFixT === null ? null : Math.max(0, now - this.lastFixT);
    const status = { ...this.current, corrections: { ...this.current.corrections }, messagesPerSecond, lastFixAge_s, text: '' };
    status.text = statusText(status);
    return status;
  }

  private connectedAt: number | null = null;

  /**
   * Queues RTCM bytes (one or more frames) for the receiver's RX characteristic (NUS RX), written
   * in `rtcmChunk_bytes` pieces, without response when the characteristic allows it.
   */
  writeRtcm(bytes: Uint8Array): void {
    this.rtcmQueue.push(bytes.slice());
    this.rtcmQueued += bytes.length;
    const limit = this.options.rtcmBacklog_bytes ?? 16_384;
    while (this.rtcmQueued > limit && this.rtcmQueue.length > 1) {
      const dropped = this.rtcmQueue.shift() as Uint8Array<ArrayBuffer>;
      this.rtcmQueued -= dropped.length;
      this.current.corrections.droppedBytes += dropped.length;
    }
    if (!this.writing) void this.drainRtcm();
  }

  private async drainRtcm(): Promise<void> {
    this.writing = true;
    try {
      while (this.rtcmQueue.length) {
        const rx = this.rx;
        if (!rx || this.current.state !== 'connected') break;
        const data = this.rtcmQueue[0] as Uint8Array<ArrayBuffer>;
        const chunk = this.options.rtcmChunk_bytes ?? 20;
        const withoutResponse = rx.properties.writeWithoutResponse;
        for (let i = 0; i < data.length; i += chunk) {
          const piece = data.subarray(i, i + chunk);
          if (withoutResponse) await rx.writeValueWithoutResponse(piece);
          else await rx.writeValueWithResponse(piece);
          this.current.corrections.bytesWritten += piece.length;
          this.current.corrections.writes++;
        }
        this.rtcmQueue.shift();
        this.rtcmQueued -= data.length;
      }
    } catch (error) {
      this.update({ lastError: `writing corrections: ${describe(error)}` });
    } finally {
      this.writing = false;
    }
  }

  private readonly onDisconnected = (): void => {
    if (this.userDisconnected) return;
    this.generation++;
    this.stopTicker();
    this.decoder.reset(this.now()); // a half-received sentence must not join the next link's bytes
    this.subscriptions = [];
    this.rx = null;
    this.update({ state: 'reconnecting', lastError: 'the receiver disconnected' });
    void this.reconnectLoop();
  };

  private reconnecting = false;

  private async reconnectLoop(): Promise<void> {
    if (this.reconnecting) return;
    this.reconnecting = true;
    try {
      const o = this.reconnectOptions;
      for (let attempt = 1; attempt <= o.maxAttempts && !this.userDisconnected; attempt++) {
        // Exponential backoff: delay_n = min(max, initial * factor^(n-1)).
        const delay = Math.min(o.maxDelay_ms, o.initialDelay_ms * o.factor ** (attempt - 1));
        this.update({ state: 'reconnecting', reconnectAttempt: attempt });
        await sleep(delay);
        if (this.userDisconnected || !this.device) return;
        try {
          await this.setUp(this.device);
          return;
        } catch (error) {
          this.update({ lastError: describe(error) });
        }
      }
      if (!this.userDisconnected) this.update({ state: 'failed', lastError: `gave up after ${o.maxAttempts} attempts: ${this.current.lastError}` });
    } finally {
      this.reconnecting = false;
    }
  }

  private async setUp(device: BluetoothDevice): Promise<void> {
    const gatt = device.gatt;
    if (!gatt) throw new Error('this device has no GATT server');
    const generation = ++this.generation;
    this.delivered.clear();
    const server = await gatt.connect();
    const available = new Map<Transport, BluetoothRemoteGATTService>();
    for (const [transport, uuid] of [['rtk-characteristic', RTK_SERVICE], ['lns', LNS_SERVICE], ['nus', NUS_SERVICE]] as const) {
      try {
        available.set(transport, await server.getPrimaryService(uuid));
      } catch {
        // service absent
      }
    }
    const transport = this.options.transport && available.has(this.options.transport)
      ? this.options.transport
      : TRANSPORT_ORDER.find((t) => available.has(t));
    if (!transport) throw new Error('the receiver offers none of the NUS, LNS or RTK services');
    const nus = available.get('nus');
    this.rx = null;
    if (nus) {
      try {
        this.rx = await nus.getCharacteristic(NUS_RX_CHARACTERISTIC);
      } catch {
        this.rx = null;
      }
    }
    const service = available.get(transport) as BluetoothRemoteGATTService;
    const streams: { uuid: string; pollOnly: boolean }[] =
      transport === 'nus' ? [{ uuid: NUS_TX_CHARACTERISTIC, pollOnly: false }]
        : transport === 'lns' ? [{ uuid: LNS_LOCATION_AND_SPEED, pollOnly: false }, { uuid: LNS_POSITION_QUALITY, pollOnly: true }]
          : [{ uuid: RTK_CHARACTERISTIC, pollOnly: false }];
    this.subscriptions = [];
    let mode: 'notify' | 'poll' = 'notify';
    for (const { uuid, pollOnly } of streams) {
      let characteristic: BluetoothRemoteGATTCharacteristic;
      try {
        characteristic = await service.getCharacteristic(uuid);
      } catch (error) {
        if (pollOnly) continue; // Position Quality is optional
        throw error;
      }
      const handler = (event: Event) => this.onValue(generation, service.uuid, characteristic.uuid, event);
      characteristic.addEventListener('characteristicvaluechanged', handler);
      this.subscriptions.push({ service: service.uuid, characteristic, handler });
      if (pollOnly) {
        if (characteristic.properties.read) void this.pollLoop(generation, characteristic, this.options.qualityPollInterval_ms ?? 1000);
        continue;
      }
      const wanted = this.options.mode ?? 'auto';
      const canNotify = characteristic.properties.notify || characteristic.properties.indicate;
      if (wanted !== 'poll' && canNotify) {
        await characteristic.startNotifications();
        if (wanted === 'auto' && characteristic.properties.read) void this.fallbackToPolling(generation, characteristic);
      } else if (characteristic.properties.read) {
        mode = 'poll';
        void this.pollLoop(generation, characteristic, this.options.pollInterval_ms ?? 0);
      } else {
        throw new Error(`characteristic ${uuid} can neither notify nor be read`);
      }
    }
    if (generation !== this.generation) return;
    this.connectedAt = this.now();
    this.messageTimes = [];
    this.update({ state: 'connected', transport, mode, reconnectAttempt: 0, lastError: null });
    this.startTicker();
    if (this.rtcmQueue.length) void this.drainRtcm();
  }

  /** 'auto' mode: when no notification comes within the fallback time, read instead. */
  private async fallbackToPolling(generation: number, characteristic: BluetoothRemoteGATTCharacteristic): Promise<void> {
    await sleep(this.options.notifyFallback_ms ?? 3000);
    if (generation !== this.generation || this.delivered.has(characteristic.uuid)) return;
    this.update({ mode: 'poll' });
    await this.pollLoop(generation, characteristic, this.options.pollInterval_ms ?? 0);
  }

  private async pollLoop(generation: number, characteristic: BluetoothRemoteGATTCharacteristic, interval_ms: number): Promise<void> {
    while (generation === this.generation) {
      try {
        await characteristic.readValue(); // the value arrives through characteristicvaluechanged
      } catch (error) {
        if (generation !== this.generation) return;
        this.update({ lastError: `reading ${shortUuid(characteristic.uuid)}: ${describe(error)}` });
        await sleep(Math.max(interval_ms, 200));
        continue;
      }
      if (interval_ms > 0) await sleep(interval_ms);
    }
  }

  private onValue(generation: number, service: string, characteristic: string, event: Event): void {
    if (generation !== this.generation) return;
    const view = (event.target as BluetoothRemoteGATTCharacteristic).value;
    if (!view) return;
    const bytes = new Uint8Array(view.buffer.slice(view.byteOffset, view.byteOffset + view.byteLength));
    const t = this.now();
    this.delivered.add(characteristic);
    const record: BleRecord = { type: 'ble', t, service, characteristic, data: bytesToBase64(bytes) };
    if (this.options.record) this.records.push(record);
    this.options.onRecord?.(record);
    const fixes = this.decoder.pushBytes(service, characteristic, bytes, t);
    for (const fix of fixes) {
      this.lastFixT = t;
      this.current.fix = fix.fix;
      this.current.hacc_m = fix.hacc;
      this.current.fixes++;
      this.options.onFix?.(fix);
    }
    if (fixes.length) this.emit();
  }

  private startTicker(): void {
    this.stopTicker();
    if (typeof setInterval === 'function') this.ticker = setInterval(() => this.emit(), 1000);
  }

  private stopTicker(): void {
    if (this.ticker !== null) clearInterval(this.ticker);
    this.ticker = null;
  }

  private update(patch: Partial<RtkStatus>): void {
    Object.assign(this.current, patch);
    this.emit();
  }

  private emit(): void {
    this.options.onStatus?.(this.status);
  }
}

function describe(error: unknown): string {
  if (error instanceof Error) return error.message || error.name;
  return String(error);
}

function shortUuid(uuid: string): string {
  const m = /^0000([0-9a-f]{4})-0000-1000-8000-00805f9b34fb$/.exec(uuid);
  return m ? `0x${m[1]}` : uuid;
}

/** The one-line status a person reads. */
export function statusText(s: Omit<RtkStatus, 'text'>): string {
  const name = s.device ?? 'the receiver';
  switch (s.state) {
    case 'idle': return s.lastError ? `Not connected (${s.lastError}). Press "Connect receiver".` : 'Not connected. Press "Connect receiver" and pick your RTK receiver.';
    case 'unsupported': return `Bluetooth unavailable: ${s.lastError ?? 'this browser cannot pair'}.`;
    case 'requesting': return 'Choose your RTK receiver in the browser dialog.';
    case 'connecting': return `Connecting to ${name}…`;
    case 'reconnecting': return `Connection to ${name} lost; reconnecting (attempt ${s.reconnectAttempt})${s.lastError ? `: ${s.lastError}` : ''}.`;
    case 'disconnected': return `Disconnected from ${name}.`;
    case 'failed': return `Cannot use ${name}: ${s.lastError ?? 'unknown error'}. Check it is on and in range, then connect again.`;
    case 'connected': {
      const parts = [`Connected to ${name} (${s.transport}${s.mode === 'poll' ? ', polling' : ''})`, `${s.messagesPerSecond.toFixed(1)} msg/s`];
      if (s.fix) parts.push(FIX_NAMES[s.fix]);
      else parts.push('waiting for a fix');
      if (s.hacc_m !== null) parts.push(`hAcc ${s.hacc_m < 1 ? `${(s.hacc_m * 100).toFixed(1)} cm` : `${s.hacc_m.toFixed(2)} m`}`);
      if (s.lastFixAge_s !== null) parts.push(`last fix ${s.lastFixAge_s.toFixed(1)} s ago`);
      if (s.lastRejection) parts.push(`last refused: ${s.lastRejection.split(' ')[0]}`);
      return parts.join(' · ');
    }
  }
}
