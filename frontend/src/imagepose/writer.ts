/**
 * The pose writer: puts the camera's geographic 6-DoF pose into a JPEG (from canvas.toBlob, or a
 * camera's own JPEG) as EXIF GPS + Exif IFDs and an XMP packet with GPano and Campata properties. The
 * format is specified in backend/campata/images/format.py (version 1); the backend reader and the
 * shared vectors in tests/vectors/image-pose/ check that both sides agree.
 *
 * Segment order written: SOI, the encoder's JFIF APP0 if present, APP1 Exif, APP1 XMP, then every
 * other segment of the input unchanged (ICC profile, extended XMP, quantisation and Huffman tables,
 * the frame header) and the entropy-coded data byte for byte.
 *
 * A JPEG that has Exif and XMP already keeps them: its Exif structure is merged, not replaced
 * (exif.ts mergeExifTiff: Make, Model, Orientation, exposure, MakerNotes, the thumbnail stay where
 * they are; tags the pose needs are added only where missing, the capture time only with its own
 * group when the camera wrote none; the GPS IFD is the pose's), and its XMP packet keeps every
 * property but an earlier pose (xmp-merge.ts).
 */
import {
  ExifEncodeError,
  ExifParseError,
  TAG,
  asciiValue,
  TiffType,
  dmsRationals,
  encodeExifTiff,
  mergeExifTiff,
  parseExifTiff,
  rational,
  type IfdEntry,
} from './exif.ts';
import { hprFromQuaternion, normalizeQuaternion, type Quaternion } from './orientation.ts';
import { MPF_ID, MpfError, patchMpfSegment } from './mpf.ts';
import { XmpMergeError, mergeXmpPacket } from './xmp-merge.ts';

export const CAMPATA_XMP_NS = 'https://w3id.org/campata/ns#';
export const GPANO_NS = 'http://ns.google.com/photos/1.0/panorama/';
export const FORMAT_VERSION = '1';
const XMP_ID = 'http://ns.adobe.com/xap/1.0/\0';
const EXIF_ID = 'Exif\0\0';
const MAX_SEGMENT_PAYLOAD = 65533;

export type RegistrationMode = 'rtk' | 'vio-only' | 'aligning' | 'gnss' | 'manual';

export type CameraIntrinsics =
  | { widthPx: number; heightPx: number; fxPx: number; fyPx: number; cxPx: number; cyPx: number }
  | { widthPx: number; heightPx: number; hfovDeg: number; vfovDeg: number };

/**
 * Where the camera that took the image sits on the XR viewer (the frame the registration tracks):
 * T_cameraToViewer. The pose written is the camera's, this offset already applied; it is stated so
 * a reader knows how the camera's pose was had from the viewer's, and how sure that step is.
 */
export interface CameraOffset {
  /** The camera's origin in the viewer frame (x right, y up, z backwards), metres. */
  t_cameraInViewer_m: readonly [number, number, number];
  /** Camera axes -> viewer axes. */
  q_cameraToViewer: Quaternion;
  /**
   * xr-camera: the image is the XR view's own camera image (the offset is zero by definition);
   * assumed: a camera the runtime does not track, taken to be where the offset says;
   * calibrated: measured for this device.
   */
  source: 'xr-camera' | 'assumed' | 'calibrated';
  /** 1-sigma of the camera's position about t_cameraInViewer_m, metres (not in PositionUncertaintyM). */
  uncertaintyM: number;
}

export const CAMERA_OFFSET_SOURCES: readonly CameraOffset['source'][] = ['xr-camera', 'assumed', 'calibrated'];

export interface ImagePose {
  latitudeDeg: number;
  longitudeDeg: number;
  /** Metres above mean sea level. */
  altitudeMslM: number;
  altitudeEllipsoidM?: number;
  q_cameraToEnu: Quaternion;
  intrinsics: CameraIntrinsics;
  registrationMode: RegistrationMode;
  /** 1-sigma horizontal position uncertainty, metres. */
  positionUncertaintyM: number;
  verticalUncertaintyM?: number;
  headingUncertaintyDeg: number;
  tiltUncertaintyDeg?: number;
  /** Capture instant, Unix milliseconds (UTC). */
  captureTimeMs: number;
  software?: string;
  cameraOffset?: CameraOffset;
}

export class PoseWriteError extends Error {}

