// Controller gains per channel (GET /api/controllers; PUT /api/controllers/{channel}/gains):
// view and edit, each field with its allowed range from the server's own OpenAPI document
// (GainsBody), typed values parsed strictly (numbers.ts), a rejection showing the server's
// message and the field back at the server's value. "Revert" sends back the gains the page
// first saw for the loaded scenario (captured after each load or reset and on the first load).

import type { Channel } from '../api';
import { showError } from '../commands';
import { errorSlot, h, setText } from '../dom';
import { parseNumber } from '../numbers';
import { displayUnit } from '../signals';
import type { PanelContext } from './context';

export interface GainRange {
  min?: number;
  exclusiveMin?: number;
  max?: number;
  exclusiveMax?: number;
  description?: string;
  /** the schema's title (sim's Field title, e.g. "depth error"; pydantic's default otherwise) */
  title?: string;
  /** the schema's unit (sim.schema.unit): one, or one per hover channel where they differ */
  unit?: string | Record<string, string>;
}

/** A field's display unit ('' for none or dimensionless), for `channel` when it has one each. */
export function unitOf(r: GainRange | undefined, channel?: string): string {
  const u = typeof r?.unit === 'string' ? r.unit : channel !== undefined ? r?.unit?.[channel] : undefined;
  return u === undefined ? '' : displayUnit(u);
}

/** "surface slope k₁ (1/s)": the schema's title and unit; the API key until the schema has
 *  arrived. The one label of the gains and the thresholds fields. */
export function fieldLabel(key: string, r: GainRange | undefined, channel?: string): string {
  const unit = unitOf(r, channel);
  return `${r?.title ?? key}${unit ? ` (${unit})` : ''}`;
}

/** Ranges of every gain from the OpenAPI document's GainsBody (anyOf [number, null]). */
export function gainRanges(openapi: unknown): Record<string, GainRange> {
  return schemaRanges(openapi, 'GainsBody');
}

/** Ranges of every numeric property of one request-body schema of the OpenAPI document. */
export function schemaRanges(openapi: unknown, schema: string): Record<string, GainRange> {
  const schemas = (openapi as { components?: { schemas?: Record<string, { properties?: Record<string, unknown> }> } })?.components?.schemas;
  const props = schemas?.[schema]?.properties ?? {};
  const out: Record<string, GainRange> = {};
  for (const [k, raw] of Object.entries(props)) {
    const p = raw as { anyOf?: Record<string, unknown>[]; description?: string; title?: string; unit?: GainRange['unit'] } & Record<string, unknown>;
    const num = (p.anyOf ?? [p]).find((x) => x.type === 'number' || x.type === 'integer') ?? {};
    const n = (v: unknown) => (typeof v === 'number' ? v : undefined);
    out[k] = { min: n(num.minimum), exclusiveMin: n(num.exclusiveMinimum), max: n(num.maximum), exclusiveMax: n(num.exclusiveMaximum), description: p.description, title: p.title, unit: p.unit };
  }
  return out;
}

export function rangeLabel(r: GainRange | undefined): string {
  if (!r) return '';
  const lo = r.min !== undefined ? `≥ ${r.min}` : r.exclusiveMin !== undefined ? `> ${r.exclusiveMin}` : '';
  const hi = r.max !== undefined ? `≤ ${r.max}` : r.exclusiveMax !== undefined ? `< ${r.exclusiveMax}` : '';
  return [lo, hi].filter(Boolean).join(', ');
}

/** Why `v` is outside the range, or '' (the server checks again; this only saves a round trip). */
export function outOfRange(v: number, r: GainRange | undefined): string {
  if (!r) return '';
  if (r.min !== undefined && v < r.min) return `must be ≥ ${r.min}`;
  if (r.exclusiveMin !== undefined && v <= r.exclusiveMin) return `must be > ${r.exclusiveMin}`;
  if (r.max !== undefined && v > r.max) return `must be ≤ ${r.max}`;
  if (r.exclusiveMax !== undefined && v >= r.exclusiveMax) return `must be < ${r.exclusiveMax}`;
  return '';
}

type Gains = Record<string, number | null>;

