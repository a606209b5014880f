import { describe, expect, it } from 'vitest';
import type { RegistrationOutput } from '../registration/types.ts';
import { enuToGeodetic, geodeticToEnu } from '../geo/index.ts';
import { intrinsicsFromProjection, matrixFromQuaternion } from '../imagepose/index.ts';
import { PoseHistory, slerp } from './pose-history.ts';
import { bracketedPose, coverIntrinsics, imagePoseOf, REAR_CAMERA_OFFSET, stillIntrinsics } from './photo-pose.ts';

const yawQuat = (deg: number) => ({ x: 0, y: 0, z: Math.sin((deg * Math.PI) / 360), w: Math.cos((deg * Math.PI) / 360) });
// A 60 deg vertical field of view on a 412 x 915 portrait view, principal point slightly off centre.
const f = 1 / Math.tan(Math.PI / 6);
const aspect = 412 / 915;
const P = [f / aspect, 0, 0, 0, 0, f, 0, 0, 0.01, -0.02, -1.0002, -1, 0, 0, -0.2, 0];

function output(t: number, over: Partial<{ lat: number; lon: number; alt: number; yaw: number; mode: RegistrationOutput['mode']; sigma: number; heading: number }> = {}): RegistrationOutput {
  const mode = over.mode ?? 'rtk';
  const registered = mode === 'rtk' || mode === 'vio-only';
  return {
    t, mode, registered,
    pose: registered ? { lat: over.lat ?? 40.87, lon: over.lon ?? 14.25, alt: over.alt ?? 20, q_viewerToEnu: yawQuat(over.yaw ?? 0) } : null,
    xrToEnu: registered ? { origin: { lat: 40.87, lon: 14.25, alt: 10, alt_ellipsoid: 56.5 }, yaw_xrToEnu_deg: 0, q_xrToEnu: yawQuat(0), t_xrOriginInEnu_m: [0, 0, 0], matrix_xrToEnu: [] } : null,
    sigma_pos_m: registered ? over.sigma ?? 0.02 : null,
    sigma_alt_m: registered ? 0.03 : null,
    sigma_heading_deg: registered ? over.heading ?? 0.3 : null,
    indicator: 'green', reason: '', latency_s: 0.18,
  };
}

describe('PoseHistory', () => {
  it('interpolates between the frames around the image time: position linearly, orientation along the arc', () => {
    const h = new PoseHistory();
    h.push(output(10, { lat: 40.87, lon: 14.25, alt: 20, yaw: 0 }));
    h.push(output(10.1, { lat: 40.8701, lon: 14.2502, alt: 21, yaw: 20 }));
    const { pose } = h.at(10.025);
    expect(pose).not.toBeNull();
    expect(pose!.lat).toBeCloseTo(40.870025, 12);
    expect(pose!.lon).toBeCloseTo(14.25005, 12);
    expect(pose!.alt).toBeCloseTo(20.25, 12);
    // A quarter of the way from 0 to 20 degrees about the vertical.
    const q = pose!.q_viewerToEnu;
    expect(2 * Math.atan2(q.z, q.w) * 180 / Math.PI).toBeCloseTo(5, 9);
    // Undulation of the engine's origin (46.5 m) added to the MSL height.
    expect(pose!.alt_ellipsoid).toBeCloseTo(66.75, 9);
  });

  it('carries the worse mode and the larger sigmas of its two frames', () => {
    const h = new PoseHistory();
    h.push(output(1, { mode: 'rtk', sigma: 0.02, heading: 0.2 }));
    h.push(output(1.02, { mode: 'vio-only', sigma: 0.3, heading: 0.5 }));
    const { pose } = h.at(1.001);
    expect(pose!.mode).toBe('vio-only');
    expect(pose!.sigma_pos_m).toBe(0.3);
    expect(pose!.sigma_heading_deg).toBe(0.5);
  });

  it('says why it has no pose: before registration, before the kept frames, too long after the latest', () => {
    const h = new PoseHistory({ maxGap_s: 0.1 });
    expect(h.at(0).why).toBe('no XR frame yet');
    h.push(output(1, { mode: 'aligning' }));
    h.push(output(1.02));
    expect(h.at(1.01).pose).toBeNull();
    expect(h.at(0.5).why).toMatch(/older/);
    expect(h.at(1.05).pose!.t).toBe(1.05);
    expect(h.at(1.5).why).toMatch(/after the latest XR frame/);
  });

  it('keeps only its capacity and starts again when time goes back (a new XR session)', () => {
    const h = new PoseHistory({ capacity: 3 });
    for (let i = 0; i < 10; i++) h.push(output(i * 0.1));
    expect(h.at(0.55).pose).toBeNull();
    expect(h.at(0.85).pose).not.toBeNull();
    h.push(output(0.05));
    expect(h.latest_t).toBe(0.05);
    expect(h.at(0.85).pose).toBeNull();
  });
});

