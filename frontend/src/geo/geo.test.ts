/**
 * The client's geodesy reproduces the shared reference vectors (tests/vectors/geodesy.json), whose
 * values come from PROJ and GeographicLib, within the tolerances the vector file states.
 */
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { EnuFrame, ecefToGeodetic, geodeticToEcef, wrapLongitude_deg } from './wgs84.ts';
import { geodesicInverse } from './geodesic.ts';

interface Vectors {
  tolerances: Record<string, number>;
  geodetic_to_ecef: { name: string; lat: number; lon: number; h_ellipsoid: number; ecef: number[] }[];
  geodetic_to_enu: {
    name: string;
    origin: { lat: number; lon: number; h_ellipsoid: number };
    point: { lat: number; lon: number; h_ellipsoid: number };
    enu: number[];
  }[];
  geodesic: {
    name: string;
    from: { lat: number; lon: number };
    to: { lat: number; lon: number };
    distance_m: number;
    initial_bearing_deg: number;
  }[];
}

const vectorsPath = fileURLToPath(new URL('../../../tests/vectors/geodesy.json', import.meta.url));
const vectors = JSON.parse(readFileSync(vectorsPath, 'utf8')) as Vectors;
const tol = vectors.tolerances as Record<string, number>;

/** Angular difference in degrees, wrapped to [-180, 180). */
function dAngle(a: number, b: number): number {
  return wrapLongitude_deg(a - b);
}

describe('geodetic to ECEF', () => {
  it.each(vectors.geodetic_to_ecef)('matches PROJ at $name', (c) => {
    const ecef = geodeticToEcef(c.lat, c.lon, c.h_ellipsoid);
    for (let i = 0; i < 3; i++) expect(Math.abs(ecef[i]! - c.ecef[i]!)).toBeLessThanOrEqual(tol.ecef_m!);
  });

  it.each(vectors.geodetic_to_ecef)('inverts back to the geodetic point at $name', (c) => {
    const g = ecefToGeodetic(c.ecef[0]!, c.ecef[1]!, c.ecef[2]!);
    expect(Math.abs(g.lat_deg - c.lat)).toBeLessThanOrEqual(tol.geodetic_deg!);
    // Longitude is meaningless at the pole; every site here is off it.
    expect(Math.abs(dAngle(g.lon_deg, c.lon))).toBeLessThanOrEqual(tol.geodetic_deg!);
    expect(Math.abs(g.h_ellipsoid_m - c.h_ellipsoid)).toBeLessThanOrEqual(tol.height_m!);
  });
});

describe('geodetic to ENU', () => {
  it.each(vectors.geodetic_to_enu)('matches PROJ topocentric at $name', (c) => {
    const frame = new EnuFrame(c.origin.lat, c.origin.lon, c.origin.h_ellipsoid);
    const enu = frame.fromGeodetic(c.point.lat, c.point.lon, c.point.h_ellipsoid);
    for (let i = 0; i < 3; i++) expect(Math.abs(enu[i]! - c.enu[i]!)).toBeLessThanOrEqual(tol.enu_m!);
  });

  it.each(vectors.geodetic_to_enu)('inverts the PROJ ENU coordinates back to the point at $name', (c) => {
    const frame = new EnuFrame(c.origin.lat, c.origin.lon, c.origin.h_ellipsoid);
    const g = frame.toGeodetic(c.enu[0]!, c.enu[1]!, c.enu[2]!);
    expect(Math.abs(g.lat_deg - c.point.lat)).toBeLessThanOrEqual(tol.geodetic_deg!);
    expect(Math.abs(dAngle(g.lon_deg, c.point.lon))).toBeLessThanOrEqual(tol.geodetic_deg!);
    expect(Math.abs(g.h_ellipsoid_m - c.point.h_ellipsoid)).toBeLessThanOrEqual(tol.height_m!);
  });

  it('refuses an origin that is not a place on Earth', () => {
    expect(() => new EnuFrame(Number.NaN, 0, 0)).toThrow(RangeError);
    expect(() => new EnuFrame(91, 0, 0)).toThrow(RangeError);
  });
});

describe('geodesic inverse (Karney)', () => {
  it.each(vectors.geodesic)('matches GeographicLib at $name', (c) => {
    const r = geodesicInverse(c.from.lat, c.from.lon, c.to.lat, c.to.lon);
    const dTol = Math.max(tol.geodesic_distance_m!, tol.geodesic_relative_distance! * c.distance_m);
    expect(Math.abs(r.distance_m - c.distance_m)).toBeLessThanOrEqual(dTol);
    expect(Math.abs(dAngle(r.initialBearing_deg, c.initial_bearing_deg))).toBeLessThanOrEqual(tol.bearing_deg!);
    expect(r.initialBearing_deg).toBeGreaterThanOrEqual(0);
    expect(r.initialBearing_deg).toBeLessThan(360);
  });

  it('rejects non-finite input instead of returning NaN', () => {
    expect(() => geodesicInverse(Number.NaN, 0, 1, 1)).toThrow(RangeError);
  });
});
