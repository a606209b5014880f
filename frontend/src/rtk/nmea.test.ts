import { describe, expect, it } from 'vitest';
import type { FixRecord } from '../session/types.ts';
import type { FixRejection } from './fix.ts';
import { nmeaChecksum, parseNmeaSentence } from './nmea.ts';
import { NusDecoder } from './nus.ts';
import { ascii, gnssLog, gpsdTpvs, referenceDecode } from './test-support.ts';

/** A sentence with its correct checksum appended (for hand-made cases; the checksum itself is
 * checked against real receiver sentences below). */
const sentence = (body: string): string => `$${body}*${nmeaChecksum(body).toString(16).toUpperCase().padStart(2, '0')}\r\n`;

function decodeAll(bytes: Uint8Array): { fixes: FixRecord[]; rejections: FixRejection[]; decoder: NusDecoder } {
  const rejections: FixRejection[] = [];
  const decoder = new NusDecoder({ onRejection: (r) => rejections.push(r) });
  const fixes = [...decoder.push(bytes, 0), ...decoder.flush()];
  return { fixes, rejections, decoder };
}

/** "hh:mm:ss" or "hh:mm:ss.ffffff" (pynmeagps) -> seconds of day. */
const secondsOfDay = (text: string): number => {
  const [h, m, s] = text.split(':').map(Number) as [number, number, number];
  return h * 3600 + m * 60 + s;
};

describe('NMEA checksum', () => {
  it('accepts the checksum every real Trimble sentence carries', () => {
    const lines = new TextDecoder().decode(gnssLog('gpsd-testlogs/nmea-rtk.log')).split('\n').filter((l) => l.startsWith('$'));
    expect(lines.length).toBeGreaterThan(200);
    for (const line of lines) {
      const parsed = parseNmeaSentence(line);
      expect('error' in parsed ? parsed.error : 'ok', line).toBe('ok');
    }
  });

  it('refuses a sentence whose checksum digit was altered', () => {
    const good = '$GNGGA,132819.60,4134.49795459,N,09345.03431408,W,2,10,0.9,278.161,M,-31.442,M,6.6,0133*6A';
    expect(parseNmeaSentence(good)).toMatchObject({ type: 'GGA', quality: 2 });
    expect(parseNmeaSentence(good.replace('*6A', '*6B'))).toMatchObject({ error: 'nmea-bad-checksum' });
  });
});

describe('NMEA fixes against gpsd (nmea-rtk.log, Trimble DGPS then RTK fixed)', () => {
  const { fixes } = decodeAll(gnssLog('gpsd-testlogs/nmea-rtk.log'));
  const tpvByTime = new Map<string, ReturnType<typeof gpsdTpvs>[number]>();
  for (const tpv of gpsdTpvs('nmea-rtk.log')) if (tpv.time && tpv.lat !== undefined) tpvByTime.set(tpv.time, tpv);
  const gpsdStatus: Record<number, string> = { 2: 'dgps', 3: 'fixed', 4: 'float' };

  it('gives one fix per GGA sentence, with the fix quality pynmeagps reads', () => {
    const reference = referenceDecode('gpsd-testlogs/nmea-rtk.log').gga;
    expect(fixes.length).toBe(reference.length);
    const quality: Record<number, string> = { 2: 'dgps', 4: 'fixed' };
    expect(fixes.map((f) => f.fix)).toEqual(reference.map((g) => quality[g.quality]));
    expect(fixes.filter((f) => f.fix === 'fixed').length).toBeGreaterThan(10);
  });

  it('agrees with gpsd on position, both heights and RTK status, epoch by epoch', () => {
    let compared = 0;
    for (const fix of fixes) {
      if (!fix.gnss_time) continue;
      const tpv = tpvByTime.get(fix.gnss_time);
      if (!tpv) continue;
      compared++;
      // gpsd prints 9 decimals of degrees and 4 of metres.
      expect(Math.abs(fix.lat - (tpv.lat as number))).toBeLessThan(1e-9);
      expect(Math.abs(fix.lon - (tpv.lon as number))).toBeLessThan(1e-9);
      expect(Math.abs((fix.alt as number) - (tpv.altMSL as number))).toBeLessThan(1e-4);
      expect(Math.abs((fix.alt_ellipsoid as number) - (tpv.altHAE as number))).toBeLessThan(1e-4);
      expect(fix.fix).toBe(gpsdStatus[tpv.status as number]);
    }
    expect(compared).toBeGreaterThan(fixes.length * 0.9);
  });
});

