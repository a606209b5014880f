/**
 * Session logs read back what was written; malformed lines are refused with their line number and
 * schema-invalid records are skipped and counted.
 */
import { describe, expect, it } from 'vitest';
import { parseSession, SessionParseError, validateRecord } from './read.ts';
import { formatRecord, newMeta, SessionWriteError, SessionWriter } from './write.ts';

const xr = { type: 'xr' as const, t: 1.5, position: { x: 0.1, y: 1.6, z: -0.2 }, orientation: { x: 0, y: 0, z: 0, w: 1 } };
const fix = { type: 'fix' as const, t: 2, lat: 40.86919, lon: 14.25741, alt: 102.5, alt_ellipsoid: 148.5, hacc: 0.014, vacc: 0.021, fix: 'fixed' as const, gnss_time: '2026-01-01T12:00:00.000Z' };

describe('session log writer and reader', () => {
  it('reads back exactly the records it wrote', () => {
    const w = new SessionWriter(newMeta('device', { scenario: 'test' }));
    w.append(xr);
    w.append(fix);
    w.append({ type: 'reset', t: 3 });
    const parsed = parseSession(w.toString());
    expect(parsed.invalid).toEqual([]);
    expect(parsed.records).toEqual([newMeta('device', { scenario: 'test' }), xr, fix, { type: 'reset', t: 3 }]);
  });

  it('refuses to write a record that would not read back, or one that goes back in time', () => {
    expect(() => formatRecord({ ...fix, hacc: Number.NaN })).toThrow(SessionWriteError);
    const w = new SessionWriter(newMeta('device'));
    w.append(fix);
    expect(() => w.append({ ...xr, t: 1 })).toThrow(SessionWriteError);
  });

  it('names the line that is not JSON', () => {
    const text = [JSON.stringify(newMeta('device')), JSON.stringify(xr), '{"type": "xr", "t": 2,', JSON.stringify(fix)].join('\n');
    expect(() => parseSession(text)).toThrow(SessionParseError);
    try {
      parseSession(text);
    } catch (err) {
      expect((err as SessionParseError).line).toBe(3);
      expect((err as Error).message).toMatch(/^line 3: not valid JSON/);
    }
  });

  it('skips schema-invalid records with their line number and reason', () => {
    const text = [
      JSON.stringify(newMeta('simulator')),
      JSON.stringify({ ...fix, lat: 123 }),
      JSON.stringify({ ...xr, extra: 1 }),
      JSON.stringify({ type: 'teleport', t: 1 }),
      '',
      JSON.stringify(xr),
    ].join('\n');
    const parsed = parseSession(text);
    expect(parsed.records.length).toBe(2);
    expect(parsed.invalid.map((i) => i.line)).toEqual([2, 3, 4]);
    expect(parsed.invalid[0]!.reason).toMatch(/lat/);
    expect(parsed.invalid[1]!.reason).toMatch(/extra/);
    expect(parsed.invalid[2]!.reason).toMatch(/unknown record type/);
  });

  it('requires a meta record first', () => {
    expect(() => parseSession(JSON.stringify(xr))).toThrow(/meta/);
    expect(() => parseSession('')).toThrow(SessionParseError);
  });

  it('validates the fields the schema requires', () => {
    expect(validateRecord({ type: 'fix', t: 1, lat: 0, lon: 0, alt: null, hacc: null, fix: 'single' })).toBeNull();
    expect(validateRecord({ type: 'fix', t: 1, lat: 0, lon: 0, hacc: 0.1, fix: 'single' })).toMatch(/alt/);
    expect(validateRecord({ type: 'fix', t: 1, lat: 0, lon: 0, alt: 1, hacc: -1, fix: 'single' })).toMatch(/hacc/);
    expect(validateRecord({ type: 'ble', t: 1, service: 's', characteristic: 'c', data: 'not base64!' })).toMatch(/base64/);
    expect(validateRecord({ ...xr, orientation: { x: 0, y: 0, z: 0, w: 0 } })).toMatch(/zero quaternion/);
    expect(validateRecord({ ...xr, t: -1 })).toMatch(/t must/);
  });
});
