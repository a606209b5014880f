/**
 * Every sentence the pages show a person, in one catalogue (English), so HTML holds structure only
 * and a translation is one file. Elements name their text with `data-text="key"`; `applyText`
 * fills them with `textContent` (never `innerHTML`). Messages with values are functions.
 */

export const TEXT = {
  // AR page: sign-in and steps
  'ar.title': 'Campata AR',
  'ar.signin.legend': 'Sign in',
  'ar.signin.name': 'User name',
  'ar.signin.password': 'Password',
  'ar.signin.submit': 'Sign in',
  'ar.signin.signout': 'Sign out',
  'ar.connect': 'Connect RTK',
  'ar.disconnect': 'Disconnect',
  'ar.start': 'Start AR',
  'ar.stop': 'Exit AR',
  'ar.preview': 'Preview models here',
  'ar.preview.point': 'or at a point',
  'ar.preview.lat': 'Latitude',
  'ar.preview.lon': 'Longitude',
  'ar.preview.go': 'Preview',
  'ar.range': 'Show models within (m)',
  'ar.hidden': 'Hidden parts',
  'ar.capabilities': 'This device',
  'ar.element.close': 'Close',
  'ar.element.properties': 'Properties',
  'ar.shutter': 'Take photo',
  'ar.session.upload': 'Upload the recorded session',
  'ar.correction': 'Model height',
  'ar.correction.open': 'Model height',
  'ar.correction.up': '▲ 5 cm',
  'ar.correction.down': '▼ 5 cm',
  'ar.correction.left': '⟲ 0.1°',
  'ar.correction.right': '⟳ 0.1°',
  'ar.correction.save': 'Save for everyone',
  'ar.correction.cancel': 'Cancel',
  'ar.correction.revert': 'Revert this correction',

  // Field receiver page: sign-in
  'receiver.signin.legend': 'Sign in',
  'receiver.signin.name': 'User name',
  'receiver.signin.password': 'Password',
  'receiver.signin.submit': 'Sign in',
  'receiver.signin.signout': 'Sign out',
  'receiver.token': 'API token (not needed when signed in as an inspector)',

  // HUD labels
  'hud.mode': 'Mode',
  'hud.hacc': 'hAcc',
  'hud.heading': 'Heading ±',
  'hud.position': 'Position ±',
  'hud.receiver': 'Receiver',
  'hud.models': 'Models',
  'hud.photos': 'Photos',
} as const;

export type TextKey = keyof typeof TEXT;

export function text(key: TextKey): string {
  return TEXT[key];
}

/**
 * Fills every `[data-text]` element under `root` (and the document title from `[data-title]`)
 * from a catalogue: this one by default, or a page's own of the same shape.
 */
export function applyText(root: ParentNode = document, catalogue: Readonly<Record<string, string>> = TEXT): void {
  for (const el of root.querySelectorAll<HTMLElement>('[data-text]')) {
    const key = el.dataset.text!;
    if (key in catalogue) el.textContent = catalogue[key]!;
  }
  for (const el of root.querySelectorAll<HTMLElement>('[data-title]')) {
    const key = el.dataset.title!;
    if (key in catalogue) document.title = catalogue[key]!;
  }
}

