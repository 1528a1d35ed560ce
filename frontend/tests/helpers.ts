// Shared by the panel tests: a page store with the server's capabilities, an ApiClient over a
// recorded fake fetch, and a panel context.
import { vi } from 'vitest';
import { AlertManager } from '../src/alerts';
import { ApiClient } from '../src/api';
import { parseCapabilities } from '../src/capabilities';
import { commander } from '../src/commands';
import type { PanelContext } from '../src/panels/context';
import { createPageStore, type PageStore } from '../src/state';
import fixture from './capabilities.fixture.json';

export const caps = () => parseCapabilities(structuredClone(fixture));

export interface Call {
  method: string;
  path: string;
  body: unknown;
}
type Reply = { status?: number; body: unknown };

/** An ApiClient whose requests are recorded; `routes['PUT /api/setpoints']` answers one (default: an ack). */
export function fakeApi(routes: Record<string, Reply | ((body: unknown) => Reply)> = {}) {
  const calls: Call[] = [];
  const fetchFn = vi.fn(async (url: string, init?: RequestInit) => {
    const method = init?.method ?? 'GET';
    const body = init?.body ? JSON.parse(String(init.body)) : undefined;
    calls.push({ method, path: url, body });
    const r = routes[`${method} ${url}`];
    const reply = typeof r === 'function' ? r(body) : (r ?? { body: { ok: true, seq: calls.length, command: url, applied_at_sim_time: 1, result: {} } });
    return new Response(JSON.stringify(reply.body), { status: reply.status ?? 200, headers: { 'Content-Type': 'application/json' } });
  });
  return { api: new ApiClient('', fetchFn), calls };
}

export function context(store: PageStore = createPageStore(), routes = {}) {
  const { api, calls } = fakeApi(routes);
  const alerts = new AlertManager();
  const refresh = vi.fn();
  const markers: { t: number; text: string }[] = [];
  const ctx: PanelContext = { store, api, alerts, run: commander(alerts, refresh), marker: (t, text) => markers.push({ t, text }) };
  return { ctx, store, calls, alerts, refresh, markers };
}

/** Let the awaited fetches and their continuations run. */
export async function settle(): Promise<void> {
  for (let i = 0; i < 10; i++) await new Promise((r) => setTimeout(r, 0));
}

export async function confirm(): Promise<void> {
  await settle();
  const ok = document.querySelector<HTMLButtonElement>('[data-testid="confirm-ok"]');
  if (!ok) throw new Error('no confirmation dialog');
  ok.click();
  await settle();
}

export function frameValues(channels: string[], values: Record<string, number>): Float64Array {
  return Float64Array.from(channels.map((c) => values[c] ?? NaN));
}
