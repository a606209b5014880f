/**
 * A real Campata platform for the browser tests and the replay command: `campata demo` into a
 * fresh data directory (the Volto Santo viaduct), an inspector and a manager with a token each,
 * then `campata serve` on a loopback port serving the built client (`frontend/dist`). `restart()`
 * serves the same data again with other settings (`CAMPATA_*` variables); `stop()` also removes the
 * data directory.
 */

import { execFile, spawn, type ChildProcess } from 'node:child_process';
import { mkdtemp, rm } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { promisify } from 'node:util';
import { fileURLToPath } from 'node:url';

const run = promisify(execFile);
const REPO = resolve(fileURLToPath(new URL('../../..', import.meta.url)));
const CAMPATA = process.env.CAMPATA_BIN ?? join(REPO, '.venv', 'bin', 'campata');
const CLIENT_DIR = process.env.CAMPATA_CLIENT_DIR ?? join(REPO, 'frontend', 'dist');

export interface RunningPlatform {
  url: string;
  /** An inspector's token (uploads models and photos). */
  token: string;
  /** A manager's token (also creates and deletes scenes). */
  managerToken: string;
  dataDir: string;
  /** Runs a `campata` command against this platform's data directory (the server must allow it). */
  campata(args: string[]): Promise<string>;
  /** Adds a person with this role and gives back a token of theirs. */
  addUser(name: string, role: 'viewer' | 'inspector' | 'manager' | 'admin'): Promise<string>;
  /** Gives a person a password to sign in on the pages (`campata users passwd NAME --password-stdin`). */
  setPassword(name: string, password: string): Promise<void>;
  /** Stops the server and serves the same data directory again, with these settings added. */
  restart(settings?: Record<string, string>): Promise<void>;
  stop(): Promise<void>;
}

export async function startPlatform(port = Number(process.env.CAMPATA_E2E_PLATFORM_PORT ?? 8790)): Promise<RunningPlatform> {
  const dataDir = await mkdtemp(join(tmpdir(), 'campata-e2e-'));
  const env = { ...process.env, CAMPATA_DATA_DIR: dataDir, CAMPATA_CLIENT_DIR: CLIENT_DIR };
  const campata = async (args: string[]) => (await run(CAMPATA, args, { env, maxBuffer: 16 << 20 })).stdout;
  await campata(['demo']);
  await campata(['users', 'add', 'inspector', '--role', 'inspector']);
  await campata(['users', 'add', 'manager', '--role', 'manager']);
  const tokenOf = async (user: string) => {
    const issued = (await campata(['tokens', 'create', user])).trim().split('\n');
    return issued[issued.length - 1]!.trim();
  };
  const token = await tokenOf('inspector');
  const managerToken = await tokenOf('manager');
  const url = `http://127.0.0.1:${port}`;
  let server = await serve(url, port, env);
  const halt = async () => {
    server.kill('SIGTERM');
    await new Promise((r) => (server.exitCode !== null ? r(null) : server.once('exit', r)));
  };
  return {
    url, token, managerToken, dataDir, campata,
    async addUser(name, role) {
      await campata(['users', 'add', name, '--role', role]);
      return tokenOf(name);
    },
    async setPassword(name, password) {
      const child = spawn(CAMPATA, ['users', 'passwd', name, '--password-stdin'], { env, stdio: ['pipe', 'ignore', 'pipe'] });
      let errors = '';
      child.stderr?.on('data', (d) => { errors += String(d); });
      child.stdin?.end(`${password}\n`);
      const code = await new Promise((r) => child.once('exit', r));
      if (code !== 0) throw new Error(`campata users passwd ${name} failed (${code}): ${errors}`);
    },
    async restart(settings = {}) {
      await halt();
      server = await serve(url, port, { ...env, ...settings });
    },
    async stop() {
      await halt();
      await rm(dataDir, { recursive: true, force: true });
    },
  };
}

/** `campata serve` on the port, once its health route answers. */
async function serve(url: string, port: number, env: NodeJS.ProcessEnv): Promise<ChildProcess> {
  const server = spawn(CAMPATA, ['serve', '--host', '127.0.0.1', '--port', String(port)], { env, stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  server.stdout?.on('data', (d) => { log += String(d); });
  server.stderr?.on('data', (d) => { log += String(d); });
  const deadline = Date.now() + 60_000;
  for (;;) {
    if (server.exitCode !== null) throw new Error(`campata serve exited (${server.exitCode}):\n${log}`);
    try {
      if ((await fetch(`${url}/api/health`)).ok) return server;
    } catch {
      // not listening yet
    }
    if (Date.now() > deadline) throw new Error(`campata serve did not answer within 60 s:\n${log}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}