describe('slerp', () => {
  it('takes the short arc when the quaternions have opposite signs', () => {
    const a = yawQuat(10);
    const b = yawQuat(30);
    const minusB = { x: -b.x, y: -b.y, z: -b.z, w: -b.w };
    const q = slerp(a, minusB, 0.5);
    const angle = (2 * Math.atan2(q.z, q.w) * 180) / Math.PI;
    expect(Math.abs(((angle % 360) + 360) % 360 - 20)).toBeLessThan(1e-9);
  });
});

describe('coverIntrinsics', () => {

  it('is the view\'s own intrinsics for an image of the view\'s size', () => {
    expect(coverIntrinsics(P, 412, 915, 412, 915)).toEqual(intrinsicsFromProjection(P, 412, 915));
  });

  it('scales the focal length with the image when it covers the view: same field of view along the view\'s tighter axis', () => {
    // Landscape 1920 x 1080 image under a portrait view: its height spans the view's height.
    const k = coverIntrinsics(P, 412, 915, 1920, 1080);
    const vfov = 2 * Math.atan(1080 / 2 / k.fyPx);
    expect(vfov).toBeCloseTo(Math.PI / 3, 12);
    expect(k.fxPx).toBeCloseTo(k.fyPx, 9);
    // The view's principal-point offset, in image pixels.
    const view = intrinsicsFromProjection(P, 412, 915);
    expect(k.cyPx - 540).toBeCloseTo((view.cyPx - 457.5) * (1080 / 915), 9);
  });

  it('goes into the writer\'s pose with the engine\'s mode and sigmas', () => {
    const h = new PoseHistory();
    h.push(output(3, { mode: 'vio-only', sigma: 0.25, heading: 1.5 }));
    const k = coverIntrinsics(P, 412, 915, 640, 480);
    const pose = h.at(3).pose!;
    const p = imagePoseOf(pose, k, 1.8e12 + 0.4, REAR_CAMERA_OFFSET);
    expect(p).toMatchObject({ registrationMode: 'vio-only', positionUncertaintyM: 0.25, headingUncertaintyDeg: 1.5, verticalUncertaintyM: 0.03, captureTimeMs: 1.8e12, intrinsics: k });
    // The assumed rear camera is the viewer: the same position and orientation, the assumption stated.
    expect([p.latitudeDeg, p.longitudeDeg, p.altitudeMslM, p.altitudeEllipsoidM]).toEqual([pose.lat, pose.lon, pose.alt, pose.alt_ellipsoid]);
    expect(p.q_cameraToEnu).toEqual(pose.q_viewerToEnu);
    expect(p.cameraOffset).toEqual({ t_cameraInViewer_m: [0, 0, 0], q_cameraToViewer: { x: 0, y: 0, z: 0, w: 1 }, source: 'assumed', uncertaintyM: 0.02 });
  });

  it('carries the viewer pose through a stated lever arm and turn to the camera', () => {
    const h = new PoseHistory();
    h.push(output(3, { yaw: 90 })); // viewer x axis -> ENU North
    const pose = h.at(3).pose!;
    const q_cameraToViewer = { x: Math.sin(Math.PI / 12), y: 0, z: 0, w: Math.cos(Math.PI / 12) }; // 30 deg about the viewer's x
    const offset = { t_cameraInViewer_m: [0.1, -0.02, 0.005] as const, q_cameraToViewer, source: 'calibrated' as const, uncertaintyM: 0.001 };
    const p = imagePoseOf(pose, coverIntrinsics(P, 412, 915, 640, 480), 1.8e12, offset);
    // Yaw 90 deg about Up: viewer x -> North, viewer y -> West, viewer z -> Up.
    const d = geodeticToEnu({ lat_deg: pose.lat, lon_deg: pose.lon, h_ellipsoid_m: pose.alt_ellipsoid }, { lat_deg: p.latitudeDeg, lon_deg: p.longitudeDeg, h_ellipsoid_m: p.altitudeEllipsoidM! });
    // To 10 nm: a latitude near 41 deg is a double to about 1 nm.
    expect(d[0]).toBeCloseTo(0.02, 8);
    expect(d[1]).toBeCloseTo(0.1, 8);
    expect(d[2]).toBeCloseTo(0.005, 8);
    expect(p.altitudeMslM - pose.alt).toBeCloseTo(p.altitudeEllipsoidM! - pose.alt_ellipsoid, 12);
    // R_cameraToEnu = R_viewerToEnu R_cameraToViewer: the camera's optical axis (-z) is (0, sin 30, -cos 30)
    // in the viewer frame, whose y is West.
    const r = matrixFromQuaternion(p.q_cameraToEnu);
    const axis = [-r[2]!, -r[5]!, -r[8]!];
    expect(axis[0]).toBeCloseTo(-Math.sin(Math.PI / 6), 12);
    expect(axis[1]).toBeCloseTo(0, 12);
    expect(axis[2]).toBeCloseTo(-Math.cos(Math.PI / 6), 12);
    expect(p.cameraOffset).toBe(offset);
  });
});