/** A gains file written by `uvms tune` (gains/<controller>-knee.json and one per front point):
 *  its channel and the gains to send, or why it cannot be applied here. */
export function parseGainsFile(
  text: string,
  channels: string[],
): { ok: true; channel: string; controller: string; gains: Record<string, number> } | { ok: false; message: string } {
  let doc: unknown;
  try {
    doc = JSON.parse(text);
  } catch {
    return { ok: false, message: 'gains file: not JSON' };
  }
  const d = doc as { channel?: unknown; controller?: unknown; kind?: unknown; gains?: unknown };
  if (d.kind !== undefined && d.kind !== 'uvms') return { ok: false, message: `gains file: tuned on a ${String(d.kind)} scenario, not the full vehicle` };
  if (typeof d.channel !== 'string' || !channels.includes(d.channel)) return { ok: false, message: `gains file: channel ${JSON.stringify(d.channel)} is not one of ${channels.join(', ')}` };
  if (!d.gains || typeof d.gains !== 'object' || Array.isArray(d.gains)) return { ok: false, message: 'gains file: no "gains" table' };
  const gains: Record<string, number> = {};
  for (const [k, v] of Object.entries(d.gains as Record<string, unknown>)) {
    if (typeof v !== 'number' || !Number.isFinite(v)) return { ok: false, message: `gains file: ${k} is not a finite number` };
    gains[k] = v;
  }
  if (!Object.keys(gains).length) return { ok: false, message: 'gains file: the "gains" table is empty' };
  return { ok: true, channel: d.channel, controller: typeof d.controller === 'string' ? d.controller : '', gains };
}

export interface GainsPanel {
  el: HTMLElement;
  load(): Promise<void>;
  /** the scenario was loaded or reset: its gains are the baseline again */
  restarted(): void;
}

