// The loss-of-control thresholds (GET/PUT /api/alerts): one set for every plant, editable with
// the ranges of the server's OpenAPI AlertsBody; parsed strictly; after a rejection the fields
// show what the server keeps and the message says why.

import type { ApiClient } from '../api';
import type { Run } from '../commands';
import { showError } from '../commands';
import { errorSlot, h, setText } from '../dom';
import { parseNumber } from '../numbers';
import { fieldLabel, outOfRange, rangeLabel, schemaRanges, type GainRange } from './gains';

/** "depth error (m)": the schema's title and unit (AlertsBody, from AlertThresholds), the
 *  gains' mechanism (`fieldLabel`); the key itself until the schema has arrived. */
export function thresholdLabel(key: string, r: GainRange | undefined): string {
  return fieldLabel(key, r);
}

/** `onThresholds`: the server's thresholds each time they are loaded (the alerts quote them). */
export function thresholdsPanel(api: ApiClient, run: Run, onThresholds: (t: Record<string, number>) => void = () => undefined): { el: HTMLElement; load(): Promise<void> } {
  const slot = errorSlot('thresholds');
  const grid = h('div', { class: 'gains-grid', id: 'thresholds-grid' });
  const apply = h('button', { class: 'btn primary small', 'data-testid': 'thresholds-apply' }, 'Apply');
  const el = h(
    'details',
    { class: 'thresholds', id: 'panel-thresholds' },
    h('summary', { 'data-testid': 'thresholds-open' }, 'Loss-of-control thresholds'),
    grid,
    h('div', { class: 'gains-tools' }, apply),
    slot,
  );
  let ranges: Record<string, GainRange> = {};
  let server: Record<string, number> = {};
  const inputs = new Map<string, HTMLInputElement>();
  const rangeEls = new Map<string, HTMLElement>();
  const labelEls = new Map<string, HTMLElement>();
  /** typed since the last Apply: a reload of the server's values never wipes it */
  const edited = new Map<string, string>();
  const render = () => {
    grid.textContent = '';
    inputs.clear();
    rangeEls.clear();
    labelEls.clear();
    for (const [k, v] of Object.entries(server)) {
      const inp = h('input', { type: 'text', inputmode: 'decimal', autocomplete: 'off', 'data-testid': `threshold-${k}`, 'aria-label': k, value: edited.get(k) ?? String(v) });
      inp.addEventListener('input', () => edited.set(k, inp.value));
      inputs.set(k, inp);
      const range = h('span', { class: 'range gain-range' }, rangeLabel(ranges[k]));
      rangeEls.set(k, range);
      const label = h('label', { class: 'gain-name threshold-name', 'data-key': k, title: `${k}: ${ranges[k]?.description ?? ''}` }, thresholdLabel(k, ranges[k]));
      labelEls.set(k, label);
      grid.append(label, inp, range);
    }
  };
  /** ranges only: arriving late, they never wipe a value being typed */
  const showRanges = () => {
    for (const [k, range] of rangeEls) setText(range, rangeLabel(ranges[k]));
    for (const [k, label] of labelEls) {
      setText(label, thresholdLabel(k, ranges[k]));
      label.title = `${k}: ${ranges[k]?.description ?? ''}`;
    }
  };
  const load = async () => {
    try {
      const r = (await api.call('get', '/api/alerts')) as { thresholds: Record<string, number> };
      server = { ...r.thresholds };
      onThresholds(server);
      render();
    } catch (e) {
      showError(slot, `thresholds unavailable: ${(e as Error).message}`);
    }
  };
  apply.addEventListener('click', async () => {
    const body: Record<string, number> = {};
    edited.clear(); // sent (or refused below, still shown): the server's answer decides
    for (const [k, inp] of inputs) {
      const p = parseNumber(inp.value, k);
      if (!p.ok) return showError(slot, p.message);
      const why = outOfRange(p.value, ranges[k]);
      if (why) return showError(slot, `${k} ${why}`);
      if (p.value !== server[k]) body[k] = p.value;
    }
    if (!Object.keys(body).length) return showError(slot, 'nothing changed');
    await run(slot, 'alert thresholds', () => api.call('put', '/api/alerts', body), apply);
    await load();
  });
  el.addEventListener('toggle', () => {
    if ((el as HTMLDetailsElement).open) void load();
  });
  void load(); // at once as well: the loss-of-control alerts quote the limits (onThresholds)
  void fetch('/api/openapi.json')
    .then((r) => (r.ok ? r.json() : null))
    .then((doc) => {
      ranges = schemaRanges(doc, 'AlertsBody');
      showRanges();
    })
    .catch(() => undefined);
  return { el, load };
}
