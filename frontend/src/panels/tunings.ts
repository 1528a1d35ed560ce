// Tuning runs in the Campaigns view (GET /api/tunings: the `uvms tune` output directories):
// one opened shows each controller's Pareto front, tracking error against effort, on the same
// axes in the controllers' colours, and a table of its points; "Apply" sends a point's gains
// file through the gains panel's path (parseGainsFile, then the gains command: leased, logged
// and recorded like any command), after a confirmation.

import type { Channel, Reply } from '../api';
import type { components } from '../api/schema';
import { confirmAction } from '../dialog';
import { h, setText } from '../dom';
import { modeColor, modeName } from '../modes';
import type { PanelContext } from './context';
import { parseGainsFile } from './gains';

type TList = Reply<'/api/tunings', 'get'>;
export type TuningDetail = Reply<'/api/tunings/{id}', 'get'>;
type Front = TuningDetail['fronts'][number];
type Point = Front['front'][number];
type GainsBody = components['schemas']['GainsBody'];

const SVG = 'http://www.w3.org/2000/svg';
function s(tag: string, attrs: Record<string, string | number>, ...kids: (Node | string)[]): SVGElement {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  for (const k of kids) el.append(k);
  return el;
}

/** The fronts on one pair of axes: effort (x) against tracking error (y), per controller. */
export function frontsSvg(d: TuningDetail, w = 420, ht = 260): SVGElement {
  const pts = d.fronts.flatMap((f) => f.front);
  const pad = { l: 56, r: 10, t: 10, b: 36 };
  const span = (vals: number[]) => {
    const lo = Math.min(...vals), hi = Math.max(...vals);
    const m = hi > lo ? 0.05 * (hi - lo) : Math.abs(hi) * 0.05 || 1;
    return [lo - m, hi + m] as const;
  }; // prettier-ignore
  const [x0, x1] = pts.length ? span(pts.map((p) => p.effort)) : [0, 1];
  const [y0, y1] = pts.length ? span(pts.map((p) => p.error)) : [0, 1];
  const X = (v: number) => pad.l + ((v - x0) / (x1 - x0)) * (w - pad.l - pad.r);
  const Y = (v: number) => ht - pad.b - ((v - y0) / (y1 - y0)) * (ht - pad.t - pad.b);
  const [errName, effName] = d.fronts[0]?.objectives ?? ['error', 'effort'];
  const svg = s('svg', { viewBox: `0 0 ${w} ${ht}`, width: w, height: ht, class: 'tune-fronts', 'data-testid': 'tuning-fronts', role: 'img' });
  svg.append(
    s('line', { x1: pad.l, y1: ht - pad.b, x2: w - pad.r, y2: ht - pad.b, stroke: 'currentColor' }),
    s('line', { x1: pad.l, y1: pad.t, x2: pad.l, y2: ht - pad.b, stroke: 'currentColor' }),
    s('text', { x: (pad.l + w - pad.r) / 2, y: ht - 6, 'text-anchor': 'middle', 'font-size': 11, fill: 'currentColor' }, `${effName} →`),
    s('text', { x: 12, y: (pad.t + ht - pad.b) / 2, 'text-anchor': 'middle', 'font-size': 11, fill: 'currentColor', transform: `rotate(-90 12 ${(pad.t + ht - pad.b) / 2})` }, `${errName} →`),
    s('text', { x: pad.l, y: ht - pad.b + 14, 'font-size': 10, fill: 'currentColor' }, x0.toPrecision(3)),
    s('text', { x: w - pad.r, y: ht - pad.b + 14, 'font-size': 10, 'text-anchor': 'end', fill: 'currentColor' }, x1.toPrecision(3)),
    s('text', { x: pad.l - 4, y: ht - pad.b, 'font-size': 10, 'text-anchor': 'end', fill: 'currentColor' }, y0.toPrecision(3)),
    s('text', { x: pad.l - 4, y: pad.t + 8, 'font-size': 10, 'text-anchor': 'end', fill: 'currentColor' }, y1.toPrecision(3)),
  ); // prettier-ignore
  for (const f of d.fronts) {
    const color = modeColor(f.controller);
    const sorted = [...f.front].sort((a, b) => a.effort - b.effort);
    if (sorted.length > 1) svg.append(s('polyline', { points: sorted.map((p) => `${X(p.effort)},${Y(p.error)}`).join(' '), fill: 'none', stroke: color, 'stroke-width': 1.5 }));
    for (const p of sorted) {
      const dot = s('circle', { cx: X(p.effort), cy: Y(p.error), r: p.knee ? 6 : 3.5, fill: color, stroke: p.knee ? 'currentColor' : 'none', 'data-controller': f.controller, 'data-trial': p.trial });
      dot.append(s('title', {}, `${modeName(f.controller)} trial ${p.trial}${p.knee ? ' (knee)' : ''}: ${errName} ${p.error.toPrecision(3)}, ${effName} ${p.effort.toPrecision(3)}`));
      svg.append(dot);
    }
  }
  return svg;
}

