import { describe, expect, it } from 'vitest';
import { say } from './text.ts';

describe('capture times', () => {
  it('shows a zoned time in UTC, whatever zone it was written in', () => {
    expect(say.dateTime('2026-05-16T10:30:00.000Z')).toBe('16 May 2026, 10:30 UTC');
    expect(say.dateTime('2026-05-16T12:30:00+02:00')).toBe('16 May 2026, 10:30 UTC');
  });

  it("shows a zone-less camera time as the camera's clock read it and says the zone is unknown", () => {
    // Read as the viewer's own zone it would move by that zone's offset.
    expect(say.dateTime('2026-05-16T10:30:00')).toBe('16 May 2026, 10:30 local time, zone unknown');
    expect(say.dateTime(null)).toBe('–');
  });
});

describe('session lengths', () => {
  it('rounds to whole seconds and changes unit at the minute and the hour', () => {
    expect(say.sessionBy('ana', 59.4)).toBe('ana · 59 s');
    expect(say.sessionBy('ana', 59.6)).toBe('ana · 1 min 00 s');
    expect(say.sessionBy('ana', 725)).toBe('ana · 12 min 05 s');
    expect(say.sessionBy('ana', 3599.6)).toBe('ana · 1 h 00 min');
    expect(say.sessionBy('ana', 3600 + 125)).toBe('ana · 1 h 02 min');
  });

  it('names the receiver by what the page recorded of it', () => {
    expect(say.sessionReceiver({ transport: 'nus', name: 'Reach RX', state: 'connected' })).toBe('Receiver: Reach RX · NUS');
    expect(say.sessionReceiver({ transport: null, state: 'idle' })).toBe('Receiver: none connected');
    expect(say.sessionReceiver(null)).toBe('Receiver: none connected');
  });
});
