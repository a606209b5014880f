/**
 * The field receiver page: pairs an RTK receiver (rtk/connection.ts), relays NTRIP corrections into
 * it (rtk/ntrip-client.ts), and records what it sends as a session log (session/write.ts): the raw
 * notifications as `ble` records and the parsed fixes as `fix` records, downloadable as JSON Lines.
 */

import { PlatformClient, PlatformError } from '../api/platform.ts';
import { NtripRelayClient } from '../rtk/ntrip-client.ts';
import { RtkConnection } from '../rtk/connection.ts';
import type { BleRecord, FixRecord } from '../session/types.ts';
import { SessionWriter, newMeta } from '../session/write.ts';
import { applyText, say } from '../ui/text.ts';
import { onSignInForm } from '../ui/signin-form.ts';

const el = <T extends HTMLElement>(selector: string): T => {
  const found = document.querySelector<T>(selector);
  if (!found) throw new Error(`page is missing ${selector}`);
  return found;
};

applyText(el('#account'));
applyText(el('#corrections'));

// ---- sign-in: the session cookie then authenticates the corrections' WebSocket --------------------
const platform = new PlatformClient();
const userLine = el<HTMLParagraphElement>('#user');
async function checkSignIn(): Promise<void> {
  if (!platform.signedIn) {
    userLine.textContent = say.notSignedInReceiver;
    return;
  }
  try {
    const me = await platform.me();
    userLine.textContent = say.signedInAs(me.name, me.role);
  } catch (error) {
    const ended = error instanceof PlatformError && error.status === 401;
    if (ended) platform.setToken(null);
    userLine.textContent = ended ? say.sessionEnded : say.signInFailed(error instanceof Error ? error.message : String(error));
  }
}
onSignInForm(el<HTMLFormElement>('#signin'), (name, password) => platform.signIn(name, password), checkSignIn,
  (message) => { userLine.textContent = say.signInFailed(message); });
el('#signout').addEventListener('click', () => {
  void platform.signOut().catch(() => undefined).finally(() => void checkSignIn());
});
void checkSignIn();

const recorded: (BleRecord | FixRecord)[] = [];
const statusLine = el<HTMLParagraphElement>('#status');
const relayLine = el<HTMLParagraphElement>('#relay-status');
const recordedLine = el<HTMLParagraphElement>('#recorded');
let relay: NtripRelayClient | null = null;

const rtk = new RtkConnection({
  // Raw values come through onRecord; the connection need not keep its own copy.
  onFix(fix) {
    recorded.push(fix);
  },
  onRecord(record) {
    recorded.push(record);
    recordedLine.textContent = `${recorded.length} records (notifications and fixes) recorded.`;
  },
  onStatus(status) {
    statusLine.textContent = status.text;
    statusLine.dataset.state = status.state;
  },
});

/** Says whether this browser can reach a receiver and, if not, what to do. */
async function showSupport(): Promise<void> {
  const support = await RtkConnection.support();
  el('#support').textContent = support.ok ? 'Web Bluetooth is available.' : support.reason;
}

void showSupport();
// The chooser needs the click's user activation, so pair first and refresh the support line after
// (Bluetooth may have been switched on since the page loaded).
el('#connect').addEventListener('click', () => void rtk.requestAndConnect().finally(() => void showSupport()));
el('#disconnect').addEventListener('click', () => void rtk.disconnect());

el<HTMLFormElement>('#corrections').addEventListener('submit', (event) => {
  event.preventDefault();
  const form = new FormData(event.currentTarget as HTMLFormElement);
  const field = (name: string): string => String(form.get(name) ?? '').trim();
  relay?.stop();
  relay = new NtripRelayClient({
    token: field('token'),
    caster: field('caster'),
    mountpoint: field('mountpoint'),
    username: field('username') || undefined,
    password: field('password') || undefined,
    onRtcm: (frame) => void rtk.writeRtcm(frame),
    onStatus: (status) => { relayLine.textContent = status.text; relayLine.dataset.state = status.state; },
  });
  relay.start();
});
el('#stop-corrections').addEventListener('click', () => relay?.stop());

el('#download').addEventListener('click', () => {
  const log = new SessionWriter(newMeta('device', { created: new Date().toISOString(), device: { userAgent: navigator.userAgent } }));
  // Notifications and fixes arrive through different callbacks: order them by device time.
  for (const record of [...recorded].sort((a, b) => a.t - b.t)) log.append(record);
  const url = URL.createObjectURL(new Blob([log.toString()], { type: 'application/jsonl' }));
  const link = Object.assign(document.createElement('a'), { href: url, download: `campata-session-${Date.now()}.jsonl` });
  link.click();
  URL.revokeObjectURL(url);
});