describe('NMEA accuracy from GST', () => {
  it('takes hacc as the root sum square of the GST latitude and longitude sigmas (neo-m9n, pynmeagps oracle)', () => {
    const reference = referenceDecode('gpsd-testlogs/ublox-neo-m9n-nmea.log');
    const gstBySecond = new Map(reference.gst.map((g) => [secondsOfDay(g.time), g]));
    const { fixes } = decodeAll(gnssLog('gpsd-testlogs/ublox-neo-m9n-nmea.log'));
    expect(fixes.length).toBe(reference.gga.length);
    let withAccuracy = 0;
    for (const fix of fixes) {
      if (fix.hacc === null) continue;
      withAccuracy++;
      const time = fix.gnss_time as string;
      const gst = gstBySecond.get(secondsOfDay(time.slice(11, 23)));
      expect(gst, time).toBeDefined();
      const expected = Math.hypot(gst!.stdLat as number, gst!.stdLong as number);
      expect(fix.hacc).toBeCloseTo(expected, 9);
      expect(fix.vacc).toBeCloseTo(gst!.stdAlt as number, 9);
    }
    // Only the first epoch, before the stream has shown a GST, goes out without accuracy.
    expect(withAccuracy).toBe(fixes.length - 1);
  });

  it('combines a GST that arrives before its GGA', () => {
    const gst = sentence('GNGST,101010.00,1.0,0.03,0.02,45.0,0.030,0.040,0.050');
    const gga = sentence('GNGGA,101010.00,4051.10800,N,01416.08600,E,4,24,0.5,22.000,M,48.100,M,1.0,0000');
    const { fixes } = decodeAll(ascii(gst + gga));
    expect(fixes).toHaveLength(1);
    expect(fixes[0]).toMatchObject({ fix: 'fixed', hacc: 0.05, vacc: 0.05, alt: 22, satellites: 24 });
    expect(fixes[0]!.alt_ellipsoid).toBeCloseTo(70.1, 9);
    expect(fixes[0]!.lat).toBeCloseTo(40 + 51.108 / 60, 12);
  });
});

