/** Capture helpers: intrinsics from a WebXR projection matrix, XR-to-ENU composition. */
import { describe, expect, it } from 'vitest';
import { cameraToEnu, intrinsicsFromProjection } from './capture.ts';
import { hprFromQuaternion } from './orientation.ts';

/** gl-matrix's perspective() for a vertical field of view fovy and aspect (column-major). */
function perspective(fovyRad: number, aspect: number, near: number, far: number): number[] {
  const f = 1 / Math.tan(fovyRad / 2);
  const nf = 1 / (near - far);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0];
}

describe('intrinsicsFromProjection', () => {
  it('gives the focal length of the vertical field of view and a centred principal point', () => {
    const k = intrinsicsFromProjection(perspective(Math.PI / 3, 4 / 3, 0.1, 1000), 1280, 960);
    // fy = (H / 2) / tan(fovy / 2) = 480 / tan(30 deg)
    expect(k.fyPx).toBeCloseTo(480 / Math.tan(Math.PI / 6), 9);
    expect(k.fxPx).toBeCloseTo(k.fyPx, 9); // square pixels
    expect(k.cxPx).toBeCloseTo(640, 9);
    expect(k.cyPx).toBeCloseTo(480, 9);
  });

  it('moves the principal point with an off-centre projection', () => {
    const p = perspective(Math.PI / 3, 4 / 3, 0.1, 1000);
    p[8] = 0.1; // shifts x_ndc by -0.1: the principal point moves left by 0.05 W
    expect(intrinsicsFromProjection(p, 1000, 750).cxPx).toBeCloseTo(450, 9);
  });

  it('refuses an orthographic matrix', () => {
    expect(() => intrinsicsFromProjection([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1], 10, 10)).toThrow(RangeError);
  });
});

describe('cameraToEnu', () => {
  it('a viewer looking down -z of an XR space whose -z points North is level and faces North', () => {
    const s = Math.SQRT1_2;
    // XR (x right, y up, -z forward) to ENU with -z_xr -> North, y_xr -> Up: +90 deg about East.
    const q_xrToEnu = { x: s, y: 0, z: 0, w: s };
    const identity = { x: 0, y: 0, z: 0, w: 1 };
    const hpr = hprFromQuaternion(cameraToEnu(q_xrToEnu, identity));
    expect(hpr.heading_deg).toBeCloseTo(0, 12);
    expect(hpr.pitch_deg).toBeCloseTo(0, 12);
    // The viewer turned 90 deg to the right (about XR y by -90 deg) faces East.
    const right = { x: 0, y: -s, z: 0, w: s };
    expect(hprFromQuaternion(cameraToEnu(q_xrToEnu, right)).heading_deg).toBeCloseTo(90, 12);
  });
});