describe('full-resolution stills', () => {
  it('a 4:3 still shares the 16:9 video frames\' horizontal field of view, its principal point offset scaled', () => {
    const video = coverIntrinsics(P, 412, 915, 2160, 3840); // portrait video frames
    const still = stillIntrinsics(video, 3000, 4000);
    const vfov = (k: { heightPx: number; fyPx: number }) => 2 * Math.atan(k.heightPx / 2 / k.fyPx);
    expect(vfov(still)).toBeCloseTo(vfov(video), 12); // the long side, here vertical
    expect(2 * Math.atan(still.widthPx / 2 / still.fxPx)).toBeGreaterThan(2 * Math.atan(video.widthPx / 2 / video.fxPx));
    expect((still.cyPx - 2000) / (video.cyPx - 1920)).toBeCloseTo(4000 / 3840, 12);
  });

  it('widens the sigmas by the motion across the exposure bracket, as a uniform instant would', () => {
    const h = new PoseHistory();
    const origin = { lat_deg: 40.87, lon_deg: 14.25, h_ellipsoid_m: 66.5 };
    const to = enuToGeodetic(origin, [0.6, 0.8, -0.3]); // 1 m horizontally, 0.3 m down
    h.push(output(1, { sigma: 0.02, heading: 0.2 }));
    h.push(output(2, { lat: to.lat_deg, lon: to.lon_deg, alt: 20 - 0.3, yaw: 6, sigma: 0.02, heading: 0.2 }));
    const start = h.at(1).pose!, middle = h.at(1.5).pose!, end = h.at(2).pose!;
    const p = bracketedPose(middle, start, end);
    expect(p.sigma_pos_m).toBeCloseTo(Math.sqrt(0.02 ** 2 + 1 / 12), 6);
    expect(p.sigma_alt_m).toBeCloseTo(Math.sqrt(0.03 ** 2 + 0.09 / 12), 6);
    expect(p.sigma_heading_deg).toBeCloseTo(Math.sqrt(0.2 ** 2 + 36 / 12), 9);
    expect([p.lat, p.lon, p.q_viewerToEnu]).toEqual([middle.lat, middle.lon, middle.q_viewerToEnu]);
    // No motion, no widening.
    expect(bracketedPose(start, start, start)).toEqual(start);
  });
});