describe('NMEA bad input', () => {
  it('keeps the good sentences of the pynmeagps bad-checksum capture', () => {
    const reference = referenceDecode('pynmeagps-testdata/pygpsdata-nmeabadck2.log');
    const { fixes, decoder } = decodeAll(gnssLog('pynmeagps-testdata/pygpsdata-nmeabadck2.log'));
    expect(decoder.stream.counters.nmea).toBe(reference.counts.nmea);
    expect(fixes).toHaveLength(reference.gga.length);
    expect(fixes[0]!.lat).toBeCloseTo(reference.gga[0]!.lat as number, 9);
  });

  it('rejects a sentence without checksum and still reads the next one', () => {
    const noChecksum = '$GNGGA,101010.00,4051.10800,N,01416.08600,E,4,24,0.5,22.000,M,48.100,M,1.0,0000\r\n';
    const good = sentence('GNGGA,101011.00,4051.10800,N,01416.08600,E,4,24,0.5,22.000,M,48.100,M,1.0,0000');
    const { fixes, decoder } = decodeAll(ascii(noChecksum + good));
    expect(fixes.map((f) => f.fix)).toEqual(['fixed']);
    expect(decoder.stream.counters.skips['nmea-no-checksum']).toBeGreaterThan(0);
  });

  it('reads a sentence split in the middle of its checksum', () => {
    const text = sentence('GNGGA,101010.00,4051.10800,N,01416.08600,E,5,24,0.5,22.000,M,48.100,M,1.0,0000');
    const star = text.indexOf('*');
    const decoder = new NusDecoder();
    expect(decoder.push(ascii(text.slice(0, star + 2)), 1)).toEqual([]);
    const fixes = decoder.push(ascii(text.slice(star + 2)), 2);
    expect(fixes).toHaveLength(1);
    expect(fixes[0]).toMatchObject({ fix: 'float', t: 2 });
  });

  it('refuses a latitude of 91 degrees with a reason', () => {
    const { fixes, rejections } = decodeAll(ascii(sentence('GNGGA,101010.00,9100.00000,N,01416.08600,E,4,24,0.5,22.0,M,48.1,M,1.0,0000')));
    expect(fixes).toEqual([]);
    expect(rejections).toMatchObject([{ reason: 'latitude-out-of-range' }]);
  });

  it('refuses NaN and minutes of 60 as malformed', () => {
    const { fixes, rejections } = decodeAll(ascii(
      sentence('GNGGA,101010.00,nan,N,01416.08600,E,4,24,0.5,22.0,M,48.1,M,1.0,0000') +
      sentence('GNGGA,101011.00,4060.00000,N,01416.08600,E,4,24,0.5,22.0,M,48.1,M,1.0,0000') +
      sentence('GNGGA,101012.00,4051.1,N,01416.086,E,4,24,0.5,NaN,M,48.1,M,1.0,0000'),
    ));
    expect(fixes).toEqual([]);
    expect(rejections.map((r) => r.reason)).toEqual(['malformed', 'malformed', 'non-finite']);
  });

  it('gives no fix for GGA quality 0, and says so', () => {
    const { fixes, rejections } = decodeAll(ascii(sentence('GPGGA,101010.00,,,,,0,00,99.99,,,,,,')));
    expect(fixes).toEqual([]);
    expect(rejections).toMatchObject([{ reason: 'no-fix' }]);
  });
});

describe('NMEA on a 29-minute ZED-F9K RTK drive and its NovAtel SPAN reference', () => {
  it('gives the RTK fixed/float/DGPS epochs pynmeagps reads, despite the corrupted sentences', () => {
    const log = 'google-gps-measurement-tools/NmeaUtils/MTV.Local1.ublox-F9K.20200206-181434.nmea';
    const reference = referenceDecode(log);
    const { fixes, decoder } = decodeAll(gnssLog(log));
    const quality: Record<number, string> = { 1: 'single', 2: 'dgps', 4: 'fixed', 5: 'float' };
    const count = (values: string[]) => values.reduce<Record<string, number>>((acc, v) => ({ ...acc, [v]: (acc[v] ?? 0) + 1 }), {});
    expect(count(fixes.map((f) => f.fix))).toEqual(count(reference.gga.filter((g) => g.quality > 0).map((g) => quality[g.quality] as string)));
    expect(decoder.stream.counters.nmea).toBe(reference.counts.nmea);
    expect(fixes.filter((f) => f.fix === 'fixed').length).toBeGreaterThan(900);
  }, 60_000);

  it('keeps every GGA of the SPAN file whose RMC sentences all fail their checksum', () => {
    const log = 'google-gps-measurement-tools/NmeaUtils/MTV.Local1.SPAN.20200206-181434.gga';
    const reference = referenceDecode(log);
    const { fixes, decoder } = decodeAll(gnssLog(log));
    expect(fixes).toHaveLength(reference.gga.length);
    expect(decoder.stream.counters.skips['nmea-bad-checksum']).toBeGreaterThan(1000);
  }, 60_000);
});
