/**
 * Writing session logs (JSON Lines, version 1). One record per line, keys in a stable order, no
 * trailing spaces; the writer refuses records that would not read back (see read.ts), so a log that
 * was written can always be replayed.
 */
import { validateRecord } from './read.ts';
import type { MetaRecord, SessionRecord } from './types.ts';
import { SESSION_FORMAT, SESSION_VERSION } from './types.ts';

/** A record handed to the writer does not satisfy the session log schema. */
export class SessionWriteError extends Error {
  constructor(message: string) {
    super(message);
    this.name = 'SessionWriteError';
  }
}

/** Serialise one record as a JSON line (with the trailing newline). Throws SessionWriteError when invalid. */
export function formatRecord(record: SessionRecord): string {
  const reason = validateRecord(record);
  if (reason !== null) throw new SessionWriteError(`invalid ${String((record as { type?: unknown }).type)} record: ${reason}`);
  return JSON.stringify(record) + '\n';
}

/** A meta record for a new log. */
export function newMeta(source: MetaRecord['source'], extra: Omit<Partial<MetaRecord>, 'type' | 'format' | 'version' | 'source'> = {}): MetaRecord {
  return { type: 'meta', format: SESSION_FORMAT, version: SESSION_VERSION, source, ...extra };
}

/**
 * Accumulates a session log in memory: the meta line first, then records in non-decreasing t.
 * `toString()` gives the JSON Lines text.
 */
export class SessionWriter {
  private readonly lines: string[] = [];
  private lastT = -Infinity;

  constructor(meta: MetaRecord) {
    this.lines.push(formatRecord(meta));
  }

  /** Append a record; refuses one that goes back in time. */
  append(record: Exclude<SessionRecord, MetaRecord>): void {
    if (record.t < this.lastT) throw new SessionWriteError(`record at t=${record.t} s is earlier than the previous one (${this.lastT} s)`);
    this.lines.push(formatRecord(record));
    this.lastT = record.t;
  }

  get length(): number {
    return this.lines.length;
  }

  toString(): string {
    return this.lines.join('');
  }
}
