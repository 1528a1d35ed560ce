// The telemetry subscribers (GET /api/clients): rate, encoding, frames sent, dropped, queued.

import type { ApiClient } from '../api';
import { h, setText } from '../dom';

interface ClientRow {
  rate_hz: number;
  encoding: string;
  sent: number;
  dropped: number;
  queued: number;
}

export interface ClientsPanel {
  el: HTMLElement;
  poll(): Promise<void>;
}

export function clientsPanel(api: ApiClient): ClientsPanel {
  const body = h('tbody', { id: 'clients-rows', 'data-testid': 'clients-rows' });
  const count = h('span', { class: 'muted', 'data-testid': 'clients-count' }, '—');
  const el = h(
    'section',
    { class: 'panel', id: 'panel-clients' },
    h('header', {}, h('h3', {}, 'Telemetry clients'), count),
    h('table', { class: 'clients' }, h('thead', {}, h('tr', {}, ...['#', 'rate Hz', 'encoding', 'sent', 'dropped', 'queued'].map((t) => h('th', {}, t)))), body),
  );
  return {
    el,
    async poll() {
      try {
        const r = (await api.call('get', '/api/clients')) as { clients: ClientRow[] };
        setText(count, `${r.clients.length} connected`);
        body.textContent = '';
        r.clients.forEach((c, i) =>
          body.append(h('tr', {}, ...[String(i + 1), c.rate_hz.toFixed(0), c.encoding, String(c.sent), String(c.dropped), String(c.queued)].map((t) => h('td', {}, t)))),
        );
      } catch {
        setText(count, 'unavailable');
      }
    },
  };
}
