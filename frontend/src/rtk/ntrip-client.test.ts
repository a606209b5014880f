import { spawn, type ChildProcessWithoutNullStreams } from 'node:child_process';
import { createInterface } from 'node:readline';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { WebSocket as NodeWebSocket } from 'ws';
import type { FixRecord } from '../session/types.ts';
import { parseNmeaSentence } from './nmea.ts';
import { ggaFromFix, NtripRelayClient, type RelayStatus } from './ntrip-client.ts';
import { pythonExecutable } from './test-support.ts';

describe('ggaFromFix', () => {
  it('writes a checksummed GGA that reads back to the fix', () => {
    const fix: FixRecord = {
      type: 'fix', t: 0, lat: -45.877525179, lon: 170.50013276, alt: 27.548, alt_ellipsoid: 29.338, hacc: 0.02,
      fix: 'fixed', satellites: 16, gnss_time: '2019-04-22T21:19:21.000Z',
    };
    const sentence = ggaFromFix(fix);
    expect(sentence.startsWith('$GPGGA,211921.00,4552.65151,S,17030.00797,E,4,16,')).toBe(true);
    const parsed = parseNmeaSentence(sentence);
    if ('error' in parsed || parsed.type !== 'GGA') throw new Error(`not a GGA: ${JSON.stringify(parsed)}`);
    expect(parsed.lat).toBeCloseTo(fix.lat, 6); // 1e-5 minute resolution: 2e-7 degree
    expect(parsed.lon).toBeCloseTo(fix.lon, 6);
    expect(parsed.quality).toBe(4);
    expect(parsed.alt_msl_m).toBeCloseTo(27.548, 6);
    expect(parsed.geoid_separation_m).toBeCloseTo(1.79, 6);
  });
});

interface Relay { relay: string; token: string; caster: string; mountpoint: string; username: string; password: string; frames: string[] }

describe('NtripRelayClient against the platform relay and a local caster', () => {
  let server: ChildProcessWithoutNullStreams;
  let relay: Relay;

  beforeAll(async () => {
    server = spawn(pythonExecutable(), ['-m', 'campata.ntrip.testing'], { stdio: ['pipe', 'pipe', 'pipe'] });
    relay = JSON.parse(await new Promise<string>((resolve, reject) => {
      createInterface({ input: server.stdout }).once('line', resolve);
      server.once('exit', (code) => reject(new Error(`relay helper exited with ${code}`)));
    })) as Relay;
  }, 60_000);

  afterAll(() => {
    server.stdin.end();
    server.kill();
  });

  const client = (overrides: Partial<ConstructorParameters<typeof NtripRelayClient>[0]>, frames: Uint8Array[], statuses: RelayStatus[]) =>
    new NtripRelayClient({
      url: relay.relay, token: relay.token, caster: relay.caster, mountpoint: relay.mountpoint,
      username: relay.username, password: relay.password, version: 2,
      WebSocketImpl: NodeWebSocket as unknown as typeof WebSocket,
      onRtcm: (frame) => frames.push(frame), onStatus: (s) => statuses.push(s),
      reconnect: { initialDelay_ms: 100, maxDelay_ms: 400 },
      ...overrides,
    });

  it('hands every RTCM frame of the caster to onRtcm, in order', async () => {
    const frames: Uint8Array[] = [];
    const statuses: RelayStatus[] = [];
    const c = client({}, frames, statuses);
    c.start();
    await expect.poll(() => frames.length, { timeout: 20_000 }).toBe(relay.frames.length);
    c.stop();
    expect(frames.map((f) => Buffer.from(f).toString('hex'))).toEqual(relay.frames);
    expect(statuses.map((s) => s.state)).toContain('streaming');
  });

  it('reopens the stream with backoff when the caster drops it', async () => {
    const frames: Uint8Array[] = [];
    const statuses: RelayStatus[] = [];
    const c = client({ mountpoint: 'DROPS' }, frames, statuses);
    c.start();
    await expect.poll(() => frames.length, { timeout: 20_000 }).toBeGreaterThanOrEqual(50);
    c.stop();
    expect(statuses.filter((s) => s.state === 'streaming').length).toBeGreaterThanOrEqual(2);
    const reconnecting = statuses.filter((s) => s.state === 'reconnecting');
    expect(reconnecting[0]).toMatchObject({ lastCode: 'caster-disconnected', attempt: 1 });
    // Each streaming session delivered the 25 complete frames before the drop, then began again.
    expect(Buffer.from(frames[25]!).toString('hex')).toBe(relay.frames[0]);
  });

  it('does not retry a refused mountpoint, and says why', async () => {
    const statuses: RelayStatus[] = [];
    const c = client({ mountpoint: 'NOPE' }, [], statuses);
    c.start();
    await expect.poll(() => statuses.at(-1)?.state, { timeout: 20_000 }).toBe('failed');
    expect(statuses.at(-1)).toMatchObject({ lastCode: 'mountpoint-unknown' });
    expect(statuses.at(-1)!.text).toContain('No corrections');
  });
});
