/**
 * Session log records (JSON Lines), version 1: the contract between the recording client, the
 * simulator (`campata sim`), the replay harness and the benchmark. The JSON Schema beside this file
 * (session-log.schema.json) is normative; these types mirror it.
 */

export interface Vec3 { x: number; y: number; z: number }
export interface Quat { x: number; y: number; z: number; w: number }

export type FixType = 'none' | 'single' | 'dgps' | 'float' | 'fixed' | 'dead-reckoning';

export interface MetaRecord {
  type: 'meta';
  format: 'campata-session';
  version: 1;
  source: 'device' | 'simulator' | 'import';
  created?: string;
  device?: Record<string, unknown>;
  receiver?: Record<string, unknown>;
  scenario?: string;
  seed?: number;
  geoid_undulation_m?: number;
  assumptions?: Record<string, unknown>;
  [extra: string]: unknown;
}

/** The WebXR viewer pose in the session's reference space. */
export interface XrRecord {
  type: 'xr';
  /** Seconds on the device's monotonic clock. */
  t: number;
  position: Vec3;
  orientation: Quat;
  emulated_position?: boolean;
}

/** The XR reference space was reset; later poses are in a new frame. */
export interface ResetRecord {
  type: 'reset';
  t: number;
  transform?: { position: Vec3; orientation: Quat };
}

/** A parsed GNSS fix at its time of arrival. Accuracies are 1-sigma metres as reported. */
export interface FixRecord {
  type: 'fix';
  t: number;
  lat: number;
  lon: number;
  /** Metres above mean sea level. */
  alt: number | null;
  /** Metres above the WGS-84 ellipsoid. */
  alt_ellipsoid?: number | null;
  hacc: number | null;
  vacc?: number | null;
  fix: FixType;
  gnss_time?: string | null;
  satellites?: number | null;
  source?: string;
}

/** One raw BLE notification or read value, base64. */
export interface BleRecord {
  type: 'ble';
  t: number;
  service: string;
  characteristic: string;
  data: string;
}

export interface CaptureRecord {
  type: 'capture';
  t: number;
  id: string;
  file?: string;
  sha256?: string;
}

/** Simulated sessions only: the true viewer pose. */
export interface TruthRecord {
  type: 'truth';
  t: number;
  lat: number;
  lon: number;
  alt: number;
  q_viewer_to_enu: Quat;
}

export type SessionRecord = MetaRecord | XrRecord | ResetRecord | FixRecord | BleRecord | CaptureRecord | TruthRecord;

export const SESSION_FORMAT = 'campata-session';
export const SESSION_VERSION = 1;
