// The top bar: link state and statistics, sim time and run state, time scale and real-time
// factor, each channel's controller (or compare mode), the scenario and the alert count.

import type { LinkStats } from '../connection';
import { h, setText } from '../dom';
import { modeColor, modeName } from '../modes';
import { isCompare } from '../state';
import type { PageStore } from '../state';

export interface StatusBar {
  el: HTMLElement;
  renderLink(s: LinkStats, now?: number): void;
}

/** The link pill's text and class for the connection's statistics. */
export function linkView(s: LinkStats, now: number): { label: string; cls: string; state: string; stats: string } {
  const age = s.lastFrameAt ? now - s.lastFrameAt : NaN;
  const stale = s.state === 'open' && age > 2000;
  let label: string = s.state;
  if (s.state === 'open') label = stale ? 'stalled' : 'connected';
  else if (s.state === 'reconnecting') label = `reconnecting (attempt ${s.attempt}, ${(Math.max(0, s.retryInMs) / 1000).toFixed(1)} s)`;
  const cls = `pill link-${s.state === 'open' ? (stale ? 'stale' : 'ok') : s.state === 'reconnecting' ? 'bad' : 'wait'}`;
  const dropped = s.gaps + (s.serverDropped ? ` (server ${s.serverDropped})` : '');
  const ms = (v: number) => (Number.isFinite(v) ? v.toFixed(0) : '—');
  const stats =
    s.state === 'open' || s.frames
      ? `age ${ms(age)} ms · latency ${ms(s.latencyMs)} ms · ${s.rateHz.toFixed(0)} Hz · lost ${dropped}${s.decodeErrors ? ` · decode errors ${s.decodeErrors}` : ''}`
      : '';
  return { label, cls, state: s.state === 'open' && !stale ? 'connected' : s.state, stats };
}

export function statusBar(store: PageStore, alertCount: HTMLElement, help?: () => void): StatusBar {
  const link = h('span', { class: 'pill', id: 'link-state', 'data-testid': 'link-state' }, 'connecting');
  const linkStats = h('span', { class: 'link-stats', id: 'link-stats' });
  const simTime = h('span', { class: 'stat-value', id: 'sim-time', 'data-testid': 'sim-time' }, '—');
  const runState = h('span', { class: 'pill', id: 'run-state', 'data-testid': 'run-state' }, '—');
  const timeScale = h('span', { class: 'stat-value', id: 'time-scale' }, '—');
  const rtf = h('span', { class: 'stat-value', id: 'rtf' }, '—');
  const scenario = h('span', { class: 'stat-value', id: 'scenario-name' }, '—');
  const modes = h('div', { class: 'stat', id: 'status-modes' });
  const keys = h('button', { class: 'pill keys-toggle', id: 'keyboard-toggle', 'data-testid': 'keyboard-toggle', 'aria-pressed': 'false', title: 'keyboard shortcuts and gamepad act only while this is on' }, 'keyboard control: off');
  keys.addEventListener('click', () => store.set({ manualControl: !store.state.manualControl }));
  store.subscribe(['manualControl'], (s) => {
    setText(keys, `keyboard control: ${s.manualControl ? 'ON' : 'off'}`);
    keys.classList.toggle('on', s.manualControl);
    keys.setAttribute('aria-pressed', String(s.manualControl));
  });
  const pad = h('span', { class: 'pill pad-state', id: 'pad-state', 'data-testid': 'pad-state', hidden: true }, '');
  store.subscribe(['pad'], (s) => {
    pad.hidden = s.pad.state === 'none';
    setText(pad, s.pad.state === 'piloting' ? 'gamepad: PILOTING' : `gamepad: ${s.pad.state === 'disabled' ? 'off' : 'ready'}`);
    pad.title = s.pad.detail;
    pad.dataset.state = s.pad.state;
    pad.classList.toggle('on', s.pad.state === 'piloting');
  });
  const compareBadge = h('span', { class: 'pill', id: 'compare-state', 'data-testid': 'compare-state' }, 'single');
  const el = h(
    'header',
    { class: 'topbar' },
    h('div', { class: 'brand' }, h('strong', {}, 'UVMS console'), ' ', h('span', { class: 'muted' }, 'hover ROV + 4-joint arm')),
    h('div', { class: 'stat' }, h('label', {}, 'link'), link, linkStats),
    h('div', { class: 'stat' }, h('label', {}, 'sim t'), simTime, runState),
    h('div', { class: 'stat' }, h('label', {}, 'scale'), timeScale, h('label', {}, 'RTF'), rtf),
    modes,
    h('div', { class: 'stat' }, h('label', {}, 'scenario'), scenario),
    h('div', { class: 'stat' }, keys, pad),
    h('div', { class: 'stat' }, alertCount),
    help ? h('button', { class: 'btn small', id: 'help-button', 'data-testid': 'help-button', title: 'help (?)', onclick: () => help() }, '?') : null,
  );

  store.subscribe(['simTime', 'running', 'staleMs'], (s) => {
    if (!Number.isFinite(s.simTime)) return; // no frame yet
    setText(simTime, `${s.simTime.toFixed(2)} s`);
    // without a live link the run state is not known: never a green "running" from old data
    const stale = s.staleMs !== null;
    setText(runState, stale ? `unknown (was ${s.running ? 'running' : 'paused'})` : s.running ? 'running' : 'paused');
    runState.className = `pill ${stale ? 'link-wait stale' : s.running ? 'link-ok' : 'link-stale'}`;
    runState.dataset.stale = String(stale);
    simTime.classList.toggle('stale', stale);
  });
  store.subscribe(['timeScale', 'simTime'], (s) => setText(timeScale, s.timeScale === null ? 'max' : s.timeScale === undefined ? '—' : `${s.timeScale}×`));
  store.subscribe(['rtf', 'simTime'], (s) => setText(rtf, s.rtf === undefined ? '—' : s.rtf.toFixed(2)));
  store.subscribe(['session'], (s) => s.session?.scenario && setText(scenario, s.session.scenario));
  const badges = new Map<string, HTMLElement>();
  store.subscribe(['caps'], (s) => {
    modes.textContent = '';
    badges.clear();
    for (const ch of s.caps?.channels ?? []) {
      const b = h('span', { class: 'mode-badge', id: `mode-${ch}`, 'data-testid': `mode-${ch}` }, '—');
      badges.set(ch, b);
      modes.append(h('label', {}, `${ch} ctl`), b);
    }
    modes.append(compareBadge);
  });
  store.subscribe(['caps', 'plants', 'compare', 'session'], (s) => {
    const compare = isCompare(s);
    const cur = (s.plants[0]?.modes ?? s.session?.modes ?? {}) as unknown as Record<string, string>;
    const all = (s.caps?.controller_modes ?? []).map(modeName).join(' · ');
    for (const [ch, b] of badges) {
      const m = compare ? 'compare' : (cur[ch] ?? '?');
      setText(b, compare ? 'all' : modeName(m)); // compare: the badge beside says how many
      b.title = compare ? `compare mode: ${all}, one plant each` : '';
      b.style.setProperty('--mode-color', modeColor(m));
      b.dataset.mode = m;
    }
    setText(compareBadge, compare ? `compare ×${s.plants.length || s.caps?.controller_modes.length || '?'}` : 'single');
    compareBadge.classList.toggle('on', compare);
  });

  return {
    el,
    renderLink(st, now = performance.now()) {
      const v = linkView(st, now);
      setText(link, v.label);
      link.className = v.cls;
      link.dataset.state = v.state;
      setText(linkStats, v.stats);
    },
  };
}
