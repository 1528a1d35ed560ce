import { describe, expect, test } from 'vitest';
import { ApiClient } from '../src/api';
import { authHeaders, readToken } from '../src/auth';

function memory(): Storage {
  const m = new Map<string, string>();
  return { getItem: (k: string) => m.get(k) ?? null, setItem: (k: string, v: string) => void m.set(k, v) } as Storage;
}

describe('the page token', () => {
  test('comes from ?token=, is kept in session storage and leaves the address bar', () => {
    const s = memory();
    let replaced = '';
    const t = readToken({ search: '?token=abc123&encoding=binary', href: 'http://h/?token=abc123&encoding=binary' }, s, (u) => (replaced = u));
    expect(t).toBe('abc123');
    expect(replaced).toBe('/?encoding=binary');
    expect(readToken({ search: '', href: 'http://h/' }, s)).toBe('abc123');
    expect(readToken({ search: '', href: 'http://h/' }, memory())).toBe('');
  });

  test('goes with every request, the lease with commands', async () => {
    const seen: Record<string, string>[] = [];
    const creds = { token: 'tok', lease: null as string | null };
    const api = new ApiClient('', async (_u, init) => {
      seen.push(init?.headers as Record<string, string>);
      return new Response('{"ok": true}', { status: 200 });
    }, () => authHeaders(creds));
    await api.request('GET', '/api/state');
    creds.lease = 'L1';
    await api.request('PUT', '/api/setpoints', { depth: 1 });
    expect(seen[0].Authorization).toBe('Bearer tok');
    expect(seen[0]['X-Lease']).toBeUndefined();
    expect(seen[1]['X-Lease']).toBe('L1');
  });
});
