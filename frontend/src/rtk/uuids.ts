/**
 * GATT identifiers of the three receiver links Campata speaks, and UUID normalisation.
 *
 * Web Bluetooth reports 128-bit lower-case UUIDs; session logs written by other tools may carry
 * 16-bit short forms ("2a67", "0x2A67"). `normalizeUuid` maps every form to the 128-bit one, so the
 * decoder routes records the same way whatever wrote them.
 */

/** Nordic UART Service: a byte pipe. TX notifies receiver output, RX takes corrections. */
export const NUS_SERVICE = '6e400001-b5a3-f393-e0a9-e50e24dcca9e';
export const NUS_RX_CHARACTERISTIC = '6e400002-b5a3-f393-e0a9-e50e24dcca9e';
export const NUS_TX_CHARACTERISTIC = '6e400003-b5a3-f393-e0a9-e50e24dcca9e';

/** Bluetooth SIG Location and Navigation Service (assigned number 0x1819). */
export const LNS_SERVICE = '00001819-0000-1000-8000-00805f9b34fb';
/** Location and Speed characteristic (0x2A67). */
export const LNS_LOCATION_AND_SPEED = '00002a67-0000-1000-8000-00805f9b34fb';
/** Position Quality characteristic (0x2A69). */
export const LNS_POSITION_QUALITY = '00002a69-0000-1000-8000-00805f9b34fb';

/** Campata RTK service and its RTK characteristic (layout: spec/rtk-characteristic.md). */
export const RTK_SERVICE = '7c1e0001-3b4f-4a8e-9d61-5f2c0a9e4b17';
export const RTK_CHARACTERISTIC = '7c1e0002-3b4f-4a8e-9d61-5f2c0a9e4b17';

const BASE_UUID_SUFFIX = '-0000-1000-8000-00805f9b34fb';

/**
 * The 128-bit lower-case form of a UUID given as 128-bit, 16-bit ("2a67", "0x2A67") or 32-bit
 * hexadecimal (Bluetooth Core Specification Vol 3 Part B §2.5.1: short UUIDs extend the base UUID).
 */
export function normalizeUuid(uuid: string | number): string {
  if (typeof uuid === 'number') return uuid.toString(16).padStart(8, '0') + BASE_UUID_SUFFIX;
  const text = uuid.trim().toLowerCase().replace(/^0x/, '');
  if (/^[0-9a-f]{4}$/.test(text)) return `0000${text}${BASE_UUID_SUFFIX}`;
  if (/^[0-9a-f]{8}$/.test(text)) return `${text}${BASE_UUID_SUFFIX}`;
  return text;
}