function finite(name: string, v: number | undefined, min = -Infinity, max = Infinity): void {
  if (v === undefined) return;
  if (!Number.isFinite(v) || v < min || v > max) throw new PoseWriteError(`${name} must be a finite number in [${min}, ${max}]`);
}

function validate(p: ImagePose): void {
  finite('latitudeDeg', p.latitudeDeg, -90, 90);
  finite('longitudeDeg', p.longitudeDeg, -180, 180);
  finite('altitudeMslM', p.altitudeMslM, -1000, 20000);
  finite('altitudeEllipsoidM', p.altitudeEllipsoidM, -1000, 20000);
  finite('positionUncertaintyM', p.positionUncertaintyM, 0);
  finite('verticalUncertaintyM', p.verticalUncertaintyM, 0);
  finite('headingUncertaintyDeg', p.headingUncertaintyDeg, 0, 180);
  finite('tiltUncertaintyDeg', p.tiltUncertaintyDeg, 0, 180);
  finite('captureTimeMs', p.captureTimeMs, 0);
  const o = p.cameraOffset;
  if (o !== undefined) {
    if (o.t_cameraInViewer_m.length !== 3) throw new PoseWriteError('cameraOffset.t_cameraInViewer_m must have 3 components');
    o.t_cameraInViewer_m.forEach((v, i) => finite(`cameraOffset.t_cameraInViewer_m[${i}]`, v, -100, 100));
    finite('cameraOffset.uncertaintyM', o.uncertaintyM, 0, 100);
    if (!CAMERA_OFFSET_SOURCES.includes(o.source)) throw new PoseWriteError(`cameraOffset.source must be one of ${CAMERA_OFFSET_SOURCES.join(', ')}`);
    try {
      normalizeQuaternion(o.q_cameraToViewer);
    } catch (e) {
      throw new PoseWriteError(`cameraOffset.q_cameraToViewer: ${e instanceof Error ? e.message : String(e)}`);
    }
  }
  const k = p.intrinsics;
  finite('intrinsics.widthPx', k.widthPx, 1);
  finite('intrinsics.heightPx', k.heightPx, 1);
  if ('fxPx' in k) {
    finite('intrinsics.fxPx', k.fxPx, Number.MIN_VALUE);
    finite('intrinsics.fyPx', k.fyPx, Number.MIN_VALUE);
    finite('intrinsics.cxPx', k.cxPx);
    finite('intrinsics.cyPx', k.cyPx);
  } else {
    finite('intrinsics.hfovDeg', k.hfovDeg, Number.MIN_VALUE, 179.999);
    finite('intrinsics.vfovDeg', k.vfovDeg, Number.MIN_VALUE, 179.999);
  }
}

const pad = (n: number, w = 2): string => String(n).padStart(w, '0');

function exifDateTime(d: Date): string {
  return `${d.getUTCFullYear()}:${pad(d.getUTCMonth() + 1)}:${pad(d.getUTCDate())} ${pad(d.getUTCHours())}:${pad(d.getUTCMinutes())}:${pad(d.getUTCSeconds())}`;
}

/** Heading in [0, 360) rounded to the GPSImgDirection resolution (1/100 degree). */
export function gpsImgDirectionHundredths(heading_deg: number): number {
  const h = Math.round(heading_deg * 100);
  return h >= 36000 ? h - 36000 : h;
}

