// Setpoints panel: depth, heading and surge with steppers; ranges from the server. A typed value
// is parsed strictly (numbers.ts) and checked against the server's range before anything is sent
// or asked, a jump beyond a threshold asks first (numbers rounded as shown),
// and after a refusal or rejection the field shows the server's value again.

import type { Setpoints } from '../api';
import { showError } from '../commands';
import { confirmAction } from '../dialog';
import { errorSlot, h, panel, setText } from '../dom';
import { JUMP_THRESHOLDS, jumpSize, needsConfirm, parseNumber } from '../numbers';
import { shortcutHint } from '../shortcuts';
import type { PanelContext } from './context';

/** A value as the page shows it: at most 3 decimals (4.420514068711828 reads 4.421). */
export function shown(v: number): string {
  return Number.isFinite(v) ? String(Math.round(v * 1000) / 1000) : '—';
}

interface Field {
  key: keyof Setpoints;
  input: HTMLInputElement;
  range: HTMLElement;
  step: number;
  /** typed into and not sent yet: server updates leave it alone */
  dirty: boolean;
}

export interface SetpointsPanel {
  el: HTMLElement;
  /** where this panel's command errors show (the gamepad's too) */
  slot: HTMLElement;
  /** one stepper step (clamped to the server's range) and send */
  nudge(key: keyof Setpoints, dir: -1 | 1): void;
  /** drop what was typed and show the server's setpoints (now and on the next update) */
  forget(): void;
}

const ROWS: [keyof Setpoints, string, string, number][] = [
  ['depth', 'Depth', 'm', 0.1],
  ['heading_deg', 'Heading', 'deg', 5],
  ['surge', 'Surge', 'm/s', 0.05],
];

export function setpointsPanel(ctx: PanelContext): SetpointsPanel {
  const { store, api, run } = ctx;
  const slot = errorSlot('setpoints');
  const hint = h('div', { class: 'hint' }, shortcutHint([]));
  const fields = new Map<keyof Setpoints, Field>();

  const sync = (force: boolean) => {
    const sp = store.state.session?.setpoints;
    if (!sp) return;
    for (const f of fields.values()) {
      if (!force && (f.dirty || document.activeElement === f.input)) continue;
      const v = sp[f.key];
      if (typeof v === 'number' && String(v) !== f.input.value) f.input.value = String(Math.round(v * 1000) / 1000);
    }
  };
  const serverValue = (key: keyof Setpoints): number => {
    const v = (store.state.session?.setpoints as Record<string, unknown> | undefined)?.[key];
    return typeof v === 'number' ? v : NaN;
  };
  /** Show the server's value again (after a refusal, a rejection or Escape). */
  const revert = (f: Field) => {
    f.dirty = false;
    const v = serverValue(f.key);
    if (Number.isFinite(v)) f.input.value = String(Math.round(v * 1000) / 1000);
  };
  const apply = async (f: Field) => {
    // refused here when it does not read as a number ("3,5" is not 35); the server checks ranges
    const p = parseNumber(f.input.value, f.key);
    if (!p.ok) {
      showError(slot, p.message);
      f.input.setAttribute('aria-invalid', 'true');
      return;
    }
    const v = p.value;
    const unit = ROWS.find((r) => r[0] === f.key)![2];
    // out of the server's range: refused here, before any confirmation is asked for
    const r = store.state.ranges[f.key];
    if (r && (v < r[0] || v > r[1])) {
      showError(slot, `${f.key}: ${shown(v)} ${unit} is outside ${r[0]} … ${r[1]} ${unit}`);
      f.input.setAttribute('aria-invalid', 'true');
      return;
    }
    f.input.removeAttribute('aria-invalid');
    const from = serverValue(f.key);
    if (needsConfirm(f.key, from, v)) {
      const ok = await confirmAction(
        'Large setpoint change',
        `Change ${f.key} from ${shown(from)} to ${shown(v)} ${unit}? That is a jump of ${jumpSize(f.key, from, v).toFixed(2)} ${unit} (confirmation above ${JUMP_THRESHOLDS[f.key]} ${unit}).`,
        'Apply',
      );
      if (!ok) {
        showError(slot, '');
        revert(f);
        return;
      }
    }
    const ack = await run(slot, `setpoint ${f.key}`, async () => {
      const r = await api.setSetpoints({ [f.key]: v });
      f.dirty = false;
      const session = store.state.session;
      if (session) store.set({ session: { ...session, setpoints: { ...session.setpoints, [f.key]: v } } });
      return r;
    });
    if (!ack) revert(f); // rejected: the field shows what the server keeps, the message says why
  };
  const nudge = (key: keyof Setpoints, dir: -1 | 1) => {
    const f = fields.get(key)!;
    const typed = parseNumber(f.input.value);
    const base = typed.ok ? typed.value : serverValue(key);
    let v = Math.round(((Number.isFinite(base) ? base : 0) + dir * f.step) * 1000) / 1000;
    const r = store.state.ranges[key];
    if (r) v = Math.min(r[1], Math.max(r[0], v));
    f.input.value = String(v);
    void apply(f);
  };

  const rows = ROWS.map(([key, label, unit, step]) => {
    const input = h('input', {
      type: 'text', id: `sp-${key}`, autocomplete: 'off', spellcheck: 'false', 'data-testid': `sp-${key}`, step, inputmode: 'decimal', 'aria-label': label,
    }); // prettier-ignore
    const range = h('span', { class: 'range', id: `sp-${key}-range` });
    const f: Field = { key, input, range, step, dirty: false };
    fields.set(key, f);
    const minus = h('button', { class: 'btn stepper', 'aria-label': `${label} minus`, 'data-testid': `sp-${key}-minus` }, '−');
    const plus = h('button', { class: 'btn stepper', 'aria-label': `${label} plus`, 'data-testid': `sp-${key}-plus` }, '+');
    const set = h('button', { class: 'btn', 'data-testid': `sp-${key}-apply` }, 'Set');
    minus.addEventListener('click', () => nudge(key, -1));
    plus.addEventListener('click', () => nudge(key, +1));
    set.addEventListener('click', () => void apply(f));
    input.addEventListener('input', () => (f.dirty = true));
    input.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') {
        e.preventDefault();
        void apply(f);
      } else if (e.key === 'Escape') {
        f.dirty = false;
        input.blur();
        showError(slot, '');
        input.removeAttribute('aria-invalid');
        sync(true);
      }
    });
    return h(
      'div',
      { class: 'sp-row' },
      h('label', { for: `sp-${key}` }, label, h('span', { class: 'unit' }, ` ${unit}`)),
      h('div', { class: 'sp-input' }, minus, input, plus, set),
      range,
    );
  });
  const el = panel('Setpoints', 'panel-setpoints', ...rows, slot, hint);

  store.subscribe(['ranges'], (s) => {
    for (const f of fields.values()) {
      const r = s.ranges[f.key];
      if (r) {
        f.input.min = String(r[0]);
        f.input.max = String(r[1]);
      } else {
        f.input.removeAttribute('min');
        f.input.removeAttribute('max');
      }
      setText(f.range, r ? `${r[0]} … ${r[1]}` : '');
    }
  });
  let forceNext = false;
  store.subscribe(['session'], () => {
    sync(forceNext);
    forceNext = false;
  });
  store.subscribe(['caps'], (s) => setText(hint, shortcutHint(s.caps?.controller_modes ?? [])));
  return {
    el,
    slot,
    nudge,
    forget() {
      for (const f of fields.values()) f.dirty = false;
      forceNext = true; // the server's setpoints after a restart replace even a focused field
      sync(true);
    },
  };
}
