/**
 * The pose writer produces JPEGs whose EXIF GPS and XMP an independent reader (exifr) decodes to the
 * pose that went in; the orientation convention matches hand-worked rotations.
 */
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import exifr from 'exifr';
import fc from 'fast-check';
import { describe, expect, it } from 'vitest';
import { dmsRationals, rational } from './exif.ts';
import { hprFromQuaternion, matrixFromQuaternion, quaternionFromHpr } from './orientation.ts';
import { PoseWriteError, writePoseMetadata, type ImagePose } from './writer.ts';

const vectorsDir = fileURLToPath(new URL('../../../tests/vectors/image-pose/', import.meta.url));
const base = new Uint8Array(readFileSync(vectorsDir + 'base.jpg'));

const S45 = Math.SQRT1_2;

function pose(overrides: Partial<ImagePose> = {}): ImagePose {
  return {
    latitudeDeg: 40.86919,
    longitudeDeg: 14.25741,
    altitudeMslM: 12.5,
    q_cameraToEnu: quaternionFromHpr(37.25, 25, -3.5),
    intrinsics: { widthPx: 64, heightPx: 48, fxPx: 50, fyPx: 50, cxPx: 32, cyPx: 24 },
    registrationMode: 'rtk',
    positionUncertaintyM: 0.014,
    headingUncertaintyDeg: 0.3,
    captureTimeMs: Date.UTC(2026, 11, 14, 10, 21, 7, 250),
    ...overrides,
  };
}

/** Optical axis (-z of the camera) in ENU. */
function opticalAxis(q: ImagePose['q_cameraToEnu']): number[] {
  const m = matrixFromQuaternion(q);
  return [-m[2], -m[5], -m[8]];
}

describe('orientation convention', () => {
  it('a level camera looking North is a +90 degree rotation about East', () => {
    const q = quaternionFromHpr(0, 0, 0);
    expect(q.x).toBeCloseTo(S45, 14);
    expect(q.y).toBeCloseTo(0, 14);
    expect(q.z).toBeCloseTo(0, 14);
    expect(q.w).toBeCloseTo(S45, 14);
  });

  it('heading 90 points the optical axis East and keeps the image top Up', () => {
    const q = quaternionFromHpr(90, 0, 0);
    const [e, n, u] = opticalAxis(q);
    expect(e).toBeCloseTo(1, 12);
    expect(n).toBeCloseTo(0, 12);
    expect(u).toBeCloseTo(0, 12);
    const m = matrixFromQuaternion(q);
    expect(m[8]).toBeCloseTo(0, 12); // camera z has no Up component
    expect(m[7]).toBeCloseTo(1, 12); // camera y is Up
  });

  it('positive pitch raises the optical axis and positive roll lowers the right edge of the image', () => {
    const [, , up] = opticalAxis(quaternionFromHpr(0, 30, 0));
    expect(up).toBeCloseTo(Math.sin(Math.PI / 6), 12);
    const m = matrixFromQuaternion(quaternionFromHpr(0, 0, 10));
    expect(m[6]).toBeCloseTo(-Math.sin((10 * Math.PI) / 180), 12); // camera x gets a downward component
  });

  it('heading, pitch and roll survive a trip through the quaternion', () => {
    fc.assert(
      fc.property(
        fc.double({ min: 0, max: 359.999, noNaN: true }),
        fc.double({ min: -89.9, max: 89.9, noNaN: true }),
        fc.double({ min: -179.9, max: 179.9, noNaN: true }),
        (h, p, r) => {
          const back = hprFromQuaternion(quaternionFromHpr(h, p, r));
          // 2026-12-14: a heading of 0 came back as 359.99999999999994, the same direction; compare on
          // the circle, not on the line.
          const dHeading_deg = ((back.heading_deg - h + 540) % 360) - 180;
          expect(Math.abs(dHeading_deg)).toBeLessThan(5e-8);
          expect(back.heading_deg >= 0 && back.heading_deg < 360).toBe(true);
          expect(back.pitch_deg).toBeCloseTo(p, 7);
          expect(back.roll_deg).toBeCloseTo(r, 7);
        },
      ),
      { numRuns: 300 },
    );
  });

  it('a nadir view keeps its heading as the azimuth of the image top and reports roll 0', () => {
    const back = hprFromQuaternion(quaternionFromHpr(45, -90, 0));
    expect(back.heading_deg).toBeCloseTo(45, 9);
    expect(back.pitch_deg).toBeCloseTo(-90, 9);
    expect(back.roll_deg).toBe(0);
  });
});

describe('EXIF rationals', () => {
  it('carries rounded seconds into minutes and degrees', () => {
    expect(dmsRationals(10.99999999999999)).toEqual([
      [11, 1],
      [0, 1],
      [0, 1_000_000],
    ]);
    expect(dmsRationals(40.5)).toEqual([
      [40, 1],
      [30, 1],
      [0, 1_000_000],
    ]);
  });

  it('refuses negative and non-finite values', () => {
    expect(() => rational(-1, 1000)).toThrow(RangeError);
    expect(() => rational(Number.NaN, 1000)).toThrow(RangeError);
  });
});