export function exifEntries(pose: ImagePose, imageSize: { width: number; height: number }): {
  ifd0: IfdEntry[];
  exif: IfdEntry[];
  gps: IfdEntry[];
} {
  const when = new Date(pose.captureTimeMs);
  const { heading_deg } = hprFromQuaternion(pose.q_cameraToEnu);
  const ms = when.getUTCMilliseconds();
  const seconds = when.getUTCSeconds() + ms / 1000;
  // Mandatory tags of Exif 2.32 (tables 17-18) come with their baseline values: 72 dpi, YCbCr
  // centred, components Y Cb Cr, Flashpix 1.0, sRGB.
  const ifd0: IfdEntry[] = [
    { tag: TAG.XResolution, value: { type: TiffType.RATIONAL, values: [[72, 1]] } },
    { tag: TAG.YResolution, value: { type: TiffType.RATIONAL, values: [[72, 1]] } },
    { tag: TAG.ResolutionUnit, value: { type: TiffType.SHORT, values: [2] } },
    { tag: TAG.YCbCrPositioning, value: { type: TiffType.SHORT, values: [1] } },
    { tag: TAG.Software, value: { type: TiffType.ASCII, text: pose.software ?? 'Campata' } },
    { tag: TAG.DateTime, value: { type: TiffType.ASCII, text: exifDateTime(when) } },
  ];
  const exif: IfdEntry[] = [
    { tag: TAG.ExifVersion, value: { type: TiffType.UNDEFINED, bytes: [0x30, 0x32, 0x33, 0x32] } },
    { tag: TAG.DateTimeOriginal, value: { type: TiffType.ASCII, text: exifDateTime(when) } },
    { tag: TAG.OffsetTimeOriginal, value: { type: TiffType.ASCII, text: '+00:00' } },
    { tag: TAG.SubSecTimeOriginal, value: { type: TiffType.ASCII, text: pad(ms, 3) } },
    { tag: TAG.ComponentsConfiguration, value: { type: TiffType.UNDEFINED, bytes: [1, 2, 3, 0] } },
    { tag: TAG.FlashpixVersion, value: { type: TiffType.UNDEFINED, bytes: [0x30, 0x31, 0x30, 0x30] } },
    { tag: TAG.ColorSpace, value: { type: TiffType.SHORT, values: [1] } },
    { tag: TAG.PixelXDimension, value: { type: TiffType.LONG, values: [imageSize.width] } },
    { tag: TAG.PixelYDimension, value: { type: TiffType.LONG, values: [imageSize.height] } },
  ];
  const alt = pose.altitudeMslM;
  const gps: IfdEntry[] = [
    { tag: TAG.GPSVersionID, value: { type: TiffType.BYTE, bytes: [2, 3, 0, 0] } },
    { tag: TAG.GPSLatitudeRef, value: { type: TiffType.ASCII, text: pose.latitudeDeg < 0 ? 'S' : 'N' } },
    { tag: TAG.GPSLatitude, value: { type: TiffType.RATIONAL, values: dmsRationals(Math.abs(pose.latitudeDeg)) } },
    { tag: TAG.GPSLongitudeRef, value: { type: TiffType.ASCII, text: pose.longitudeDeg < 0 ? 'W' : 'E' } },
    { tag: TAG.GPSLongitude, value: { type: TiffType.RATIONAL, values: dmsRationals(Math.abs(pose.longitudeDeg)) } },
    // GPSAltitudeRef 0 = above sea level, 1 = below (the altitude itself is unsigned).
    { tag: TAG.GPSAltitudeRef, value: { type: TiffType.BYTE, bytes: [alt < 0 ? 1 : 0] } },
    { tag: TAG.GPSAltitude, value: { type: TiffType.RATIONAL, values: [rational(Math.abs(alt), 1000)] } },
    {
      tag: TAG.GPSTimeStamp,
      value: {
        type: TiffType.RATIONAL,
        values: [
          [when.getUTCHours(), 1],
          [when.getUTCMinutes(), 1],
          rational(seconds, 1000),
        ],
      },
    },
    { tag: TAG.GPSImgDirectionRef, value: { type: TiffType.ASCII, text: 'T' } },
    { tag: TAG.GPSImgDirection, value: { type: TiffType.RATIONAL, values: [[gpsImgDirectionHundredths(heading_deg), 100]] } },
    { tag: TAG.GPSMapDatum, value: { type: TiffType.ASCII, text: 'WGS-84' } },
    {
      tag: TAG.GPSDateStamp,
      value: { type: TiffType.ASCII, text: `${when.getUTCFullYear()}:${pad(when.getUTCMonth() + 1)}:${pad(when.getUTCDate())}` },
    },
    { tag: TAG.GPSHPositioningError, value: { type: TiffType.RATIONAL, values: [rational(pose.positionUncertaintyM, 1000)] } },
  ];
  return { ifd0, exif, gps };
}

