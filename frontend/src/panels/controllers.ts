// Controllers panel: one mode selector per channel and the compare-mode switch, all from the
// server's controller modes and channels; and the policy compare flies as a fourth plant
// (PUT/DELETE /api/policy, its state from GET /api/state `policy`).

import type { Channel } from '../api';
import { showError } from '../commands';
import { confirmAction } from '../dialog';
import { errorSlot, h, panel } from '../dom';
import { modeColor, modeName } from '../modes';
import { isCompare } from '../state';
import type { SessionState } from '../telemetry';
import type { PanelContext } from './context';

type PolicyView = NonNullable<SessionState['policy']>;

/** One line saying what the loaded policy is doing ('' without one). */
export function policyLine(p: PolicyView | null | undefined): string {
  if (!p) return 'no policy loaded: compare flies the three controllers';
  if (p.fault) return `${p.source}: faulted at sim ${p.fault.at.toFixed(2)} s, its plant holds (${p.fault.reason})`;
  if (p.state === 'loading') return `${p.source}: loading…`;
  if (p.state === 'failed') return `${p.source}: failed to load (${p.reason ?? ''})`;
  return `${p.source}: ready, flies as ${modeName(p.label)} in compare`;
}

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
  const policySource = h('input', { type: 'text', autocomplete: 'off', 'data-testid': 'policy-source', 'aria-label': 'policy', placeholder: 'module:callable or model.zip' }) as HTMLInputElement;
  const btnPolicy = h('button', { class: 'btn', 'data-testid': 'policy-load', title: 'fly this policy as a fourth plant from the next compare on (compare off)' }, 'Load policy');
  const btnUnload = h('button', { class: 'btn', 'data-testid': 'policy-unload' }, 'Unload');
  const policyText = h('div', { class: 'hint', 'data-testid': 'policy-state' });
  const el = panel(
    'Controllers',
    'panel-controllers',
    rows,
    h('div', { class: 'row' }, h('label', { class: 'check' }, chk, compareText)),
    legend,
    h('div', { class: 'row policy-row' }, policySource, btnPolicy, btnUnload),
    policyText,
    slot,
  );
  btnPolicy.addEventListener('click', () => {
    const source = policySource.value.trim();
    if (!source) return showError(slot, 'policy: give module:callable or a model file name');
    void run(slot, 'policy', () => api.loadPolicy({ source }));
  });
  btnUnload.addEventListener('click', () => void run(slot, 'policy', () => api.unloadPolicy()));

  const setMode = (channel: string, mode: string) =>
    run(slot, `${channel} controller`, () => api.setController(channel as Channel, mode));
  const setModes = async (mode: string) => {
    for (const ch of store.state.caps?.channels ?? []) await setMode(ch, mode);
  };

  chk.addEventListener('change', async () => {
    const want = chk.checked;
    chk.checked = !want; // reflects the server until confirmed
    const p = store.state.session?.policy;
    const names = joinNames([...(store.state.caps?.controller_modes ?? []), ...(p && p.state === 'ready' ? [p.label] : [])]);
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
  store.subscribe(['session', 'caps'], (s) => {
    const p = s.session?.policy;
    policyText.textContent = policyLine(p);
    btnUnload.toggleAttribute('disabled', !p);
    const modes = [...(s.caps?.controller_modes ?? []), ...(p && p.state === 'ready' ? [p.label] : [])];
    compareText.textContent = ` compare mode: ${joinNames(modes)} side by side`;
    legend.textContent = '';
    for (const m of modes) legend.append(h('span', { class: 'legend-item' }, h('i', { style: `background:${modeColor(m)}` }), modeName(m)));
  });
  store.subscribe(['session'], (s) => {
    if (s.session && chk.checked !== !!s.session.compare && !document.querySelector('.dialog-backdrop')) chk.checked = !!s.session.compare;
  });
  return { el, setMode, setModes, toggleCompare: () => chk.click() };
}