describe('writePoseMetadata', () => {
  it('keeps JFIF first, then writes Exif and XMP APP1 segments', () => {
    const out = writePoseMetadata(base, pose());
    expect([out[0], out[1], out[2], out[3]]).toEqual([0xff, 0xd8, 0xff, 0xe0]);
    const app0Length = (out[4]! << 8) | out[5]!;
    const p = 4 + app0Length;
    expect([out[p], out[p + 1]]).toEqual([0xff, 0xe1]);
    expect(new TextDecoder().decode(out.subarray(p + 4, p + 10))).toBe('Exif\0\0');
  });

  it('is read back by exifr as the pose that went in', async () => {
    const p = pose({ latitudeDeg: -33.856784, longitudeDeg: -151.215297, altitudeMslM: -2.75 });
    const out = writePoseMetadata(base, p);
    const tags = await exifr.parse(Buffer.from(out), { gps: true, xmp: true, tiff: true, exif: true, reviveValues: true });
    expect(tags.latitude).toBeCloseTo(-33.856784, 8);
    expect(tags.longitude).toBeCloseTo(-151.215297, 8);
    expect(Array.from(tags.GPSAltitudeRef as Uint8Array)).toEqual([1]); // BYTE, exifr gives the raw bytes
    expect(tags.GPSAltitude).toBeCloseTo(2.75, 6);
    expect(tags.GPSImgDirectionRef).toBe('T');
    expect(tags.GPSImgDirection).toBeCloseTo(37.25, 6);
    expect(tags.GPSMapDatum).toBe('WGS-84');
    expect(tags.GPSHPositioningError).toBeCloseTo(0.014, 6);
    expect(Number(tags.PoseHeadingDegrees)).toBeCloseTo(37.25, 9);
    expect(Number(tags.PosePitchDegrees)).toBeCloseTo(25, 9);
    expect(Number(tags.PoseRollDegrees)).toBeCloseTo(-3.5, 9);
  });

  it('merges into an Exif segment the encoder already wrote: its Make stays, its GPS IFD is replaced', async () => {
    const old = new Uint8Array(readFileSync(vectorsDir + 'base-with-old-exif.jpg'));
    const out = writePoseMetadata(old, pose());
    const tags = await exifr.parse(Buffer.from(out), { gps: true, tiff: true });
    expect(tags.Make).toBe('OldCam');
    expect(tags.latitude).toBeCloseTo(40.86919, 8);
  });

  it('refuses input that is not a JPEG and poses that cannot be right', () => {
    expect(() => writePoseMetadata(new Uint8Array([0x89, 0x50, 0x4e, 0x47]), pose())).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ latitudeDeg: 91 }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ positionUncertaintyM: Number.NaN }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base.subarray(0, 40), pose())).toThrow(PoseWriteError);
    const offset = { t_cameraInViewer_m: [0, 0, 0] as const, q_cameraToViewer: { x: 0, y: 0, z: 0, w: 1 }, source: 'assumed' as const, uncertaintyM: 0.02 };
    expect(() => writePoseMetadata(base, pose({ cameraOffset: { ...offset, uncertaintyM: -0.01 } }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ cameraOffset: { ...offset, q_cameraToViewer: { x: 0, y: 0, z: 0, w: 0 } } }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ cameraOffset: { ...offset, t_cameraInViewer_m: [0, Number.NaN, 0] } }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ cameraOffset: { ...offset, source: 'guessed' as 'assumed' } }))).toThrow(PoseWriteError);
    expect(() => writePoseMetadata(base, pose({ cameraOffset: offset }))).not.toThrow();
  });
});

interface VectorCase {
  name: string;
  file: string;
  base: string;
  input: { pose: ImagePose };
  expected: { heading_deg: number; pitch_deg: number; roll_deg: number };
}

describe('shared vectors (tests/vectors/image-pose)', () => {
  const vectors = JSON.parse(readFileSync(vectorsDir + 'expected.json', 'utf8')) as { cases: VectorCase[] };

  it.each(vectors.cases)('the writer still produces $name byte for byte', (c) => {
    const written = writePoseMetadata(new Uint8Array(readFileSync(vectorsDir + c.base)), c.input.pose);
    expect(Buffer.from(written).equals(readFileSync(vectorsDir + c.file))).toBe(true);
  });

  it.each(vectors.cases)('$name: the quaternion gives back the angles it was built from', (c) => {
    const hpr = hprFromQuaternion(c.input.pose.q_cameraToEnu);
    expect(hpr.heading_deg).toBeCloseTo(c.expected.heading_deg, 9);
    expect(hpr.pitch_deg).toBeCloseTo(c.expected.pitch_deg, 9);
    expect(hpr.roll_deg).toBeCloseTo(c.expected.roll_deg, 9);
  });
});
