/**
 * Every sentence the scene browser's pages show a person (scenes page, scene view, SPARQL
 * console), in one catalogue of the same shape as `ui/text.ts`: HTML names its text with
 * `data-text="key"` (and `data-placeholder` / `data-label` for attributes), `applyBrowserText`
 * fills them with `textContent`, never `innerHTML`. Messages with values are functions in `say`.
 */

import { applyText } from '../ui/text.ts';

export const BROWSER_TEXT = {
  'app.title': 'Campata',
  'scenes.page.title': 'Campata · Scenes',
  'scene.page.title': 'Campata · Scene',
  'sparql.page.title': 'Campata · SPARQL',

  'nav.scenes': 'Scenes',
  'nav.sparql': 'SPARQL',
  'nav.ar': 'Inspector AR',
  'nav.receiver': 'Field receiver',
  'nav.api': 'API',

  'signin.name': 'User name',
  'signin.password': 'Password',
  'signin.submit': 'Sign in',
  'signin.signout': 'Sign out',

  // Scenes page
  'scenes.title': 'Scenes',
  'scenes.new': 'New scene',
  'scenes.new.name': 'Name of the new scene',
  'scenes.new.description': 'Description (optional)',
  'scenes.create': 'Create',
  'scenes.filter': 'Filter scenes',
  'scenes.empty': 'No scene yet. A manager creates one here; `make run` creates the demo scene.',
  'scenes.inbox': 'Inbox',
  'scene.open': 'Open scene view',
  'scene.close': 'Back to all scenes',
  'scene.models': 'Models',
  'scene.models.none': 'No model in this scene yet: upload an IFC file below.',
  'model.georeference': 'Georeference…',
  'model.open': 'View',
  'upload.title': 'Upload an IFC model',
  'upload.file': 'IFC file',
  'upload.name': 'Display name (optional)',
  'upload.georef': 'Georeference (optional: otherwise read from the file)',
  'upload.submit': 'Upload',
  'upload.sending': 'Upload',
  'upload.parsing': 'Parsing',
  'georef.title': 'Georeference',
  'georef.lat': 'Latitude (°)',
  'georef.lon': 'Longitude (°)',
  'georef.alt': 'Height above sea level (m)',
  'georef.azimuth': 'Azimuth of +Y (° from true North)',
  'georef.scale': 'Scale',
  'georef.hint': 'The dashed outline on the map follows the values as you type. Click the map to put the origin there.',
  'georef.save': 'Save georeference',
  'georef.cancel': 'Cancel',

  // Map
  'map.north': 'N',
  'map.north.tip': 'North (click to reset the rotation)',

  // Scene view
  'view.models': 'Models',
  'view.photos': 'Photos',
  'view.photos.frustums': 'Camera frustums',
  'view.photos.images': 'Photos as images',
  'view.photos.opacity': 'Photo opacity',
  'view.photos.distance': 'Image distance (m)',
  'view.hidden': 'Hidden parts',
  'view.timeline': 'Timeline',
  'view.timeline.from': 'From',
  'view.timeline.to': 'To',
  'view.timeline.all': 'All dates',
  'view.inbox': 'Inbox of unregistered photos',
  'view.inbox.open': 'Open the inbox',
  'view.inbox.move': 'Move into this scene',
  'view.sessions': 'Field sessions',
  'view.sessions.noDevice': 'Device not recorded',
  'view.photo.view': 'View from photo',
  'view.photo.exit': 'Back to the 3D view',
  'view.photo.full': 'Full image',
  'view.photo.close': 'Close',
  'view.element.close': 'Close',
  'view.element.photos': 'Photos of this element',
  'view.element.properties': 'Properties',
  'view.element.sparql': 'Its photos in the SPARQL console',
  'view.link': 'Link to this view',
  'element.class': 'IFC class',
  'element.name': 'Name',
  'element.globalId': 'GlobalId',
  'element.description': 'Description',
  'element.objectType': 'Object type',
  'element.tag': 'Tag',
  'element.in': 'In',
  'element.materials': 'Materials',
  'element.model': 'Model',
  'photo.captured': 'Captured',
  'photo.by': 'By',
  'photo.registration': 'Registration',
  'photo.position': 'Position',
  'photo.heading': 'Heading',
  'photo.fov': 'Field of view',
  'photo.size': 'Size',
  'photo.problem': 'Problem',
  'photo.shows': 'Shows',

  // SPARQL console
  'sparql.title': 'SPARQL console',
  'sparql.lead': 'Read-only queries over the knowledge graph, with your token: what you may read, nothing else.',
  'sparql.examples': 'Example queries',
  'sparql.csv': 'Download CSV',
} as const;

