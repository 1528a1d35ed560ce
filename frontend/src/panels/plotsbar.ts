// The plot toolbar: time window, freeze/live, and scrolling back through the history.

import { fmt, h, setText } from '../dom';
import type { Live } from '../live';
import { loadPlotPrefs, MAX_CUSTOM, savePlotPrefs } from '../plotprefs';

export interface PlotsBar {
  el: HTMLElement;
  /** refresh the "t ≤ …" label of a frozen view (a few times a second) */
  tick(): void;
}

/** The plot chooser: which panels are shown; the choice is kept in the browser. */
function chooser(live: Live): HTMLElement {
  const ids = live.defs.map((d) => d.id);
  const box = h('div', { class: 'plot-chooser-list' });
  const hidden = new Set(loadPlotPrefs(ids).hidden);
  for (const d of live.defs) {
    const cb = h('input', { type: 'checkbox', 'data-plot-choice': d.id, 'data-testid': `plot-choice-${d.id}` });
    cb.checked = !hidden.has(d.id);
    cb.addEventListener('change', () => {
      if (live.plots) live.plots.setShown(d.id, cb.checked);
      else {
        if (cb.checked) hidden.delete(d.id);
        else hidden.add(d.id);
        savePlotPrefs({ hidden: [...hidden] });
      }
    });
    box.append(h('label', { class: 'plot-choice', title: d.help ?? '' }, cb, ` ${d.title}`));
  }
  // the custom panel: any telemetry channel the server sends (its hello's list)
  const add = h('select', { 'data-testid': 'custom-add', 'aria-label': 'add a channel to the custom panel' });
  const chosen = h('div', { class: 'custom-chosen', 'data-testid': 'custom-chosen' });
  const renderCustom = () => {
    chosen.textContent = '';
    for (const c of live.custom) {
      const rm = h('button', { class: 'btn small', title: `remove ${c}`, 'data-testid': `custom-remove-${c}` }, '×');
      rm.addEventListener('click', () => {
        live.setCustom(live.custom.filter((x) => x !== c));
        renderCustom();
      });
      chosen.append(h('span', { class: 'custom-chip' }, c, rm));
    }
    add.textContent = '';
    add.append(h('option', { value: '' }, live.custom.length >= MAX_CUSTOM ? `at most ${MAX_CUSTOM} channels` : '+ channel…'));
    for (const c of live.channelNames()) if (c !== 't_s' && !live.custom.includes(c)) add.append(h('option', { value: c }, c));
    add.disabled = live.custom.length >= MAX_CUSTOM;
  };
  add.addEventListener('focus', renderCustom);
  add.addEventListener('change', () => {
    if (add.value) live.setCustom([...live.custom, add.value]);
    renderCustom();
  });
  renderCustom();
  box.append(h('div', { class: 'custom-head' }, 'Custom panel (the plots restart on a change):'), chosen, add);
  return h('details', { class: 'plot-chooser', id: 'plot-chooser' }, h('summary', { class: 'btn', 'data-testid': 'plot-chooser' }, 'Plots ▾'), box);
}

export function plotsBar(live: Live): PlotsBar {
  const selWindow = h('select', { id: 'plot-window', 'data-testid': 'plot-window' });
  for (const s of [10, 20, 30, 60, 120]) selWindow.append(h('option', { value: String(s) }, `${s} s`));
  selWindow.value = String(live.windowS);
  const btnFreeze = h('button', { class: 'btn', id: 'plot-freeze', 'data-testid': 'plot-freeze' }, 'Freeze plots');
  const scroll = h('input', { type: 'range', id: 'plot-scroll', min: '0', max: '1000', value: '1000', 'aria-label': 'scroll back' });
  const label = h('span', { class: 'muted', id: 'plot-scroll-label' }, 'live');
  const el = h(
    'div',
    { class: 'plot-toolbar' },
    h('label', { for: 'plot-window' }, 'window'),
    selWindow,
    btnFreeze,
    h('label', { for: 'plot-scroll' }, 'scroll back'),
    scroll,
    label,
    chooser(live),
    h('span', { class: 'muted plot-hint' }, 'drag on a plot to zoom · double-click to reset'),
  );

  const setFrozen = (frozen: boolean) => {
    const plots = live.plots;
    if (!plots) return;
    plots.view.follow = !frozen;
    if (!frozen) scroll.value = '1000';
    btnFreeze.textContent = frozen ? 'Live' : 'Freeze plots';
    btnFreeze.classList.toggle('primary', frozen);
    setText(label, frozen ? `t ≤ ${fmt(plots.view.endT, 1)} s` : 'live');
    plots.invalidate();
  };
  selWindow.addEventListener('change', () => {
    live.windowS = Number(selWindow.value);
    if (!live.plots) return;
    live.plots.view.windowS = live.windowS;
    live.plots.invalidate();
  });
  btnFreeze.addEventListener('click', () => setFrozen(live.plots?.view.follow ?? false));
  scroll.addEventListener('input', () => {
    const plots = live.plots;
    if (!plots) return;
    const [t0, t1] = plots.history();
    const f = Number(scroll.value) / 1000;
    if (f >= 0.999) return setFrozen(false);
    plots.view.follow = false;
    plots.view.endT = Math.max(t0 + Math.min(plots.view.windowS, t1 - t0), t0 + f * (t1 - t0));
    btnFreeze.textContent = 'Live';
    btnFreeze.classList.add('primary');
    setText(label, `t ≤ ${fmt(plots.view.endT, 1)} s`);
    plots.invalidate();
  });
  return {
    el,
    tick() {
      const plots = live.plots;
      if (plots && !plots.view.follow) setText(label, `t ≤ ${fmt(plots.view.endT, 1)} s`);
    },
  };
}
