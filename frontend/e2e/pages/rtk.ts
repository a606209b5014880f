/**
 * Test page for the RTK connection: the real Web Bluetooth code path (connection.ts) wired to a
 * button, with the parsed fixes and the status exposed on `window.campataRtk` and in the DOM.
 * URL parameters tune the connection: mode, fallback (ms), poll (ms), reconnect (initial delay, ms), chunk.
 */

import type { FixRecord } from '../../src/session/types.ts';
import { RtkConnection, type RtkStatus } from '../../src/rtk/connection.ts';
import { NtripRelayClient, type NtripRelayOptions, type RelayStatus } from '../../src/rtk/ntrip-client.ts';

const params = new URLSearchParams(location.search);
const fixes: FixRecord[] = [];
const statuses: RtkStatus[] = [];
const statusLine = document.querySelector('#status') as HTMLElement;
const list = document.querySelector('#fixes') as HTMLElement;

const rtk = new RtkConnection({
  mode: (params.get('mode') as 'auto' | 'notify' | 'poll' | null) ?? 'auto',
  notifyFallback_ms: Number(params.get('fallback') ?? 3000),
  pollInterval_ms: Number(params.get('poll') ?? 0),
  reconnect: { initialDelay_ms: Number(params.get('reconnect') ?? 500), factor: 2, maxDelay_ms: 30_000 },
  rtcmChunk_bytes: Number(params.get('chunk') ?? 20),
  record: true,
  onFix(fix) {
    fixes.push(fix);
    const item = document.createElement('li');
    item.textContent = `${fix.fix} ${fix.lat.toFixed(9)} ${fix.lon.toFixed(9)} hAcc ${fix.hacc ?? '-'}`;
    list.append(item);
  },
  onStatus(status) {
    statuses.push(status);
    statusLine.textContent = status.text;
    statusLine.dataset.state = status.state;
  },
});

declare global {
  interface Window {
    campataRtk: {
      fixes: FixRecord[];
      statuses: RtkStatus[];
      connection: RtkConnection;
      relayStatuses: RelayStatus[];
      relay: NtripRelayClient | null;
      /** Starts corrections from the relay into the receiver (NUS RX). */
      startCorrections(options: Omit<NtripRelayOptions, 'onRtcm' | 'onStatus'>): NtripRelayClient;
    };
  }
}
const relayStatuses: RelayStatus[] = [];
window.campataRtk = {
  fixes, statuses, connection: rtk, relayStatuses, relay: null,
  startCorrections(options) {
    const relay = new NtripRelayClient({
      ...options,
      onRtcm: (frame) => rtk.writeRtcm(frame),
      onStatus: (status) => relayStatuses.push(status),
    });
    relay.start();
    window.campataRtk.relay = relay;
    return relay;
  },
};

void RtkConnection.support().then((support) => {
  (document.querySelector('#support') as HTMLElement).textContent = support.ok ? 'Web Bluetooth available.' : support.reason;
});
document.querySelector('#connect')?.addEventListener('click', () => void rtk.requestAndConnect());
document.querySelector('#disconnect')?.addEventListener('click', () => void rtk.disconnect());
