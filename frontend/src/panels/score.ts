// Compare mode's score under the readouts: per controller, the RMS and peak depth and heading
// error since the last disturbance began and since compare began, as the backend computes them
// at every control tick (GET /api/state `comparison`); the lowest RMS per channel is marked best.

import type { components } from '../api/schema';
import { fmt, h, setText } from '../dom';
import { modeColor, modeName } from '../modes';
import type { PageStore } from '../state';

type Window = components['schemas']['ScoreWindow'];

/** "PID" when it leads the channel, for the summary line; '' without a score. */
function bestLine(w: Window): string {
  const d = w.best.depth ? modeName(w.best.depth) : '—';
  const hd = w.best.heading ? modeName(w.best.heading) : '—';
  return `best depth ${d} · best heading ${hd}`;
}

function table(w: Window, id: string): HTMLElement {
  const t = h('table', { class: 'score-table', id, 'data-testid': id });
  t.append(h('tr', {}, h('th', {}, ''), h('th', {}, 'depth RMS (m)'), h('th', {}, 'depth peak (m)'), h('th', {}, 'heading RMS (°)'), h('th', {}, 'heading peak (°)')));
  for (const [label, p] of Object.entries(w.plants)) {
    const cell = (v: number | null | undefined, digits: number, best: boolean) => h('td', { class: best ? 'best' : '' }, fmt(v ?? NaN, digits) + (best ? ' ★' : ''));
    t.append(
      h(
        'tr',
        { 'data-plant': label },
        h('th', { style: `color:${modeColor(label)}` }, modeName(label)),
        cell(p.depth_rms_m, 3, w.best.depth === label),
        cell(p.depth_peak_m, 3, false),
        cell(p.heading_rms_deg, 2, w.best.heading === label),
        cell(p.heading_peak_deg, 2, false),
      ),
    );
  }
  return t;
}

export function scorePanel(store: PageStore): HTMLElement {
  const el = h('div', { class: 'score', id: 'compare-score', 'data-testid': 'compare-score', hidden: '' });
  store.subscribe(['session'], (s) => {
    const c = s.session?.comparison;
    el.hidden = !c;
    el.textContent = '';
    if (!c) return;
    const dist = c.since_disturbance;
    const head = h('div', { class: 'score-head', 'data-testid': 'score-dist-head' });
    if (dist) {
      setText(head, `since disturbance ${dist.disturbance ?? ''} (sim ${fmt(dist.t0_s, 1)} s, ${fmt(dist.duration_s, 1)} s): ${bestLine(dist)}`);
      el.append(head, table(dist, 'score-since-dist'));
    } else {
      setText(head, 'since the last disturbance: none has acted since compare began');
      el.append(head);
    }
    const all = c.since_compare;
    el.append(
      h('div', { class: 'score-head', 'data-testid': 'score-compare-head' }, `since compare began (sim ${fmt(all.t0_s, 1)} s, ${fmt(all.duration_s, 1)} s): ${bestLine(all)}`),
      table(all, 'score-since-compare'),
    );
  });
  return el;
}
