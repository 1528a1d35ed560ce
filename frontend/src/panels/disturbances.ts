// Disturbances panel: presets (checked against the server's ranges), a custom form built from
// GET /api/capabilities, and the keyed list of active and pending disturbances.

import type { DisturbanceBody } from '../api';
import { isList, isNumeric, kindOf, rangeText, type CapField } from '../capabilities';
import { confirmAction } from '../dialog';
import { bodyFromForm, FormError, describeBody, formFields, isLarge, PRESETS, presetProblems } from '../disturbances';
import { errorSlot, h, setText } from '../dom';
import { KeyedList } from '../keyed';
import { showError } from '../commands';
import type { PageState } from '../state';
import type { PanelContext } from './context';

export interface DisturbancesPanel {
  el: HTMLElement;
  add(body: DisturbanceBody, label: string, slot: HTMLElement): Promise<void>;
}

/** Display names for field names (presentation only; the field's description is its tooltip). */
const LABELS: Record<string, string> = {
  expression: 'k(t)', omega_e: 'ω_e', drift_std: 'drift std', drift_time_constant: 'drift τ', mu: 'μ', sigma: 'σ',
}; // prettier-ignore
export const fieldLabel = (name: string): string => LABELS[name] ?? name.replace(/_/g, ' ');

/** One input per field: a choice, a set of choices (a list of options), or text. */
function input(f: CapField, value: string): HTMLElement {
  const id = `dist-f-${f.name}`;
  if (f.options && isList(f)) {
    // a list of options (a wave's axes): one checkbox each, kept in a hidden input the form reads
    const hidden = h('input', { type: 'hidden', name: f.name, id, 'data-testid': id });
    hidden.value = value;
    const picked = new Set(value.split(/[\s,;]+/).filter(Boolean));
    const group = h('span', { class: 'check-group', role: 'group', 'aria-label': f.name }, hidden);
    for (const o of f.options) {
      const box = h('input', { type: 'checkbox', value: o, 'data-testid': `${id}-${o}` });
      box.checked = picked.has(o);
      box.addEventListener('change', () => {
        hidden.value = [...group.querySelectorAll<HTMLInputElement>('input[type=checkbox]:checked')].map((b) => b.value).join(', ');
      });
      group.append(h('label', { class: 'check' }, box, o));
    }
    return group;
  }
  const opts = f.type === 'boolean' ? ['false', 'true'] : f.options && f.type === 'enum' ? f.options : null;
  if (opts) {
    const sel = h('select', { name: f.name, id, 'data-testid': id });
    if (!f.required && !value) sel.append(h('option', { value: '' }, '—'));
    for (const o of opts) sel.append(h('option', { value: o }, o));
    sel.value = value;
    return sel;
  }
  const el = h('input', {
    type: 'text', name: f.name, id, 'data-testid': id, spellcheck: 'false',
    inputmode: isNumeric(f) && !isList(f) ? 'decimal' : undefined, placeholder: f.required ? 'required' : f.default === null ? 'none' : 'default',
  }); // prettier-ignore
  el.value = value;
  return el;
}

/** "-500 … 500 N", "3 × -5 … 5 m/s", "1 to 6 of" */
export function fieldHint(f: CapField): string {
  const r = rangeText(f);
  if (!f.length) return r;
  const [lo, hi] = f.length;
  const n = lo === hi ? `${lo}` : `${lo} to ${hi}`;
  if (f.options) return `pick ${n}`;
  return r ? `${n} × ${r}` : `${n} values`;
}

