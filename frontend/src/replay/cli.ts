/**
 * `campata-replay SESSION.jsonl [--estimator paper|campata] [--out FILE]`: replays a session log
 * through a registration estimator and writes one JSON line per XR record (to FILE or stdout).
 * Exit codes: 0 done, 1 the log cannot be read (message names the line), 2 bad arguments.
 */
import { readFileSync, writeFileSync } from 'node:fs';
import { parseSession, SessionParseError } from '../session/read.ts';
import { ESTIMATORS, type EstimatorName } from '../registration/index.ts';
import { replaySession, type ReplayLine } from './replay.ts';

const USAGE = 'usage: campata-replay SESSION.jsonl [--estimator paper|campata] [--out FILE]';

export interface CliIo {
  stdout: (s: string) => void;
  stderr: (s: string) => void;
}

export function main(argv: readonly string[], io: CliIo = { stdout: (s) => process.stdout.write(s), stderr: (s) => process.stderr.write(s) }): number {
  let input: string | null = null;
  let estimator: EstimatorName = 'campata';
  let out: string | null = null;
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i]!;
    if (a === '--help' || a === '-h') {
      io.stdout(USAGE + '\n');
      return 0;
    } else if (a === '--estimator' || a.startsWith('--estimator=')) {
      const v = a.includes('=') ? a.slice(a.indexOf('=') + 1) : argv[++i];
      if (!v || !ESTIMATORS.includes(v as EstimatorName)) {
        io.stderr(`campata-replay: --estimator must be one of ${ESTIMATORS.join(', ')}\n${USAGE}\n`);
        return 2;
      }
      estimator = v as EstimatorName;
    } else if (a === '--out' || a.startsWith('--out=')) {
      const v = a.includes('=') ? a.slice(a.indexOf('=') + 1) : argv[++i];
      if (!v) {
        io.stderr(`campata-replay: --out needs a file name\n${USAGE}\n`);
        return 2;
      }
      out = v;
    } else if (a.startsWith('-')) {
      io.stderr(`campata-replay: unknown option ${a}\n${USAGE}\n`);
      return 2;
    } else if (input === null) {
      input = a;
    } else {
      io.stderr(`campata-replay: one session log at a time\n${USAGE}\n`);
      return 2;
    }
  }
  if (input === null) {
    io.stderr(USAGE + '\n');
    return 2;
  }
  let text: string;
  try {
    text = readFileSync(input, 'utf8');
  } catch (err) {
    io.stderr(`campata-replay: cannot read ${input}: ${(err as NodeJS.ErrnoException).code ?? String(err)}\n`);
    return 1;
  }
  let parsed;
  try {
    parsed = parseSession(text);
  } catch (err) {
    if (err instanceof SessionParseError) {
      io.stderr(`campata-replay: ${input}: ${err.message}\n`);
      return 1;
    }
    throw err;
  }
  if (parsed.invalid.length) {
    const first = parsed.invalid.slice(0, 5).map((p) => `line ${p.line}: ${p.reason}`).join('; ');
    io.stderr(`campata-replay: skipped ${parsed.invalid.length} schema-invalid record(s) (${first}${parsed.invalid.length > 5 ? '; ...' : ''})\n`);
  }
  const chunks: string[] = [];
  const stats = replaySession(parsed.records, estimator, (l: ReplayLine) => chunks.push(JSON.stringify(l)));
  if (stats.source === 'none') io.stderr('campata-replay: the log has neither ble nor fix records: no registration possible\n');
  const body = chunks.length ? chunks.join('\n') + '\n' : '';
  if (out) writeFileSync(out, body);
  else io.stdout(body);
  const rej = Object.entries(stats.fixRejections).map(([k, v]) => `${k} ${v}`).join(', ');
  io.stderr(
    `campata-replay: ${estimator}: ${stats.xr} XR frames, ${stats.fixesFed} fixes from ${stats.source} records` +
      (rej ? ` (not used: ${rej})` : '') + (stats.resets ? `, ${stats.resets} resets` : '') + '\n',
  );
  return 0;
}
