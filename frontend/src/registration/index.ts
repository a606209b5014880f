/**
 * The registration engine: fuses WebXR viewer poses (VIO) with RTK fixes into the device's
 * geographic 6-DoF pose. Pure TypeScript, no three.js, DOM or WebXR: the xr/ adapter turns the
 * output into three.js objects. Two estimators behind one interface: `campata` (default) and the
 * paper's method, `paper`, kept as the measured baseline.
 */
import { CampataRegistration, CAMPATA_DEFAULTS, type CampataOptions } from './campata/manager.ts';
import { PaperRegistration, PAPER_DEFAULTS, type PaperOptions } from './paper/manager.ts';
import type { RegistrationEstimator } from './types.ts';

export * from './types.ts';
export { CampataRegistration, CAMPATA_DEFAULTS, PaperRegistration, PAPER_DEFAULTS };
export type { CampataOptions, PaperOptions };

export type EstimatorName = 'paper' | 'campata';
export const ESTIMATORS: readonly EstimatorName[] = ['campata', 'paper'];

/** A new estimator by name; `geoidUndulation_m` (ellipsoid − MSL at the site) when known in advance. */
export function createEstimator(
  name: EstimatorName = 'campata',
  options: Partial<CampataOptions> | Partial<PaperOptions> = {},
  geoidUndulation_m: number | null = null,
): RegistrationEstimator {
  if (name === 'paper') return new PaperRegistration(options as Partial<PaperOptions>, geoidUndulation_m);
  if (name === 'campata') return new CampataRegistration(options as Partial<CampataOptions>, geoidUndulation_m);
  throw new RangeError(`unknown estimator "${String(name)}" (expected paper or campata)`);
}