export type BrowserTextKey = keyof typeof BROWSER_TEXT;

export function t(key: BrowserTextKey): string {
  return BROWSER_TEXT[key];
}

/** Fills `[data-text]` (textContent), `[data-title]` (document title), `[data-placeholder]` and `[data-label]` (aria-label). */
export function applyBrowserText(root: ParentNode = document): void {
  applyText(root, BROWSER_TEXT);
  const catalogue: Readonly<Record<string, string>> = BROWSER_TEXT;
  for (const el of root.querySelectorAll<HTMLElement>('[data-placeholder]')) {
    const key = el.dataset.placeholder!;
    if (key in catalogue) el.setAttribute('placeholder', catalogue[key]!);
  }
  for (const el of root.querySelectorAll<HTMLElement>('[data-label]')) {
    const key = el.dataset.label!;
    if (key in catalogue) el.setAttribute('aria-label', catalogue[key]!);
  }
}

const dateFormat = new Intl.DateTimeFormat('en-GB', { day: 'numeric', month: 'short', year: 'numeric', timeZone: 'UTC' });
const timeFormat = new Intl.DateTimeFormat('en-GB', {
  day: 'numeric', month: 'short', year: 'numeric', hour: '2-digit', minute: '2-digit', timeZone: 'UTC', timeZoneName: 'short',
});

const localTimeFormat = new Intl.DateTimeFormat('en-GB', {
  day: 'numeric', month: 'short', year: 'numeric', hour: '2-digit', minute: '2-digit', timeZone: 'UTC',
});
/** An ISO 8601 time with its zone (Z or an offset); a camera's zone-less local time has none. */
const ZONED = /(Z|[+-]\d{2}:?\d{2})$/i;

/** A capture time: in UTC when its zone is known; else the camera's clock as it read, said so. */
function captureTime(iso: string): string {
  if (ZONED.test(iso)) return timeFormat.format(new Date(iso));
  return `${localTimeFormat.format(new Date(`${iso}Z`))} local time, zone unknown`;
}

const plural = (n: number, one: string, many: string) => `${n.toLocaleString('en-GB')} ${n === 1 ? one : many}`;