export interface TuningsPart {
  /** the list of tuning runs, for the view's side column */
  el: HTMLElement;
  refresh(): Promise<void>;
  select(id: string): Promise<void>;
  /** the gains of `point` of `front` to the controller, after a confirmation (false: not sent) */
  apply(id: string, front: Front, point: Point): Promise<boolean>;
}

/** The tuning runs' list in the side column; an opened one is drawn in `detail`. `onSelect`
 *  tells the view a tuning run took the detail pane. */
export function tuningsPart(ctx: Pick<PanelContext, 'api' | 'run'>, detail: HTMLElement, slot: HTMLElement, onSelect: () => void): TuningsPart {
  const { api, run } = ctx;
  const list = h('tbody', { 'data-testid': 'tuning-list' });
  const dirLabel = h('div', { class: 'hint' });
  const el = h('div', { class: 'camp-tunings' }, h('h3', {}, 'Tuning runs'), dirLabel, h('table', { class: 'camp-table camp-list' }, list));

  function render(d: TuningDetail): void {
    detail.textContent = '';
    detail.dataset.id = d.id;
    detail.dataset.status = 'tuning';
    detail.append(h('header', { class: 'row spread' }, h('h3', {}, d.id, h('span', { class: 'muted' }, ' uvms tune'))));
    detail.append(h('p', { class: 'hint' }, 'Pareto front per controller (larger dot: the knee). Apply sends a point’s gains file as the gains command: the pilot’s lease, the event log and the recording, like Apply in the gains panel.'));
    detail.append(frontsSvg(d));
    for (const f of d.fronts) {
      const [e, eff] = f.objectives;
      const body = h('tbody');
      for (const p of [...f.front].sort((a, b) => a.effort - b.effort)) {
        const btn = h('button', { class: 'btn small', 'data-testid': `tuning-apply-${f.controller}-${p.trial}`, disabled: !p.gains_file }, 'Apply');
        btn.addEventListener('click', () => void apply(d.id, f, p));
        body.append(h('tr', { 'data-trial': p.trial }, h('td', {}, `${p.trial}${p.knee ? ' ★' : ''}`), h('td', { class: 'num' }, p.error.toPrecision(3)), h('td', { class: 'num' }, p.effort.toPrecision(3)), h('td', {}, btn)));
      }
      detail.append(
        h('h4', { style: `color:${modeColor(f.controller)}` }, `${modeName(f.controller)}: ${f.scenario}, ${f.channel} channel · ${f.trials} trials (${f.failed} failed, ${f.feasible} feasible) on seeds ${f.seeds.join(', ')}`),
        h('table', { class: 'camp-table', 'data-testid': `tuning-front-${f.controller}` }, h('thead', {}, h('tr', {}, h('th', {}, 'trial'), h('th', {}, e), h('th', {}, eff), h('th', {}, ''))), body),
      ); // prettier-ignore
    }
  }

  async function select(id: string): Promise<void> {
    onSelect();
    const d = await run(slot, `tuning ${id}`, () => api.call('get', '/api/tunings/{id}', undefined, { id }));
    if (d) render(d);
  }

  async function apply(id: string, front: Front, point: Point): Promise<boolean> {
    if (!point.gains_file) return false;
    const text = `Send ${modeName(front.controller)}’s tuned gains (trial ${point.trial}${point.knee ? ', the knee' : ''}) to the ${front.channel} channel? They act on the ${modeName(front.controller)} controller.`;
    if (!(await confirmAction('Apply tuned gains', text, 'Apply', false))) return false;
    const name = point.gains_file;
    const doc = await run(slot, `gains file ${name}`, () => api.call('get', '/api/tunings/{id}/gains/{name}', undefined, { id, name }));
    if (!doc) return false;
    const ctl = await run(slot, 'controllers', () => api.call('get', '/api/controllers'));
    if (!ctl) return false;
    const parsed = parseGainsFile(JSON.stringify(doc), Object.keys(ctl.channels));
    if (!parsed.ok) {
      setText(slot, parsed.message);
      return false;
    }
    const ack = await run(slot, `gains ${parsed.channel}`, () => api.setGains(parsed.channel as Channel, parsed.gains as GainsBody));
    return !!ack;
  }

  let shownList = '';
  async function refresh(): Promise<void> {
    const l: TList | undefined = await run(slot, 'tuning runs', () => api.call('get', '/api/tunings'));
    if (!l || !Array.isArray(l.tunings)) return; // a server without tuning routes: none shown
    setText(dirLabel, l.dir);
    const key = JSON.stringify(l.tunings);
    if (key === shownList) return; // unchanged: the buttons stay under the pointer between polls
    shownList = key;
    list.textContent = '';
    if (!l.tunings.length) list.append(h('tr', {}, h('td', { class: 'muted' }, 'No tuning runs in this folder.')));
    for (const t of l.tunings) {
      const open = h('button', { class: 'btn small camp-open', 'data-tuning': t.id }, t.id);
      open.addEventListener('click', () => void select(t.id));
      list.append(h('tr', {}, h('td', {}, open), h('td', { class: 'muted' }, t.controllers.map(modeName).join(', '))));
    }
  }

  return { el, refresh, select, apply };
}
