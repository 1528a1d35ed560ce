// The page's credentials: the token (from `?token=...` in the URL, then kept in sessionStorage
// and removed from the address bar; or asked for) and the lease this page holds, if any
// (docs/api.md "Command authority"). The API client and the telemetry connection read both.

const KEY = 'uvms.token';

export interface Credentials {
  token: string;
  lease: string | null;
}

type StorageLike = Pick<Storage, 'getItem' | 'setItem'>;

/** The token from the URL (then stored and stripped from the address bar) or from storage. */
export function readToken(loc: { search: string; href: string }, storage: StorageLike, replace?: (url: string) => void): string {
  const q = new URLSearchParams(loc.search);
  const fromUrl = q.get('token');
  if (fromUrl) {
    storage.setItem(KEY, fromUrl);
    if (replace) {
      const url = new URL(loc.href);
      url.searchParams.delete('token');
      replace(url.pathname + url.search + url.hash);
    }
    return fromUrl;
  }
  return storage.getItem(KEY) ?? '';
}

export function storeToken(storage: StorageLike, token: string): void {
  storage.setItem(KEY, token);
}

/** Headers for a REST request: the bearer token and, for commands, the lease. */
export function authHeaders(c: Credentials): Record<string, string> {
  const h: Record<string, string> = {};
  if (c.token) h.Authorization = `Bearer ${c.token}`;
  if (c.lease) h['X-Lease'] = c.lease;
  return h;
}