export function disturbancesPanel(ctx: PanelContext): DisturbancesPanel {
  const { store, api, run, alerts } = ctx;
  const presetSlot = errorSlot('dist-preset');
  const customSlot = errorSlot('dist-custom');
  const listSlot = errorSlot('dist-list');
  const presetBox = h('div', { class: 'preset-grid' });
  const selKind = h('select', { id: 'dist-kind', 'data-testid': 'dist-kind' });
  const kindDesc = h('div', { class: 'hint', id: 'dist-kind-desc' });
  const fieldsBox = h('div', { class: 'custom-fields', id: 'dist-fields' });
  const btnAdd = h('button', { class: 'btn primary', id: 'dist-add', 'data-testid': 'dist-add' }, 'Add');
  const list = h('ul', { class: 'dist-list', id: 'dist-list', 'data-testid': 'dist-list' });
  const btnClear = h('button', { class: 'btn danger', id: 'dist-clear', 'data-testid': 'dist-clear' }, 'Clear all');
  const el = h(
    'section',
    { class: 'panel ctl-panel', id: 'panel-disturbances' },
    h('header', {}, h('h3', {}, 'Disturbances')),
    presetBox,
    presetSlot,
    h(
      'details',
      { class: 'custom', id: 'dist-custom' },
      h('summary', {}, 'Custom disturbance'),
      h('div', { class: 'row' }, h('label', { for: 'dist-kind' }, 'kind'), selKind),
      kindDesc,
      fieldsBox,
      h('div', { class: 'row' }, btnAdd),
      customSlot,
    ),
    h('div', { class: 'row spread' }, h('h4', {}, 'Active and pending'), btnClear),
    list,
    listSlot,
  );

  const add = async (body: DisturbanceBody, label: string, slot: HTMLElement) => {
    const large = isLarge(body);
    if (large && !(await confirmAction('Large disturbance', `Inject ${large}? (${describeBody(body)})`, 'Inject'))) return showError(slot, ''); // cancelled: an old error no longer applies
    const ack = await run(slot, `disturbance ${label}`, () => api.addDisturbance(body));
    if (!ack) return;
    const id = ack.result?.id ?? label;
    ctx.marker(ack.applied_at_sim_time ?? store.state.simTime ?? 0, `+ ${id}`, '#f25f5c');
    alerts.note('info', `Disturbance ${id}: ${describeBody(body)}`, store.state.simTime);
  };

  for (const p of PRESETS) {
    const b = h('button', { class: 'btn preset', title: p.hint, 'data-preset': p.id, 'data-testid': `preset-${p.id}`, disabled: true }, p.label);
    b.addEventListener('click', () => void add(p.body, p.label, presetSlot));
    presetBox.append(b);
  }

  const renderFields = () => {
    fieldsBox.textContent = '';
    const k = kindOf(store.state.caps, selKind.value);
    setText(kindDesc, k?.description ?? '');
    if (!k) return;
    for (const { field: f, value } of formFields(k)) {
      const inp = input(f, value);
      if (f.description) inp.title = f.description;
      const unit = fieldHint(f);
      fieldsBox.append(
        h('label', { class: 'field', for: `dist-f-${f.name}` }, h('span', {}, fieldLabel(f.name)), inp, unit ? h('span', { class: 'unit' }, unit) : ''),
      );
    }
  };
  selKind.addEventListener('change', renderFields);
  btnAdd.addEventListener('click', () => {
    const k = kindOf(store.state.caps, selKind.value);
    if (!k) return;
    const values: Record<string, string> = {};
    fieldsBox.querySelectorAll<HTMLInputElement | HTMLSelectElement>('[name]').forEach((i) => (values[i.name] = i.value));
    let body;
    try {
      body = bodyFromForm(k, values);
    } catch (e) {
      if (!(e instanceof FormError)) throw e;
      showError(customSlot, e.message); // refused here: nothing is sent
      return;
    }
    void add(body, k.kind, customSlot);
  });
  btnClear.addEventListener('click', async () => {
    if (!(await confirmAction('Remove all disturbances', 'Remove every active and pending disturbance?', 'Remove all'))) return showError(listSlot, '');
    await run(listSlot, 'clear disturbances', () => api.clearDisturbances());
  });

  store.subscribe(['caps'], (s) => {
    presetBox.querySelectorAll<HTMLButtonElement>('[data-preset]').forEach((b) => {
      const p = PRESETS.find((x) => x.id === b.dataset.preset)!;
      const problems = s.caps ? presetProblems(p, s.caps) : ['waiting for the server’s capabilities'];
      b.disabled = problems.length > 0;
      b.title = problems.length ? `not offered by this server: ${problems.join('; ')}` : p.hint;
    });
    const keep = selKind.value;
    selKind.textContent = '';
    for (const k of s.caps?.disturbance_kinds ?? []) selKind.append(h('option', { value: k.kind, title: k.description }, k.kind));
    if (keep && kindOf(s.caps, keep)) selKind.value = keep;
    renderFields();
  });

  // keyed list: rows (and their remove buttons) stay put while their text changes
  type Row = { d: PageState['disturbances'][number]; startsAt: number | undefined; simTime: number };
  const rows = new KeyedList<Row>(list, {
    key: (r) => r.d.id,
    empty: () => h('li', { class: 'muted empty' }, 'none'),
    render: ({ d, startsAt, simTime }) => {
      const rm = h('button', { class: 'btn small', 'aria-label': `remove ${d.id}`, 'data-testid': `dist-remove-${d.id}`, title: 'remove' }, '✕');
      rm.addEventListener('click', () => void run(listSlot, `remove ${d.id}`, () => api.removeDisturbance(d.id)));
      const ended = !d.active && d.remaining_s !== null && d.remaining_s <= 0;
      const st = d.active ? 'active' : ended ? 'ended' : 'pending';
      let rem: string;
      if (st === 'pending' && startsAt !== undefined && startsAt > simTime) rem = `starts in ${(startsAt - simTime).toFixed(0)} s`;
      else if (d.remaining_s == null) rem = d.active ? 'open-ended' : '—';
      else rem = `${Math.max(0, d.remaining_s).toFixed(0)} s left`;
      const name = h('span', { class: 'dist-name' }, h('span', { class: 'dist-id', title: d.id }, d.id), h('span', { class: 'dist-kind' }, d.kind));
      return h('li', { 'data-dist-id': d.id, class: st }, name, h('span', { class: 'dist-state' }, st), h('span', { class: 'dist-rem' }, rem), rm);
    },
  });
  const renderList = (s: Readonly<PageState>) => rows.update(s.disturbances.map((d) => ({ d, startsAt: s.distStarts[d.id], simTime: s.simTime })));
  store.subscribe(['disturbances', 'distStarts', 'simTime'], renderList); // simTime: the "starts in" countdown
  return { el, add };
}
