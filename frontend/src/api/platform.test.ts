import { afterEach, describe, expect, it, vi } from 'vitest';
import { PlatformClient, csrfToken } from './platform.ts';

/** A Storage of the shape the page's localStorage has. */
function memoryStorage(): Storage {
  const items = new Map<string, string>();
  return {
    get length() { return items.size; },
    clear: () => items.clear(),
    getItem: (key) => items.get(key) ?? null,
    key: (i) => [...items.keys()][i] ?? null,
    removeItem: (key) => void items.delete(key),
    setItem: (key, value) => void items.set(key, value),
  };
}

describe('the credentials the pages send', () => {
  afterEach(() => vi.unstubAllGlobals());

  it('reads the session CSRF token from its cookie among others, decoded', () => {
    expect(csrfToken('theme=dark; campata_csrf=abc%2Fdef-_0; other=1')).toBe('abc/def-_0');
    expect(csrfToken('campata_csrf_old=x; campata_csrfx=y')).toBeNull();
    expect(csrfToken('')).toBeNull();
    expect(csrfToken(null)).toBeNull();
  });

  it('sends a kept API token before anything else, else the CSRF token of the session cookie', () => {
    vi.stubGlobal('document', { cookie: 'campata_csrf=the-session-csrf' });
    const storage = memoryStorage();
    const client = new PlatformClient('', storage);
    expect(client.signedIn).toBe(true);
    expect(client.headers()).toEqual({ 'X-CSRF-Token': 'the-session-csrf' });
    client.setToken(' cmp_token ');
    expect(storage.getItem('campata.token')).toBe('cmp_token');
    expect(client.headers()).toEqual({ Authorization: 'Bearer cmp_token' });
    expect(client.hasToken).toBe(true);
    vi.stubGlobal('document', { cookie: '' });
    client.setToken(null);
    expect(client.signedIn).toBe(false);
    expect(client.headers()).toEqual({});
  });

  it('signs in with a name and password, forgetting a kept token, and tells the platform message on refusal', async () => {
    const calls: { url: string; init: RequestInit }[] = [];
    vi.stubGlobal('fetch', async (url: string, init: RequestInit) => {
      calls.push({ url, init });
      const ok = JSON.parse(String(init.body)).password === 'right passphrase';
      return new Response(JSON.stringify(ok ? { user: { name: 'mara', role: 'manager' } } : { detail: 'wrong user name or password' }),
        { status: ok ? 200 : 401 });
    });
    vi.stubGlobal('document', { cookie: '' });
    const storage = memoryStorage();
    storage.setItem('campata.token', 'cmp_old');
    const client = new PlatformClient('', storage);
    await expect(client.signIn('mara', 'wrong')).rejects.toThrow('wrong user name or password');
    expect(storage.getItem('campata.token')).toBeNull();
    expect((await client.signIn('mara', 'right passphrase')).name).toBe('mara');
    expect(calls.map((c) => [c.url, c.init.method])).toEqual([['/api/auth/session', 'POST'], ['/api/auth/session', 'POST']]);
    expect(calls[1]!.init.headers).not.toHaveProperty('Authorization');
  });
});
