// The event log (GET /api/events): applied and rejected commands, newest first, filterable by
// text and by outcome. Polled incrementally with `since`; the page keeps the last MAX_EVENTS.

import type { ApiClient } from '../api';
import { h, setText } from '../dom';
import { KeyedList } from '../keyed';

export const MAX_EVENTS = 500;

export interface LoggedEvent {
  seq: number;
  command: string;
  ok: boolean;
  sim_time: number;
  params?: unknown;
  message?: string | null;
  error?: string | null;
}

export type Outcome = 'all' | 'ok' | 'rejected';

/** The events a filter keeps: `text` matches the command, its parameters or its message. */
export function filterEvents(events: readonly LoggedEvent[], text: string, outcome: Outcome): LoggedEvent[] {
  const q = text.trim().toLowerCase();
  return events.filter((e) => {
    if (outcome === 'ok' && !e.ok) return false;
    if (outcome === 'rejected' && e.ok) return false;
    if (!q) return true;
    return `${e.command} ${e.params === undefined ? '' : JSON.stringify(e.params)} ${e.message ?? ''} ${e.error ?? ''}`.toLowerCase().includes(q);
  });
}

export interface EventLogPanel {
  el: HTMLElement;
  poll(): Promise<void>;
  /** a restarted server counts from 0 again: start over */
  reset(): void;
}

export function eventLogPanel(api: ApiClient): EventLogPanel {
  let events: LoggedEvent[] = [];
  let since = 0;
  const text = h('input', { type: 'search', placeholder: 'filter: command, value, message', 'data-testid': 'events-filter', 'aria-label': 'filter events' });
  const outcome = h('select', { 'data-testid': 'events-outcome', 'aria-label': 'outcome' });
  for (const [v, l] of [['all', 'all'], ['ok', 'applied'], ['rejected', 'rejected']]) outcome.append(h('option', { value: v }, l));
  const count = h('span', { class: 'muted', 'data-testid': 'events-count' });
  const list = h('ol', { class: 'event-list', id: 'event-list', 'data-testid': 'event-list' });
  const el = h(
    'section',
    { class: 'panel', id: 'panel-events' },
    h('header', {}, h('h3', {}, 'Event log'), count),
    h('div', { class: 'event-tools' }, text, outcome),
    list,
  );
  const rows = new KeyedList<LoggedEvent>(list, {
    key: (e) => String(e.seq),
    render: (e) => {
      const params = e.params === undefined || e.params === null ? '' : JSON.stringify(e.params);
      return h(
        'li',
        { class: e.ok ? 'ev-ok' : 'ev-bad', 'data-seq': e.seq },
        h('span', { class: 'ev-t' }, `${e.sim_time.toFixed(2)} s`),
        h('span', { class: 'ev-cmd' }, e.command),
        h('span', { class: 'ev-params' }, params.length > 120 ? params.slice(0, 117) + '…' : params),
        e.ok ? '' : h('span', { class: 'ev-msg' }, e.message ?? e.error ?? 'rejected'),
      );
    },
  });
  const render = () => {
    const shown = filterEvents(events, text.value, outcome.value as Outcome);
    setText(count, `${shown.length} of ${events.length}`);
    rows.update(shown.slice(-200).reverse()); // in place: old entries keep their nodes
  };
  text.addEventListener('input', render);
  outcome.addEventListener('change', render);
  return {
    el,
    async poll() {
      try {
        const r = (await api.call('get', `/api/events?since=${since}` as '/api/events')) as { last_seq: number; events: LoggedEvent[] };
        if (r.last_seq < since) since = 0; // the server restarted
        const fresh = r.events.filter((e) => e.seq > since);
        if (!fresh.length && events.length) return;
        events = [...events, ...fresh].slice(-MAX_EVENTS);
        since = Math.max(since, r.last_seq);
        render();
      } catch {
        /* the link state says why; the next poll tries again */
      }
    },
    reset() {
      events = [];
      since = 0;
      render();
    },
  };
}
