// Controllers panel: one mode selector per channel and the compare-mode switch, all from the
// server's controller modes and channels.

import type { Channel } from '../api';
import { showError } from '../commands';
import { confirmAction } from '../dialog';
import { errorSlot, h, panel } from '../dom';
import { modeColor, modeName } from '../modes';
import { isCompare } from '../state';
import type { PanelContext } from './context';

export interface ControllersPanel {
  el: HTMLElement;
  setMode(channel: string, mode: string): Promise<unknown>;
  /** the same mode on every channel, one after the other */
  setModes(mode: string): Promise<void>;
  toggleCompare(): void;
}

/** "PID, ASMC and NDO-ASMC" */
export function joinNames(modes: readonly string[]): string {
  const n = modes.map(modeName);
  return n.length > 1 ? `${n.slice(0, -1).join(', ')} and ${n[n.length - 1]}` : (n[0] ?? '');
}

export function controllersPanel(ctx: PanelContext): ControllersPanel {
  const { store, api, run } = ctx;
  const slot = errorSlot('controllers');
  const rows = h('div', { class: 'mode-rows' });
  const legend = h('div', { class: 'legend-row' });
  const compareText = h('span', {}, ' compare mode: every controller side by side');
  const chk = h('input', { type: 'checkbox', id: 'chk-compare', 'data-testid': 'compare-toggle' });
  const el = panel(
    'Controllers',
    'panel-controllers',
    rows,
    h('div', { class: 'row' }, h('label', { class: 'check' }, chk, compareText)),
    legend,
    slot,
  );

  const setMode = (channel: string, mode: string) =>
    run(slot, `${channel} controller`, () => api.setController(channel as Channel, mode));
  const setModes = async (mode: string) => {
    for (const ch of store.state.caps?.channels ?? []) await setMode(ch, mode);
  };

  chk.addEventListener('change', async () => {
    const want = chk.checked;
    chk.checked = !want; // reflects the server until confirmed
    const names = joinNames(store.state.caps?.controller_modes ?? []);
    const text = want
      ? `Run ${names} side by side? Each goes on from the vehicle’s state now, disturbances included.`
      : 'Back to one plant? The controller the plant had before goes on from its state now.';
    if (!(await confirmAction(want ? 'Compare mode' : 'Leave compare mode', text, want ? 'Compare' : 'Single plant', false))) return showError(slot, '');
    const ack = await run(slot, 'compare mode', () => api.setCompare(want));
    if (ack) chk.checked = want;
  });

  store.subscribe(['caps'], (s) => {
    const modes = s.caps?.controller_modes ?? [];
    rows.textContent = '';
    for (const ch of s.caps?.channels ?? []) {
      const group = h('div', { class: 'seg', role: 'radiogroup', 'aria-label': `${ch} controller`, id: `modes-${ch}` });
      for (const m of modes) {
        const b = h('button', { class: 'seg-btn', 'data-mode': m, 'data-testid': `mode-${ch}-${m}`, style: `--mode-color:${modeColor(m)}` }, modeName(m));
        b.addEventListener('click', () => void setMode(ch, m));
        group.append(b);
      }
      rows.append(h('div', { class: 'row' }, h('label', {}, ch), group));
    }
    compareText.textContent = ` compare mode: ${joinNames(modes)} side by side`;
    legend.textContent = '';
    for (const m of modes) legend.append(h('span', { class: 'legend-item' }, h('i', { style: `background:${modeColor(m)}` }), modeName(m)));
  });
  store.subscribe(['caps', 'plants', 'compare', 'session'], (s) => {
    const compare = isCompare(s);
    const modes = (s.plants[0]?.modes ?? s.session?.modes ?? {}) as unknown as Record<string, string>;
    el.querySelectorAll<HTMLElement>('.seg').forEach((group) => {
      const ch = group.id.replace(/^modes-/, '');
      const cur = compare ? '' : (modes[ch] ?? '');
      group.querySelectorAll<HTMLElement>('.seg-btn').forEach((b) => {
        b.toggleAttribute('disabled', compare);
        b.title = compare ? 'controllers are fixed in compare mode' : '';
        b.classList.toggle('active', b.dataset.mode === cur);
        b.setAttribute('aria-checked', String(b.dataset.mode === cur));
      });
    });
  });
  store.subscribe(['session'], (s) => {
    if (s.session && chk.checked !== !!s.session.compare && !document.querySelector('.dialog-backdrop')) chk.checked = !!s.session.compare;
  });
  return { el, setMode, setModes, toggleCompare: () => chk.click() };
}