function xmlAttr(v: string): string {
  return v.replace(/&/g, '&amp;').replace(/"/g, '&quot;').replace(/</g, '&lt;');
}

/** Shortest decimal text that round-trips the double (ECMAScript Number::toString). */
const num = (v: number): string => String(v === 0 ? 0 : v);

/** The rdf:Description holding the pose (GPano and Campata properties as attributes). */
export function poseDescription(pose: ImagePose): string {
  const q = normalizeQuaternion(pose.q_cameraToEnu);
  const { heading_deg, pitch_deg, roll_deg } = hprFromQuaternion(q);
  const k = pose.intrinsics;
  const props: [string, string][] = [
    ['GPano:PoseHeadingDegrees', num(heading_deg)],
    ['GPano:PosePitchDegrees', num(pitch_deg)],
    ['GPano:PoseRollDegrees', num(roll_deg)],
    ['campata:PoseVersion', FORMAT_VERSION],
    ['campata:Latitude', num(pose.latitudeDeg)],
    ['campata:Longitude', num(pose.longitudeDeg)],
    ['campata:AltitudeMsl', num(pose.altitudeMslM)],
  ];
  if (pose.altitudeEllipsoidM !== undefined) props.push(['campata:AltitudeEllipsoid', num(pose.altitudeEllipsoidM)]);
  props.push(
    ['campata:CameraToEnuQx', num(q.x)],
    ['campata:CameraToEnuQy', num(q.y)],
    ['campata:CameraToEnuQz', num(q.z)],
    ['campata:CameraToEnuQw', num(q.w)],
    ['campata:ImageWidth', num(k.widthPx)],
    ['campata:ImageHeight', num(k.heightPx)],
  );
  if ('fxPx' in k) {
    props.push(['campata:Fx', num(k.fxPx)], ['campata:Fy', num(k.fyPx)], ['campata:Cx', num(k.cxPx)], ['campata:Cy', num(k.cyPx)]);
  } else {
    props.push(['campata:HfovDeg', num(k.hfovDeg)], ['campata:VfovDeg', num(k.vfovDeg)]);
  }
  props.push(['campata:RegistrationMode', pose.registrationMode], ['campata:PositionUncertaintyM', num(pose.positionUncertaintyM)]);
  if (pose.verticalUncertaintyM !== undefined) props.push(['campata:VerticalUncertaintyM', num(pose.verticalUncertaintyM)]);
  props.push(['campata:HeadingUncertaintyDeg', num(pose.headingUncertaintyDeg)]);
  if (pose.tiltUncertaintyDeg !== undefined) props.push(['campata:TiltUncertaintyDeg', num(pose.tiltUncertaintyDeg)]);
  const o = pose.cameraOffset;
  if (o !== undefined) {
    const qo = normalizeQuaternion(o.q_cameraToViewer);
    const [tx, ty, tz] = o.t_cameraInViewer_m;
    props.push(
      ['campata:CameraInViewerX', num(tx)], ['campata:CameraInViewerY', num(ty)], ['campata:CameraInViewerZ', num(tz)],
      ['campata:CameraToViewerQx', num(qo.x)], ['campata:CameraToViewerQy', num(qo.y)],
      ['campata:CameraToViewerQz', num(qo.z)], ['campata:CameraToViewerQw', num(qo.w)],
      ['campata:CameraOffsetSource', o.source], ['campata:CameraOffsetUncertaintyM', num(o.uncertaintyM)],
    );
  }
  props.push(['campata:CaptureTime', new Date(pose.captureTimeMs).toISOString()]);
  const attrs = props.map(([n, v]) => `\n    ${n}="${xmlAttr(v)}"`).join('');
  return '<rdf:Description rdf:about=""\n' + `    xmlns:GPano="${GPANO_NS}"\n` + `    xmlns:campata="${CAMPATA_XMP_NS}"` + attrs + '/>';
}

/** A whole XMP packet holding only the pose (for a JPEG without XMP of its own). */
export function xmpPacket(pose: ImagePose): string {
  return (
    '<?xpacket begin="\uFEFF" id="W5M0MpCehiHzreSzNTczkc9d"?>\n' +
    '<x:xmpmeta xmlns:x="adobe:ns:meta/">\n' +
    ' <rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">\n' +
    '  ' +
    poseDescription(pose) +
    '\n </rdf:RDF>\n</x:xmpmeta>\n<?xpacket end="w"?>'
  );
}

/** The properties an earlier pose put in a packet, which a new pose replaces. */
const POSE_PROPERTIES: [string, string[] | '*'][] = [
  [GPANO_NS, ['PoseHeadingDegrees', 'PosePitchDegrees', 'PoseRollDegrees']],
  [CAMPATA_XMP_NS, '*'],
];

const CAPTURE_TIME_TAGS: number[] = [TAG.DateTimeOriginal, TAG.OffsetTimeOriginal, TAG.SubSecTimeOriginal];

/** The TIFF structure of the Exif segment: the camera's with the pose merged in, or a new one. */
function exifTiff(
  existing: Uint8Array | undefined,
  pose: ImagePose,
  size: { width: number; height: number },
  earlierCaptureTime: string | undefined,
): Uint8Array {
  const { ifd0, exif, gps } = exifEntries(pose, size);
  try {
    if (existing === undefined) return encodeExifTiff(ifd0, exif, gps);
    // The capture time goes in as a group: a camera's DateTimeOriginal keeps its own offset (or its
    // lack of one), never gets ours; one an earlier pose wrote (the UTC time of that pose's
    // CaptureTime) is replaced. OffsetTimeOriginal needs Exif 2.31: under an older ExifVersion of
    // the camera's the UTC time goes in without it (the XMP CaptureTime states the instant).
    const parsed = parseExifTiff(existing);
    const original = parsed.exif.find((e) => e.tag === TAG.DateTimeOriginal);
    const ours =
      original !== undefined &&
      earlierCaptureTime !== undefined &&
      !Number.isNaN(Date.parse(earlierCaptureTime)) &&
      asciiValue(existing, original, parsed.le) === exifDateTime(new Date(earlierCaptureTime));
    const version = parsed.exif.find((e) => e.tag === TAG.ExifVersion);
    const versionText = version === undefined ? undefined : String.fromCharCode(...version.field);
    const oldVersion = versionText !== undefined && versionText < '0231';
    const dropped = original !== undefined && !ours ? CAPTURE_TIME_TAGS : oldVersion ? [TAG.OffsetTimeOriginal] : [];
    return mergeExifTiff(existing, ifd0, exif.filter((e) => !dropped.includes(e.tag)), gps, ours ? CAPTURE_TIME_TAGS : []);
  } catch (e) {
    if (e instanceof ExifEncodeError) throw new PoseWriteError(e.message);
    if (e instanceof ExifParseError) throw new PoseWriteError(`the JPEG's Exif segment cannot be read: ${e.message}`);
    throw e;
  }
}

function app1(identifier: string, payload: Uint8Array): Uint8Array {
  const id = new TextEncoder().encode(identifier);
  const length = 2 + id.length + payload.length;
  if (length > MAX_SEGMENT_PAYLOAD + 2) throw new PoseWriteError(`APP1 segment of ${length} bytes exceeds 65535`);
  const seg = new Uint8Array(2 + length);
  seg[0] = 0xff;
  seg[1] = 0xe1;
  seg[2] = length >> 8;
  seg[3] = length & 0xff;
  seg.set(id, 4);
  seg.set(payload, 4 + id.length);
  return seg;
}

interface Segment {
  marker: number;
  start: number;
  end: number;
}

function startsWith(buf: Uint8Array, offset: number, text: string): boolean {
  for (let i = 0; i < text.length; i++) if (buf[offset + i] !== text.charCodeAt(i)) return false;
  return true;
}

/** Marker segments before the entropy-coded data (ITU-T T.81, annex B.1). */
function scanHeader(jpeg: Uint8Array): { segments: Segment[]; rest: number; width: number; height: number } {
  if (jpeg.length < 4 || jpeg[0] !== 0xff || jpeg[1] !== 0xd8) throw new PoseWriteError('not a JPEG: no SOI marker');
  const segments: Segment[] = [];
  let p = 2;
  let width = 0;
  let height = 0;
  while (p + 4 <= jpeg.length) {
    if (jpeg[p] !== 0xff) throw new PoseWriteError(`corrupt JPEG: expected a marker at byte ${p}`);
    const marker = jpeg[p + 1]!;
    if (marker === 0xff) {
      p += 1; // fill byte
      continue;
    }
    if (marker === 0xda) return { segments, rest: p, width, height }; // SOS: the rest is copied as is
    const length = (jpeg[p + 2]! << 8) | jpeg[p + 3]!;
    if (length < 2 || p + 2 + length > jpeg.length) throw new PoseWriteError('corrupt JPEG: segment runs past the end');
    // SOF0..SOF15 except DHT (C4), JPG (C8), DAC (CC): P, Y (u16), X (u16) (T.81, B.2.2).
    if (marker >= 0xc0 && marker <= 0xcf && marker !== 0xc4 && marker !== 0xc8 && marker !== 0xcc) {
      height = (jpeg[p + 5]! << 8) | jpeg[p + 6]!;
      width = (jpeg[p + 7]! << 8) | jpeg[p + 8]!;
    }
    segments.push({ marker, start: p, end: p + 2 + length });
    p += 2 + length;
  }
  throw new PoseWriteError('corrupt JPEG: no SOS marker');
}

/** The JPEG with the pose written in: a new array; the input is not modified. */
export function writePoseMetadata(jpeg: Uint8Array, pose: ImagePose): Uint8Array {
  validate(pose);
  const { segments, rest, width, height } = scanHeader(jpeg);
  if (width === 0 || height === 0) throw new PoseWriteError('JPEG has no frame header (SOF) before its scan');
  const isApp1 = (s: Segment, id: string): boolean => s.marker === 0xe1 && startsWith(jpeg, s.start + 4, id);
  const oldExif = segments.find((s) => isApp1(s, EXIF_ID));
  const oldXmp = segments.find((s) => isApp1(s, XMP_ID));
  const oldText =
    oldXmp && new TextDecoder('utf-8', { fatal: false }).decode(jpeg.subarray(oldXmp.start + 4 + XMP_ID.length, oldXmp.end));
  const earlierCaptureTime = oldText === undefined ? undefined : /\bCaptureTime\s*=\s*"([^"]*)"/.exec(oldText)?.[1];
  const oldTiff = oldExif && jpeg.subarray(oldExif.start + 4 + EXIF_ID.length, oldExif.end);
  const tiff = exifTiff(oldTiff, pose, { width, height }, earlierCaptureTime);
  let packet = xmpPacket(pose);
  if (oldText !== undefined) {
    const text = oldText;
    try {
      packet = mergeXmpPacket(text, poseDescription(pose), POSE_PROPERTIES);
    } catch (e) {
      if (e instanceof XmpMergeError) throw new PoseWriteError(`the JPEG's XMP packet cannot take the pose: ${e.message}`);
      throw e;
    }
  }
  const exifSeg = app1(EXIF_ID, tiff);
  const xmpSeg = app1(XMP_ID, new TextEncoder().encode(packet));
  const keep = segments.filter((s) => !isApp1(s, EXIF_ID) && !isApp1(s, XMP_ID));
  const first = keep[0];
  const jfifFirst = first !== undefined && first.marker === 0xe0 && startsWith(jpeg, first.start + 4, 'JFIF\0');
  // Output pieces: [bytes, the input segment they copy (if any)].
  const parts: [Uint8Array, Segment | undefined][] = [[jpeg.subarray(0, 2), undefined]];
  const pushSeg = (s: Segment): void => void parts.push([jpeg.subarray(s.start, s.end), s]);
  if (jfifFirst) pushSeg(first);
  parts.push([exifSeg, undefined], [xmpSeg, undefined]);
  keep.slice(jfifFirst ? 1 : 0).forEach(pushSeg);
  parts.push([jpeg.subarray(rest), undefined]);
  const total = parts.reduce((n, [a]) => n + a.length, 0);
  const out = new Uint8Array(total);
  let o = 0;
  for (const [a, from] of parts) {
    // An MPF index (mpf.ts) learns how much the primary image grew and how far its header moved.
    const mpf = from !== undefined && from.marker === 0xe2 && startsWith(jpeg, from.start + 4, MPF_ID);
    try {
      out.set(mpf ? patchMpfSegment(a, total - jpeg.length, o - from.start) : a, o);
    } catch (e) {
      if (e instanceof MpfError) throw new PoseWriteError(`the JPEG's Multi-Picture index cannot be updated: ${e.message}`);
      throw e;
    }
    o += a.length;
  }
  return out;
}

/** Browser helper: canvas.toBlob output in, a JPEG Blob with the pose out. */
export async function writePoseToBlob(jpeg: Blob, pose: ImagePose): Promise<Blob> {
  const bytes = new Uint8Array(await jpeg.arrayBuffer());
  return new Blob([writePoseMetadata(bytes, pose) as BlobPart], { type: 'image/jpeg' });
}