export function gainsPanel(ctx: PanelContext): GainsPanel {
  const { api, run } = ctx;
  const slot = errorSlot('gains');
  const chSel = h('select', { 'data-testid': 'gains-channel', 'aria-label': 'channel' });
  const table = h('div', { class: 'gains-grid', id: 'gains-grid' });
  const btnApply = h('button', { class: 'btn primary', 'data-testid': 'gains-apply' }, 'Apply');
  const fileInput = h('input', { type: 'file', accept: '.json,application/json', 'data-testid': 'gains-file', 'aria-label': 'gains file', hidden: true }) as HTMLInputElement;
  const btnFile = h('button', { class: 'btn', 'data-testid': 'gains-load-file', title: 'apply a gains file written by uvms tune (gains/*.json): one gains command, leased, logged and recorded like Apply' }, 'Load gains file…');
  const btnRevert = h('button', { class: 'btn', 'data-testid': 'gains-revert', title: "send back the gains this page first saw for the loaded scenario" }, 'Revert to scenario');
  const el = h(
    'details',
    { class: 'panel ctl-panel gains-panel', id: 'panel-gains' },
    h('summary', { 'data-testid': 'gains-open' }, h('h3', {}, 'Controller gains')),
    h('div', { class: 'gains-tools' }, chSel, btnApply, btnRevert, btnFile, fileInput),
    table,
    slot,
  );
  let ranges: Record<string, GainRange> = {};
  let server: Record<string, Gains> = {};
  let baseline: Record<string, Gains> | null = null;
  const inputs = new Map<string, HTMLInputElement>();
  const labels = new Map<string, { name: HTMLElement; range: HTMLElement }>();
  /** what the operator typed since the last Apply/Revert: a reload of the server's gains
   *  (the answer to an earlier command) never wipes it */
  const edited = new Map<string, string>();

  const render = () => {
    const g = server[chSel.value] ?? {};
    const keys = Object.keys(g);
    if (keys.length && keys.length === inputs.size && keys.every((k) => inputs.has(k))) {
      // the same fields: values in place, so a field being typed into keeps its node, its
      // focus and its selection (a reload landing between a select-all and the typed text
      // lost the text); a focused field is the operator's until Apply or Revert
      for (const [k, v] of Object.entries(g)) {
        const inp = inputs.get(k)!;
        const value = edited.get(k) ?? (v === null ? '' : String(v));
        if (inp.value !== value && document.activeElement !== inp) inp.value = value;
        inp.placeholder = v === null ? 'default' : '';
      }
      showRanges();
      return;
    }
    table.textContent = '';
    inputs.clear();
    labels.clear();
    for (const [k, v] of Object.entries(g)) {
      const value = edited.get(k) ?? (v === null ? '' : String(v));
      const inp = h('input', { type: 'text', inputmode: 'decimal', autocomplete: 'off', 'data-gain': k, 'data-testid': `gain-${k}`, 'aria-label': k, value });
      inp.addEventListener('input', () => edited.set(k, inp.value));
      inp.placeholder = v === null ? 'default' : '';
      inputs.set(k, inp);
      const name = h('label', { class: 'gain-name', 'data-key': k }, k);
      const range = h('span', { class: 'range gain-range' });
      labels.set(k, { name, range });
      table.append(name, inp, range);
    }
    showRanges();
  };
  /** ranges and descriptions only: arriving late, they never wipe a value being typed */
  const showRanges = () => {
    for (const [k, { name, range }] of labels) {
      name.title = `${k}: ${ranges[k]?.description ?? ''}`;
      setText(name, fieldLabel(k, ranges[k], chSel.value));
      setText(range, rangeLabel(ranges[k]));
    }
  };
  const load = async () => {
    try {
      const c = (await api.call('get', '/api/controllers')) as { channels: Record<string, { gains: Gains }> };
      server = Object.fromEntries(Object.entries(c.channels).map(([ch, v]) => [ch, { ...v.gains }]));
      if (!baseline) baseline = structuredClone(server);
      if (!chSel.options.length) for (const ch of Object.keys(server)) chSel.append(h('option', { value: ch }, ch));
      render();
    } catch (e) {
      showError(slot, `gains unavailable: ${(e as Error).message}`);
    }
  };
  const send = async (body: Gains) => {
    const ch = chSel.value as Channel;
    await run(slot, `gains ${ch}`, () => api.setGains(ch, body as never), btnApply);
    await load(); // success or rejection: the fields show what the server has
  };
  btnApply.addEventListener('click', async () => {
    const body: Gains = {};
    edited.clear(); // sent (or refused below, still shown): the server's answer decides
    for (const [k, inp] of inputs) {
      const cur = server[chSel.value]?.[k];
      if (inp.value.trim() === '' && cur === null) continue;
      const p = parseNumber(inp.value, k);
      if (!p.ok) return showError(slot, p.message);
      const why = outOfRange(p.value, ranges[k]);
      if (why) return showError(slot, `${k} ${why}`);
      if (p.value !== cur) body[k] = p.value;
    }
    if (!Object.keys(body).length) return showError(slot, 'nothing changed');
    await send(body);
  });
  btnRevert.addEventListener('click', async () => {
    const base = baseline?.[chSel.value];
    if (!base) return;
    edited.clear();
    const body = Object.fromEntries(Object.entries(base).filter(([, v]) => v !== null)) as Gains;
    await send(body);
  });
  btnFile.addEventListener('click', () => fileInput.click());
  fileInput.addEventListener('change', async () => {
    const file = fileInput.files?.[0];
    fileInput.value = '';
    if (!file) return;
    const parsed = parseGainsFile(await file.text(), Object.keys(server));
    if (!parsed.ok) return showError(slot, parsed.message);
    for (const [k, v] of Object.entries(parsed.gains)) {
      const why = outOfRange(v, ranges[k]);
      if (why) return showError(slot, `gains file: ${k} ${why}`);
    }
    chSel.value = parsed.channel;
    edited.clear();
    render();
    await send(parsed.gains);
  });
  chSel.addEventListener('change', () => {
    edited.clear();
    showError(slot, '');
    render();
  });
  el.addEventListener('toggle', () => {
    if ((el as HTMLDetailsElement).open) void load();
  });
  void fetch('/api/openapi.json')
    .then((r) => (r.ok ? r.json() : null))
    .then((doc) => {
      ranges = gainRanges(doc);
      showRanges();
    })
    .catch(() => undefined);
  setText(slot, '');
  return {
    el,
    load,
    restarted() {
      baseline = null;
      void load();
    },
  };
}
