// The help overlay (`?` or the top bar's "?" button): the shortcuts, the units the page shows,
// a glossary of the controller symbols and a link to the server's interactive API docs.

import { h } from '../dom';
import { shortcutHint } from '../shortcuts';
import type { PageStore } from '../state';

/** Symbols on the plots and in the panels, with their units (docs/model.md's names). */
export const GLOSSARY: [string, string][] = [
  ['PID', 'proportional-integral-derivative controller: the baseline'],
  ['ASMC', 'adaptive sliding mode control: drives the sliding variable σ to zero; its adaptive term Ĵ grows while σ is not zero'],
  ['NDO-ASMC', 'ASMC plus the nonlinear disturbance observer, whose estimate k̂ is fed forward'],
  ['σ', 'sliding variable, σ = S₂ + ∫(m₁|S₂|^a + m₂|S₂|^b) sat(S₂, Δ) dt with S₂ a velocity error: m/s for depth, rad/s for heading'],
  ['Ĵ', 'adaptive term of ASMC, dĴ/dt = λσ (N for depth, N·m for heading)'],
  ['k̂', "the observer's estimate of the disturbance K (N for heave, N·m for yaw); k is the true injected one"],
  ['e', 'tracking error: actual − reference, the shaped setpoint the controllers track (m, °)'],
];

const UNITS: [string, string][] = [
  ['depth', 'm, positive down (NED); a negative depth is shown as "surfaced"'],
  ['heading, pitch, roll', 'degrees'],
  ['surge', 'm/s'],
  ['thrust, disturbance force', 'N'],
  ['joint effort, disturbance moment', 'N·m'],
  ['time', 's of simulated time'],
];

export interface HelpOverlay {
  el: HTMLElement;
  toggle(): void;
}

export function helpOverlay(store: PageStore): HelpOverlay {
  const list = (rows: [string, string][]) => h('dl', { class: 'help-list' }, ...rows.flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]));
  const keys = h('p', { class: 'help-keys' });
  const close = h('button', { class: 'btn', 'data-testid': 'help-close' }, 'Close');
  const box = h(
    'div',
    { class: 'dialog help', role: 'dialog', 'aria-modal': 'true', 'aria-label': 'help' },
    h('h2', {}, 'Help'),
    h('h3', {}, 'Keyboard (only while "keyboard control" is on)'),
    keys,
    h('p', {}, 'Gamepad (same switch, plus the deadman): left stick up/down depth rate, right stick left/right heading rate, hold button A (0) or the right shoulder (5) as deadman.'),
    h('h3', {}, 'Units'),
    list(UNITS),
    h('h3', {}, 'Glossary'),
    list(GLOSSARY),
    h('p', {}, 'REST API: ', h('a', { href: '/api/docs', target: '_blank', rel: 'noopener' }, '/api/docs'), ' (interactive), the event log and the clients are in the panels below the plots.'),
    h('div', { class: 'dialog-buttons' }, close),
  );
  const el = h('div', { class: 'help-backdrop', id: 'help-overlay', 'data-testid': 'help-overlay', hidden: true }, box);
  const toggle = () => {
    keys.textContent = shortcutHint(store.state.caps?.controller_modes ?? []) + ' · ? this help';
    el.hidden = !el.hidden;
    if (!el.hidden) close.focus();
  };
  close.addEventListener('click', toggle);
  el.addEventListener('click', (e) => e.target === el && toggle());
  el.addEventListener('keydown', (e) => {
    if (e.key === 'Escape') toggle();
  });
  return { el, toggle };
}