/** Messages that carry values. */
export const say = {
  signedInAs: (name: string, role: string | null) => `Signed in as ${name} (${role ?? 'in no organisation'}).`,
  signInFailed: (why: string) => `Sign-in failed: ${why}`,
  notSignedIn: 'Sign in with your user name and password to load the models near you.',
  sessionEnded: 'Your session has ended: sign in again.',
  notSignedInReceiver: 'Not signed in: sign in as an inspector, or give an API token, to relay corrections.',
  tokenRejected: 'The platform did not accept this token: check it, or ask a manager for a new one.',
  platformUnreachable: 'The platform cannot be reached; models cached on this device are shown.',
  modes: {
    uninitialized: 'Waiting for tracking',
    aligning: 'Aligning',
    rtk: 'RTK',
    'vio-only': 'VIO only',
  } as Record<string, string>,
  fixNames: {
    none: 'no fix', single: 'single', dgps: 'DGPS', float: 'RTK float', fixed: 'RTK fixed', 'dead-reckoning': 'dead reckoning',
  } as Record<string, string>,
  metres: (v: number | null) => (v === null ? '–' : v < 1 ? `${(v * 100).toFixed(1)} cm` : `${v.toFixed(2)} m`),
  degrees: (v: number | null) => (v === null ? '–' : `${v.toFixed(2)}°`),
  modelsLine: (loaded: number, inRange: number, loading: string[]) =>
    loading.length ? `${loaded} of ${inRange} shown; loading ${loading.join(', ')}` : inRange === 0 ? 'none in range' : `${loaded} of ${inRange} shown`,
  modelProgress: (name: string, stage: string, fraction: number | null) =>
    fraction === null ? `${name} (${stage})` : `${name} (${stage} ${Math.round(fraction * 100)} %)`,
  modelFailed: (name: string, why: string) => `${name} could not be shown: ${why}`,
  nearbyNone: (radius_m: number) => `No georeferenced model within ${radius_m} m of here.`,
  previewAt: (lat: number, lon: number, count: number) => `Preview at ${lat.toFixed(6)}, ${lon.toFixed(6)}: ${count} model(s) within range.`,
  previewNeedsPoint: 'Connect the receiver for a fix, or enter a latitude and longitude.',
  invalidPoint: 'Enter a latitude in -90..90 and a longitude in -180..180.',
  arEnded: 'AR session ended.',
  arFailed: (why: string) => `AR could not start: ${why}`,
  receiverIdle: 'not connected: tap Connect RTK',
  receiver: (s: { state: string; transport: string | null; messagesPerSecond: number; lastFixAge_s: number | null; reconnectAttempt: number; text: string }, reconnects: number) => {
    const again = reconnects ? ` · ${reconnects} reconnect${reconnects > 1 ? 's' : ''}` : '';
    if (s.state === 'connected') {
      const age = s.lastFixAge_s === null ? 'no fix yet' : `fix ${s.lastFixAge_s.toFixed(1)} s ago`;
      return `connected · ${(s.transport ?? '').toUpperCase()} · ${s.messagesPerSecond.toFixed(1)} msg/s · ${age}${again}`;
    }
    if (s.state === 'reconnecting') return `reconnecting (attempt ${s.reconnectAttempt})${again}`;
    return s.text;
  },
  photos: (s: { waiting: number; rejected: number; uploaded: number; blocked: string | null }) => {
    const parts = [s.waiting === 0 ? (s.uploaded ? `all uploaded (${s.uploaded})` : 'none waiting') : `${s.waiting} waiting to upload`];
    if (s.rejected) parts.push(`${s.rejected} refused by the platform (kept on this device)`);
    if (s.waiting && s.blocked) parts.push(s.blocked);
    return parts.join(' · ');
  },
  photoTaken: (mode: string | null, sigma_m: number | null) =>
    mode === null ? 'Photo kept without a position (not registered yet).' : `Photo taken (${mode}, ±${sigma_m === null ? '–' : sigma_m < 1 ? `${(sigma_m * 100).toFixed(1)} cm` : `${sigma_m.toFixed(2)} m`}).`,
  photoFailed: (why: string) => `The photo could not be taken: ${why}`,
  photoQueueUnavailable: (why: string) => `Photos cannot be kept on this device: ${why}`,
  noNetwork: 'no network: waiting',
  recordingUnavailable: (why: string) => `The session cannot be recorded on this device: ${why}`,
  sessionUploaded: (duration_s: number, id: string) => `Session uploaded (${duration_s.toFixed(0)} s, ${id.slice(0, 12)}).`,
  sessionUploadFailed: (why: string) => `The session was not uploaded: ${why}`,
  recordingFull: 'The session recording is full (256 MB) and stopped here; upload it to start a new one with the next AR session.',
  recordingWriteFailed: (why: string) => `This device has no room left for the session recording (${why}); it stopped here and what was recorded is kept. Upload it to free the space.`,
  recordingsPruned: (n: number) => `${n} old session recording${n === 1 ? ' was' : 's were'} deleted from this device to make room (never uploaded).`,
  correction: {
    offset: (dz_m: number, dyaw_deg: number) => `${dz_m >= 0 ? '+' : '−'}${Math.abs(dz_m).toFixed(2)} m, ${dyaw_deg >= 0 ? '+' : '−'}${Math.abs(dyaw_deg).toFixed(1)}° (not saved)`,
    saving: 'Saving the correction…',
    none: 'Not corrected in the field.',
    last: (kind: string, author: string, at: string, dz_m: number) => {
      const when = at.replace('T', ' ').replace(/\.\d+Z$|Z$/, ' UTC');
      return kind === 'revert' ? `Correction reverted by ${author} on ${when}.` : `Corrected by ${author} on ${when} (${dz_m >= 0 ? '+' : '−'}${Math.abs(dz_m).toFixed(2)} m).`;
    },
    refused: (why: string) => `The correction was not saved: ${why}`,
  },
  element: {
    loading: 'Loading the element…',
    failed: (why: string) => `Could not read the element: ${why}`,
    heading: (ifcClass: string, name: string | null) => (name ? `${name} · ${ifcClass}` : ifcClass),
  },
};
