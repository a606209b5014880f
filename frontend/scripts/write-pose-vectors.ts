/**
 * Writes the shared pose-in-image-metadata vectors: tests/vectors/image-pose/<case>.jpg, produced by
 * the client's writer from the base JPEGs in that folder, and expected.json with each case's input
 * pose and the values a reader must recover. The Python reader's tests read them.
 *
 *   cd frontend && npx tsx scripts/write-pose-vectors.ts
 */
import { readFileSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { normalizeQuaternion, quaternionFromHpr } from '../src/imagepose/orientation.ts';
import { gpsImgDirectionHundredths, writePoseMetadata, type ImagePose } from '../src/imagepose/writer.ts';

const dir = fileURLToPath(new URL('../../tests/vectors/image-pose/', import.meta.url));

interface Case {
  name: string;
  base: string;
  /** The angles the camera-to-ENU quaternion is built from: the reader must derive them back. */
  hpr: { heading_deg: number; pitch_deg: number; roll_deg: number };
  pose: Omit<ImagePose, 'q_cameraToEnu'>;
  note: string;
}

const T0 = Date.UTC(2026, 11, 14, 10, 21, 7, 250);

const cases: Case[] = [
  {
    name: 'rtk-level-north',
    base: 'base.jpg',
    hpr: { heading_deg: 0, pitch_deg: 0, roll_deg: 0 },
    pose: {
      latitudeDeg: 40.869190123456,
      longitudeDeg: 14.257410987654,
      altitudeMslM: 12.5,
      altitudeEllipsoidM: 59.012,
      intrinsics: { widthPx: 64, heightPx: 48, fxPx: 50.5, fyPx: 50.25, cxPx: 32.25, cyPx: 23.75 },
      registrationMode: 'rtk',
      positionUncertaintyM: 0.014,
      verticalUncertaintyM: 0.025,
      headingUncertaintyDeg: 0.3,
      tiltUncertaintyDeg: 0.5,
      captureTimeMs: T0,
    },
    note: 'level camera looking true North: q_cameraToEnu is a +90 deg rotation about East',
  },
  {
    name: 'vio-under-deck-looking-up',
    base: 'base.jpg',
    hpr: { heading_deg: 37.25, pitch_deg: 25, roll_deg: -3.5 },
    pose: {
      latitudeDeg: 40.86931,
      longitudeDeg: 14.25768,
      altitudeMslM: 9.874,
      intrinsics: { widthPx: 1280, heightPx: 960, fxPx: 1010.2, fyPx: 1009.8, cxPx: 641.3, cyPx: 479.1 },
      registrationMode: 'vio-only',
      positionUncertaintyM: 0.083,
      headingUncertaintyDeg: 0.9,
      captureTimeMs: T0 + 61_999,
    },
    note: 'intrinsics given for a 1280x960 frame, image stored at 64x48: the reader scales them',
  },
  {
    name: 'southern-western-below-sea-level',
    base: 'base.jpg',
    hpr: { heading_deg: 212.5, pitch_deg: -30, roll_deg: 4 },
    pose: {
      latitudeDeg: -33.856784,
      longitudeDeg: -151.215297,
      altitudeMslM: -2.75,
      intrinsics: { widthPx: 64, heightPx: 48, hfovDeg: 66, vfovDeg: 52 },
      registrationMode: 'gnss',
      positionUncertaintyM: 2.5,
      headingUncertaintyDeg: 4,
      captureTimeMs: Date.UTC(2025, 0, 1, 23, 59, 59, 999),
    },
    note: 'S and W refs, GPSAltitudeRef 1, field of view instead of intrinsics, last millisecond of a day',
  },
  {
    name: 'nadir-gimbal-lock',
    base: 'base.jpg',
    hpr: { heading_deg: 45, pitch_deg: -90, roll_deg: 0 },
    pose: {
      latitudeDeg: 40.8688,
      longitudeDeg: 14.2569,
      altitudeMslM: 52,
      intrinsics: { widthPx: 64, heightPx: 48, hfovDeg: 84, vfovDeg: 68 },
      registrationMode: 'rtk',
      positionUncertaintyM: 0.02,
      headingUncertaintyDeg: 0.5,
      captureTimeMs: T0 + 3_600_000,
    },
    note: 'optical axis straight down: roll 0 by convention, heading = azimuth of the image top edge',
  },
  {
    name: 'heading-rounds-to-north',
    base: 'base-with-old-exif.jpg',
    hpr: { heading_deg: 359.996, pitch_deg: 1.5, roll_deg: 179.5 },
    pose: {
      latitudeDeg: 0.000001,
      longitudeDeg: 179.999999,
      altitudeMslM: 0,
      intrinsics: { widthPx: 64, heightPx: 48, fxPx: 60, fyPx: 60, cxPx: 32, cyPx: 24 },
      registrationMode: 'aligning',
      positionUncertaintyM: 0.5,
      headingUncertaintyDeg: 20,
      captureTimeMs: T0,
    },
    note: 'GPSImgDirection 359.996 rounds to 0.00; the old Exif APP1 of the base is merged: its Make OldCam kept, its GPS IFD (latitude 1 2 3) replaced',
  },
  {
    name: 'camera-merged',
    base: 'base-camera.jpg',
    hpr: { heading_deg: 12.25, pitch_deg: -35.5, roll_deg: 0.25 },
    pose: {
      latitudeDeg: 40.869312345678,
      longitudeDeg: 14.257698765432,
      altitudeMslM: 63.2,
      intrinsics: { widthPx: 64, heightPx: 48, hfovDeg: 73.7, vfovDeg: 53.1 },
      registrationMode: 'rtk',
      positionUncertaintyM: 0.03,
      headingUncertaintyDeg: 0.6,
      captureTimeMs: T0 - 3_600_000,
    },
    note:
      "a drone camera's big-endian Exif (its zone-less DateTimeOriginal, exposure, thumbnail), ICC profile and drone-dji " +
      'XMP kept; the reader takes the Campata pose and the time zone from CaptureTime',
  },
  {
    name: 'rear-camera-calibrated-offset',
    base: 'base.jpg',
    hpr: { heading_deg: 101.5, pitch_deg: 8.25, roll_deg: 1.75 },
    pose: {
      latitudeDeg: 40.869255,
      longitudeDeg: 14.257533,
      altitudeMslM: 103.91,
      altitudeEllipsoidM: 149.91,
      intrinsics: { widthPx: 4000, heightPx: 3000, fxPx: 3105.5, fyPx: 3105.5, cxPx: 2001.25, cyPx: 1498.5 },
      registrationMode: 'rtk',
      positionUncertaintyM: 0.021,
      verticalUncertaintyM: 0.034,
      headingUncertaintyDeg: 0.15,
      captureTimeMs: T0 + 7_500,
      software: 'Campata AR',
      cameraOffset: {
        t_cameraInViewer_m: [0.0125, -0.034, 0.0045],
        q_cameraToViewer: { x: 0.0015, y: -0.002, z: 0.0005, w: 0.99999638 },
        source: 'calibrated',
        uncertaintyM: 0.002,
      },
    },
    note: "a photo from a camera beside the XR viewer (getUserMedia): the pose is the camera's, and the lever arm and turn from the viewer are stated with their source and uncertainty",
  },
];

const expected = {
  format_version: '1',
  description:
    'JPEGs written by frontend/src/imagepose/writer.ts (scripts/write-pose-vectors.ts); a reader must recover `expected`.',
  tolerances: {
    xmp_position_deg: 0,
    xmp_altitude_m: 0,
    quaternion: 1e-12,
    angle_deg: 1e-9,
    gps_dms_deg: 1e-6 / 3600 / 2,
    gps_altitude_m: 0.0005,
    gps_img_direction_deg: 0.005,
    intrinsics_px: 1e-9,
  },
  cases: [] as unknown[],
};

for (const c of cases) {
  const q = quaternionFromHpr(c.hpr.heading_deg, c.hpr.pitch_deg, c.hpr.roll_deg);
  const pose: ImagePose = { ...c.pose, q_cameraToEnu: q };
  const base = new Uint8Array(readFileSync(dir + c.base));
  const out = writePoseMetadata(base, pose);
  writeFileSync(`${dir}${c.name}.jpg`, out);
  const heading = ((c.hpr.heading_deg % 360) + 360) % 360;
  expected.cases.push({
    name: c.name,
    file: `${c.name}.jpg`,
    base: c.base,
    note: c.note,
    input: { hpr: c.hpr, pose },
    expected: {
      latitude_deg: c.pose.latitudeDeg,
      longitude_deg: c.pose.longitudeDeg,
      altitude_m: c.pose.altitudeMslM,
      altitude_ellipsoid_m: c.pose.altitudeEllipsoidM ?? null,
      q_cameraToEnu: q,
      heading_deg: heading,
      pitch_deg: c.hpr.pitch_deg,
      roll_deg: c.hpr.roll_deg,
      registration_mode: c.pose.registrationMode,
      position_uncertainty_m: c.pose.positionUncertaintyM,
      heading_uncertainty_deg: c.pose.headingUncertaintyDeg,
      capture_time: new Date(c.pose.captureTimeMs).toISOString(),
      gps_img_direction_deg: gpsImgDirectionHundredths(heading) / 100,
      gps_latitude_ref: c.pose.latitudeDeg < 0 ? 'S' : 'N',
      gps_longitude_ref: c.pose.longitudeDeg < 0 ? 'W' : 'E',
      gps_altitude_ref: c.pose.altitudeMslM < 0 ? 1 : 0,
      image_size_px: [64, 48],
      intrinsics: c.pose.intrinsics,
      camera_offset: c.pose.cameraOffset === undefined ? null : {
        t_cameraInViewer_m: c.pose.cameraOffset.t_cameraInViewer_m,
        q_cameraToViewer: normalizeQuaternion(c.pose.cameraOffset.q_cameraToViewer),
        source: c.pose.cameraOffset.source,
        uncertainty_m: c.pose.cameraOffset.uncertaintyM,
      },
    },
  });
}

writeFileSync(`${dir}expected.json`, JSON.stringify(expected, null, 2) + '\n');
console.log(`wrote ${cases.length} pose vectors to ${dir}`);
