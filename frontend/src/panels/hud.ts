// The big readouts: depth, heading, pitch and roll of one plant, with that plant named. In
// compare mode the operator picks the plant the readouts show and a line under each readout gives
// every plant's value (which controller does best: the score under the readouts, score.ts). When the data
// is stale (link lost, no frames) the readouts grey out and say how old they are; a depth below
// zero reads "surfaced".

import { fmt, h, setText } from '../dom';
import { ageText, depthText } from '../stale';
import { modeColor, modeName } from '../modes';
import type { SignalName } from '../signals';
import { scorePanel } from './score';
import { isCompare, shownPlant, value, type PageState, type PageStore } from '../state';

const CELLS: { key: string; label: string; ch: SignalName; sp: SignalName | ''; digits: number }[] = [
  { key: 'depth', label: 'Depth (m)', ch: 'depth_m', sp: 'depth_setpoint_m', digits: 3 },
  { key: 'heading', label: 'Heading (°)', ch: 'heading_deg', sp: 'heading_setpoint_deg', digits: 1 },
  { key: 'pitch', label: 'Pitch (°)', ch: 'pitch_deg', sp: '', digits: 2 },
  { key: 'roll', label: 'Roll (°)', ch: 'roll_deg', sp: '', digits: 2 },
];

/** "PID (plant 1 of 3)" in compare mode, "depth PID · heading NDO-ASMC" with one plant. */
export function plantCaption(s: Readonly<PageState>): string {
  const p = shownPlant(s);
  const m = s.plants[p];
  if (!m) return '';
  if (isCompare(s)) return `${modeName(m.label)} (plant ${p + 1} of ${s.plants.length})`;
  return m.modes.depth === m.modes.heading ? modeName(m.modes.depth) : `depth ${modeName(m.modes.depth)} · heading ${modeName(m.modes.heading)}`;
}

export function hud(store: PageStore): HTMLElement {
  const caption = h('span', { class: 'hud-plant-name', id: 'hud-plant', 'data-testid': 'hud-plant' }, '—');
  const picker = h('div', { class: 'seg hud-picker', role: 'radiogroup', 'aria-label': 'plant shown', id: 'hud-picker' });
  const el = h('div', { class: 'hud', id: 'hud', 'data-testid': 'hud' });
  const head = h('div', { class: 'hud-head' }, h('span', { class: 'hud-label' }, 'showing'), caption, picker);
  const cells = CELLS.map((c) => {
    const v = h('div', { class: 'hud-value', id: `hud-${c.key}`, 'data-testid': `hud-${c.key}` }, '—');
    const spEl = h('div', { class: 'hud-sp', id: `hud-${c.key}-sp` }, '');
    const extra = h('div', { class: 'hud-extra', id: `hud-${c.key}-plants` }, '');
    el.append(h('div', { class: 'hud-cell' }, h('div', { class: 'hud-label' }, c.label), v, spEl, extra));
    return { ...c, v, spEl, extra };
  });
  const staleEl = h('span', { class: 'hud-stale', id: 'hud-stale', 'data-testid': 'hud-stale' }, '');
  head.append(staleEl);
  const wrap = h('div', { class: 'hud-box', id: 'hud-box' }, head, el, scorePanel(store));
  store.subscribe(['staleMs'], (s) => {
    const stale = s.staleMs !== null;
    wrap.classList.toggle('stale', stale);
    wrap.dataset.stale = String(stale);
    setText(staleEl, stale ? `${ageText(s.staleMs!)} · link lost, not live` : '');
  });
  const show = (c: (typeof CELLS)[number], v: number): string => {
    if (c.key !== 'depth') return fmt(v, c.digits);
    const d = depthText(v, c.digits);
    return d.surfaced ? `${d.text} (${fmt(v, 2)})` : d.text;
  };
  let pickerKey = '';

  const renderPicker = (s: Readonly<PageState>) => {
    const compare = isCompare(s) && s.plants.length > 1;
    const key = compare ? s.plants.map((p) => p.label).join('|') : '';
    if (key !== pickerKey) {
      pickerKey = key;
      picker.textContent = '';
      if (compare)
        s.plants.forEach((p, i) => {
          const b = h('button', { class: 'seg-btn', 'data-plant': i, 'data-testid': `hud-plant-${p.label}`, style: `--mode-color:${modeColor(p.label)}` }, modeName(p.label));
          b.addEventListener('click', () => store.set({ hudPlant: i }));
          picker.append(b);
        });
    }
    const shown = shownPlant(s);
    picker.querySelectorAll<HTMLElement>('.seg-btn').forEach((b) => {
      const on = Number(b.dataset.plant) === shown;
      b.classList.toggle('active', on);
      b.setAttribute('aria-checked', String(on));
    });
  };

  store.subscribe(['latest', 'plants', 'compare', 'session', 'hudPlant', 'channels'], (s) => {
    renderPicker(s);
    if (!s.latest.length) return;
    const p = shownPlant(s);
    const meta = s.plants[p];
    setText(caption, plantCaption(s));
    const color = modeColor(isCompare(s) ? (meta?.label ?? '') : (meta?.modes.depth ?? ''));
    caption.style.setProperty('--mode-color', color);
    el.dataset.plant = meta?.label ?? '';
    const sp = s.session?.setpoints as Record<string, number> | undefined;
    for (const c of cells) {
      const v = value(s, p, c.ch);
      setText(c.v, c.key === 'depth' ? depthText(v, c.digits).text : fmt(v, c.digits));
      c.v.dataset.value = String(v);
      c.v.classList.toggle('surfaced', c.key === 'depth' && v < 0);
      if (c.sp) {
        const spv = value(s, p, c.sp);
        const fallback = c.key === 'depth' ? sp?.depth : sp?.heading_deg;
        setText(c.spEl, `setpoint ${fmt(Number.isFinite(spv) ? spv : fallback, c.digits)}`);
      } else setText(c.spEl, 'setpoint 0 (passive)');
      if (s.plants.length > 1) {
        let line = '';
        for (let i = 0; i < s.plants.length; i++) line += `${modeName(s.plants[i].label)} ${show(c, value(s, i, c.ch))}   `;
        setText(c.extra, line.trim());
      } else setText(c.extra, '');
    }
  });
  return wrap;
}
