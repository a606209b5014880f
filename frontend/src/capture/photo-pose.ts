/**
 * What a captured photo states about itself, in the pose writer's terms (imagepose/): the engine's
 * pose, mode and sigmas at the image's instant, and the camera's pinhole intrinsics. Pure.
 *
 * Intrinsics: with WebXR raw camera access the image is the XR view's own camera image, so the
 * view's projection matrix gives them exactly (imagepose/capture.ts). Through getUserMedia the
 * image comes from the rear camera that the AR view shows: the view is that camera's picture
 * scaled to cover the screen and centred (how AR runtimes fill a phone screen), so the focal length
 * in image pixels is the view's divided by that scale, and the principal point moves with it.
 *
 * Camera offset: the registration tracks the XR viewer. The raw camera image is the viewer's own
 * (zero offset, exactly). A getUserMedia camera is one the runtime does not track: it is taken to
 * sit at the viewer (the phone's rear camera that the AR session also uses), and the photo states
 * that assumption with its uncertainty (imagepose/writer.ts CameraOffset).
 */

import { enuToGeodetic, geodeticToEnu } from '../geo/index.ts';
import {
  intrinsicsFromProjection, matrixFromQuaternion, multiplyQuaternions, type CameraOffset, type ImagePose, type PinholeIntrinsics,
} from '../imagepose/index.ts';
import type { CapturePose } from './pose-history.ts';

const IDENTITY = { x: 0, y: 0, z: 0, w: 1 } as const;

/** The XR view's own camera image: it belongs to the viewer pose exactly. */
export const XR_CAMERA_OFFSET: CameraOffset = { t_cameraInViewer_m: [0, 0, 0], q_cameraToViewer: IDENTITY, source: 'xr-camera', uncertaintyM: 0 };

/**
 * A getUserMedia rear camera: taken to be the viewer. A phone's rear lenses sit within a few
 * centimetres of each other, and getUserMedia may open another lens than the one the XR runtime
 * tracks; 2 cm (1 sigma) states that.
 */
export const REAR_CAMERA_OFFSET: CameraOffset = { t_cameraInViewer_m: [0, 0, 0], q_cameraToViewer: IDENTITY, source: 'assumed', uncertaintyM: 0.02 };

export const CAPTURE_SOFTWARE = 'Campata AR';

/**
 * Intrinsics of a camera image (imageW x imageH px) whose centred cover-scaled picture is the XR
 * view (viewW x viewH CSS px) with this projection matrix (WebGL, column-major).
 */
export function coverIntrinsics(projection: ArrayLike<number>, viewW: number, viewH: number, imageW: number, imageH: number): PinholeIntrinsics {
  const view = intrinsicsFromProjection(projection, viewW, viewH);
  // Screen px per image px when the image covers the view (CSS object-fit: cover).
  const s = Math.max(viewW / imageW, viewH / imageH);
  return {
    widthPx: imageW,
    heightPx: imageH,
    fxPx: view.fxPx / s,
    fyPx: view.fyPx / s,
    cxPx: imageW / 2 + (view.cxPx - viewW / 2) / s,
    cyPx: imageH / 2 + (view.cyPx - viewH / 2) / s,
  };
}

/**
 * Intrinsics of a still (stillW x stillH, upright) from those of the video frames the AR view
 * shows: the still and the video frames are taken to share the sensor's long side (a phone's 16:9
 * video is its 4:3 sensor cropped across the short side), so the focal length and the principal
 * point's offset from the centre scale by the ratio of the long sides.
 */
export function stillIntrinsics(video: PinholeIntrinsics, stillW: number, stillH: number): PinholeIntrinsics {
  const s = Math.max(stillW, stillH) / Math.max(video.widthPx, video.heightPx);
  return {
    widthPx: stillW,
    heightPx: stillH,
    fxPx: video.fxPx * s,
    fyPx: video.fyPx * s,
    cxPx: stillW / 2 + (video.cxPx - video.widthPx / 2) * s,
    cyPx: stillH / 2 + (video.cyPx - video.heightPx / 2) * s,
  };
}