/** Messages that carry values. */
export const say = {
  signedInAs: (name: string, role: string | null) => `${name} (${role ?? 'in no organisation'})`,
  notSignedIn: 'Sign in with your user name and password to see the scenes.',
  tokenRejected: 'The platform did not accept this token: check it, or ask an admin for a new one.',
  sessionEnded: 'Your session has ended: sign in again.',
  failed: (what: string, why: string) => `${what}: ${why}`,
  date: (iso: string | null | undefined) => (iso ? dateFormat.format(new Date(iso)) : '–'),
  dateTime: (iso: string | null | undefined) => (iso ? captureTime(iso) : '–'),
  sceneCounts: (models: number, photos: number | null) =>
    photos === null ? plural(models, 'model', 'models') : `${plural(models, 'model', 'models')} · ${plural(photos, 'photo', 'photos')}`,
  latestInspection: (iso: string | null | undefined) => (iso ? `last inspection ${dateFormat.format(new Date(iso))}` : 'no inspection yet'),
  sceneTotal: (shown: number, total: number) => (shown === total ? plural(total, 'scene', 'scenes') : `${shown} of ${plural(total, 'scene', 'scenes')}`),
  sceneCreated: (name: string) => `Scene “${name}” created.`,
  inboxCount: (n: number) => (n === 0 ? 'The inbox is empty.' : `${plural(n, 'photo', 'photos')} in the inbox, in no scene yet.`),
  modelStatus: {
    queued: 'queued', parsing: 'parsing', ready: 'ready', not_georeferenced: 'not georeferenced', failed: 'failed', deleting: 'deleting',
  } as Record<string, string>,
  modelLine: (elements: number | null, schema: string | null, source: string | null) =>
    [elements === null ? null : plural(elements, 'element', 'elements'), schema, source ? `georeference: ${source.replace(/_/g, ' ')}` : null]
      .filter(Boolean).join(' · '),
  uploadBytes: (sent: number, total: number) => `${mb(sent)} of ${mb(total)} sent`,
  jobStage: (stage: string, percent: number) => `${stage} (${Math.round(percent)} %)`,
  uploadDone: (name: string, status: string) => `${name}: ${status}`,
  uploadSame: (name: string) => `${name}: this scene already holds this file.`,
  uploadNeedsFile: 'Choose an .ifc file first.',
  georefInvalid: 'Enter a latitude in -90..90, a longitude in -180..180, an azimuth in -360..360 and a positive scale.',
  georefOutline: 'Reading the model’s outline…',
  georefSaved: (name: string) => `${name}: new georeference saved; the platform is placing the model again.`,
  sceneLoading: (done: number, total: number) => `Loading models ${done}/${total}…`,
  modelLoading: (name: string, stage: string, fraction: number | null) =>
    fraction === null ? `${name}: ${stage}` : `${name}: ${stage} ${Math.round(fraction * 100)} %`,
  modelNotShown: (name: string, why: string) => `${name} is not shown: ${why}`,
  photosShown: (shown: number, total: number) => (shown === total ? plural(total, 'photo', 'photos') : `${shown} of ${plural(total, 'photo', 'photos')}`),
  photoMode: (mode: string, sigma_m: number) => `${mode}, ±${sigma_m < 1 ? `${(sigma_m * 100).toFixed(1)} cm` : `${sigma_m.toFixed(2)} m`}`,
  photoNoPose: 'This photo has no orientation: it cannot be viewed from its pose.',
  photoNone: 'No photo of this element yet.',
  inboxMoved: (name: string) => `${name} moved into this scene.`,
  inboxEmpty: 'The inbox is empty: every photo is in a scene.',
  sessionsNone: 'No field session recorded at this scene yet.',
  sessionBy: (author: string, duration_s: number) => `${author} · ${duration(duration_s)}`,
  sessionReceiver: (receiver: Record<string, unknown> | null) => {
    const name = typeof receiver?.name === 'string' ? receiver.name : null;
    const transport = typeof receiver?.transport === 'string' ? receiver.transport : null;
    if (!name && !transport) return 'Receiver: none connected';
    return `Receiver: ${[name, transport?.toUpperCase()].filter(Boolean).join(' · ')}`;
  },
  sessionRecords: (records: Record<string, number>) =>
    [plural(records.capture ?? 0, 'photo', 'photos'), plural(records.fix ?? 0, 'fix', 'fixes'), plural(records.xr ?? 0, 'XR frame', 'XR frames')].join(' · '),
  sessionDownload: (bytes: number) => `Download the log (${mb(bytes)})`,
  inspection: (iso: string, n: number) => `${dateFormat.format(new Date(iso))} (${n})`,
  elementHeading: (ifcClass: string, name: string | null) => (name ? `${name}` : ifcClass),
  elementLoading: 'Loading the element…',
  depicted: (score: number) => `score ${score.toFixed(2)}`,
  noScene: 'This address names no scene.',
  sparqlRows: (n: number) => plural(n, 'row', 'rows'),
};

/** A session's length: seconds under a minute, then minutes and seconds, then hours and minutes. */
function duration(s: number): string {
  const whole = Math.round(s);
  if (whole < 60) return `${whole} s`;
  if (whole < 3600) return `${Math.floor(whole / 60)} min ${String(whole % 60).padStart(2, '0')} s`;
  return `${Math.floor(whole / 3600)} h ${String(Math.floor((whole % 3600) / 60)).padStart(2, '0')} min`;
}

function mb(bytes: number): string {
  return bytes < 1024 * 1024 ? `${Math.ceil(bytes / 1024)} kB` : `${(bytes / (1024 * 1024)).toFixed(1)} MB`;
}