/**
 * The pose of a still exposed at an unknown instant within [start.t, end.t] (takePhoto tells no
 * time): the pose at the middle, its sigmas widened by the motion across the bracket. With the
 * instant uniform over the bracket and the motion steady, the error of taking the middle has a
 * standard deviation of the motion over the bracket / sqrt(12) (a uniform distribution's), added
 * in quadrature: horizontally, vertically, and in heading (the whole turn, an upper bound).
 */
export function bracketedPose(middle: CapturePose, start: CapturePose, end: CapturePose): CapturePose {
  const d = geodeticToEnu({ lat_deg: start.lat, lon_deg: start.lon, h_ellipsoid_m: start.alt_ellipsoid }, { lat_deg: end.lat, lon_deg: end.lon, h_ellipsoid_m: end.alt_ellipsoid });
  const dot = Math.abs(start.q_viewerToEnu.x * end.q_viewerToEnu.x + start.q_viewerToEnu.y * end.q_viewerToEnu.y + start.q_viewerToEnu.z * end.q_viewerToEnu.z + start.q_viewerToEnu.w * end.q_viewerToEnu.w);
  const turn_deg = (2 * Math.acos(Math.min(1, dot)) * 180) / Math.PI;
  const widen = (sigma: number, motion: number) => Math.hypot(sigma, motion / Math.sqrt(12));
  return {
    ...middle,
    sigma_pos_m: widen(middle.sigma_pos_m, Math.hypot(d[0]!, d[1]!)),
    sigma_alt_m: middle.sigma_alt_m === null ? null : widen(middle.sigma_alt_m, Math.abs(d[2]!)),
    sigma_heading_deg: widen(middle.sigma_heading_deg, turn_deg),
  };
}

/**
 * The pose writer's input for a photo: the camera's pose, the viewer's carried through `offset`
 * (stated in the photo): p_camera = p_viewer + R(q_viewerToEnu) t_cameraInViewer (in ENU at the
 * viewer), q_cameraToEnu = q_viewerToEnu * q_cameraToViewer. A zero lever arm leaves the position
 * as it is. `captureTimeMs` is Unix milliseconds (UTC).
 */
export function imagePoseOf(pose: CapturePose, intrinsics: PinholeIntrinsics, captureTimeMs: number, offset: CameraOffset): ImagePose {
  let { lat, lon, alt, alt_ellipsoid } = pose;
  const [tx, ty, tz] = offset.t_cameraInViewer_m;
  if (tx !== 0 || ty !== 0 || tz !== 0) {
    const r = matrixFromQuaternion(pose.q_viewerToEnu);
    const d_enu = [0, 3, 6].map((i) => r[i]! * tx + r[i + 1]! * ty + r[i + 2]! * tz);
    const at = enuToGeodetic({ lat_deg: lat, lon_deg: lon, h_ellipsoid_m: alt_ellipsoid }, d_enu);
    lat = at.lat_deg;
    lon = at.lon_deg;
    alt += at.h_ellipsoid_m - alt_ellipsoid;
    alt_ellipsoid = at.h_ellipsoid_m;
  }
  const out: ImagePose = {
    latitudeDeg: lat,
    longitudeDeg: lon,
    altitudeMslM: alt,
    altitudeEllipsoidM: alt_ellipsoid,
    q_cameraToEnu: multiplyQuaternions(pose.q_viewerToEnu, offset.q_cameraToViewer),
    cameraOffset: offset,
    intrinsics,
    registrationMode: pose.mode,
    positionUncertaintyM: pose.sigma_pos_m,
    headingUncertaintyDeg: Math.min(180, pose.sigma_heading_deg),
    captureTimeMs: Math.round(captureTimeMs),
    software: CAPTURE_SOFTWARE,
  };
  if (pose.sigma_alt_m !== null) out.verticalUncertaintyM = pose.sigma_alt_m;
  return out;
}
