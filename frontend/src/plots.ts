// Live uPlot panels on one shared time axis with a shared cursor (uPlot cursor sync): the
// mechanism; what each panel shows is plotdefs.ts.
// Data are typed-array views into the TelemetryStore's ring buffers: a redraw copies nothing.

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { h } from './dom';
import { loadPlotPrefs, savePlotPrefs, toCsv } from './plotprefs';
import type { TelemetryStore } from './ring';
import { lowerBound } from './ring';
import { modeColor, modeName } from './modes';
import { type PlotDef, type Signal, THRUST_COLORS } from './plotdefs';

const PALETTE = ['#e6e6e6', '#f25f5c', '#ffe066', '#b388ff', '#4dd0e1', '#ff80ab'];
const AXIS = { stroke: '#9aa4b2', grid: { stroke: '#24303c', width: 1 }, ticks: { stroke: '#3a4654', width: 1 } };

export interface Layout {
  plants: { label: string; modes: { depth: string; heading: string } }[];
}

export interface Marker {
  t: number;
  text: string;
  color: string;
}

export interface ViewState {
  windowS: number;
  /** follow the newest sample; false: frozen at endT (pause or scroll back) */
  follow: boolean;
  endT: number;
  /** the window always ends at the newest (or frozen) time, even before it holds a window's
   *  worth of history (a replay started mid-session: its data grow from the right edge) */
  anchorEnd?: boolean;
}

interface BuiltSeries {
  signal: Signal;
  plant: number;
  label: string;
}

interface Panel {
  def: PlotDef;
  el: HTMLElement;
  body: HTMLElement;
  plot: uPlot | null;
  series: BuiltSeries[];
  data: (Float64Array | number[])[];
  open: boolean;
  /** on screen (IntersectionObserver): off-screen panels are not redrawn */
  visible: boolean;
}

const DASHES = [undefined, [6, 3], [2, 2]];

function fmtLegend(v: number | null | undefined): string {
  if (v == null || !Number.isFinite(v)) return '—';
  return Math.abs(v) >= 100 ? v.toFixed(1) : v.toFixed(3);
}

function lastFinite(a: ArrayLike<number> | undefined): number {
  if (!a) return NaN;
  for (let i = a.length - 1; i >= 0; i--) if (Number.isFinite(a[i])) return a[i];
  return NaN;
}

export function buildSeries(def: PlotDef, layout: Layout): BuiltSeries[] {
  const compare = layout.plants.length > 1;
  const out: BuiltSeries[] = [];
  for (const s of def.signals) {
    if (compare && s.singleOnly) continue;
    if (!compare || s.perPlant === false) {
      const mode = s.modeChannel ? layout.plants[0]?.modes[s.modeChannel] : undefined;
      out.push({ signal: s, plant: 0, label: mode ? `${s.label} (${modeName(mode)})` : s.label });
    } else {
      layout.plants.forEach((p, i) => out.push({ signal: s, plant: i, label: `${s.label} ${modeName(p.label)}` }));
    }
  }
  return out;
}

function seriesColor(b: BuiltSeries, layout: Layout): string {
  const compare = layout.plants.length > 1;
  const s = b.signal;
  if (compare && s.perPlant !== false) return modeColor(layout.plants[b.plant].label);
  if (s.modeChannel) return modeColor(layout.plants[0]?.modes[s.modeChannel] ?? '');
  return s.color ?? PALETTE[0];
}

export class PlotManager {
  readonly panels: Panel[] = [];
  readonly view: ViewState = { windowS: 30, follow: true, endT: 0 };
  markers: Marker[] = [];
  private layout: Layout = { plants: [] };
  private layoutKey = '';
  private x0 = 0;
  private x1 = 30;
  private dirty = true;
  private resize: ResizeObserver;
  private seen: IntersectionObserver;
  readonly syncKey = 'uvms';
  private readonly nan: Float64Array;

  constructor(
    private readonly root: HTMLElement,
    private readonly store: TelemetryStore,
    defs: PlotDef[],
  ) {
    this.nan = new Float64Array(store.capacity).fill(NaN);
    this.resize = new ResizeObserver(() => this.fit());
    this.seen = new IntersectionObserver(
      (entries) => {
        for (const e of entries) {
          const p = this.panels.find((x) => x.el === e.target);
          if (!p) continue;
          const was = p.visible;
          p.visible = e.isIntersecting;
          if (p.visible && !was) this.dirty = true;
        }
      },
      { rootMargin: '100px' },
    );
    for (const def of defs) {
      const body = h('div', { class: 'plot-body' });
      const toggle = h('button', { class: 'panel-toggle', title: 'collapse / expand', 'aria-expanded': 'true' }, '▾');
      const png = h('button', { class: 'btn small plot-tool', title: 'download this panel as PNG', 'data-testid': `png-${def.id}` }, 'PNG');
      const csv = h('button', { class: 'btn small plot-tool', title: 'download the visible time range as CSV', 'data-testid': `csv-${def.id}` }, 'CSV');
      const title = h('h3', { title: def.help ?? '' }, def.title);
      const el = h(
        'section',
        { class: 'panel plot-panel', 'data-plot': def.id },
        h('header', {}, toggle, title, def.help ? h('span', { class: 'plot-help', title: def.help, 'aria-label': def.help }, '?') : '', h('span', { class: 'plot-tools' }, png, csv)),
        body,
      );
      const panel: Panel = { def, el, body, plot: null, series: [], data: [], open: true, visible: true };
      png.addEventListener('click', () => this.downloadPng(panel));
      csv.addEventListener('click', () => this.downloadCsv(panel));
      body.addEventListener('dblclick', () => this.resetZoom());
      toggle.addEventListener('click', () => {
        panel.open = !panel.open;
        el.classList.toggle('collapsed', !panel.open);
        toggle.textContent = panel.open ? '▾' : '▸';
        toggle.setAttribute('aria-expanded', String(panel.open));
        if (panel.open) {
          this.fit();
          this.dirty = true;
        }
      });
      root.append(el);
      this.panels.push(panel);
      this.resize.observe(body);
      this.seen.observe(el);
    }
    this.hidden = new Set(loadPlotPrefs(defs.map((d) => d.id)).hidden);
    for (const p of this.panels) p.el.hidden = this.hidden.has(p.def.id);
  }

  /** Panels the operator hid with the plot chooser (kept in localStorage). */
  private hidden = new Set<string>();

  isShown(id: string): boolean {
    return !this.hidden.has(id);
  }

  /** Show or hide a panel (the plot chooser) and remember it in the browser. */
  setShown(id: string, on: boolean): void {
    if (on) this.hidden.delete(id);
    else this.hidden.add(id);
    savePlotPrefs({ hidden: [...this.hidden] });
    const p = this.panels.find((x) => x.def.id === id);
    if (p) p.el.hidden = !on;
    this.fit();
    this.dirty = true;
  }

  /** Window and follow state before a drag-zoom, for double-click to restore. */
  private beforeZoom: { windowS: number; follow: boolean; endT: number } | null = null;

  /** Zoom every panel to [a, b] s of sim time (drag on a plot); the view freezes there. */
  zoomTo(a: number, b: number): void {
    if (!(b - a > 1e-3)) return;
    if (!this.beforeZoom) this.beforeZoom = { ...this.view };
    this.view.follow = false;
    this.view.windowS = b - a;
    this.view.endT = b;
    this.dirty = true;
  }

  /** Back to the window before the zoom (double-click). */
  resetZoom(): void {
    if (!this.beforeZoom) return;
    Object.assign(this.view, this.beforeZoom);
    this.beforeZoom = null;
    this.dirty = true;
  }

  get zoomed(): boolean {
    return this.beforeZoom !== null;
  }

  /** The visible range of one panel as CSV text: t and every series. */
  csv(id: string): string {
    const p = this.panels.find((x) => x.def.id === id);
    if (!p) return '';
    const [i0, i1] = this.range();
    const cols: ArrayLike<number>[] = [this.store.time.view(i0, i1)];
    for (const b of p.series)
      cols.push(b.plant < this.store.plantCount && this.store.has(b.signal.key) ? this.store.ring(b.plant, b.signal.key).view(i0, i1) : this.nan.subarray(0, i1 - i0));
    return toCsv(['t_s', ...p.series.map((b) => (this.layout.plants.length > 1 ? `${b.signal.key}[${this.layout.plants[b.plant]?.label}]` : b.signal.key))], cols);
  }

  private save(name: string, href: string): void {
    const a = h('a', { href, download: name });
    document.body.append(a);
    a.click();
    a.remove();
  }

  private downloadCsv(p: Panel): void {
    const url = URL.createObjectURL(new Blob([this.csv(p.def.id)], { type: 'text/csv' }));
    this.save(`uvms-${p.def.id}-${this.x0.toFixed(1)}-${this.x1.toFixed(1)}s.csv`, url);
    setTimeout(() => URL.revokeObjectURL(url), 10_000);
  }

  /** The panel's canvas with its title and legend values painted on, as a PNG. */
  pngDataUrl(id: string): string {
    const p = this.panels.find((x) => x.def.id === id);
    const u = p?.plot;
    if (!p || !u) return '';
    const src = u.ctx.canvas;
    const head = 22 * (devicePixelRatio || 1);
    const c = document.createElement('canvas');
    c.width = src.width;
    c.height = src.height + head;
    const ctx = c.getContext('2d');
    if (!ctx) return '';
    ctx.fillStyle = '#0f141a';
    ctx.fillRect(0, 0, c.width, c.height);
    ctx.drawImage(src, 0, head);
    ctx.fillStyle = '#e6e6e6';
    ctx.font = `${12 * (devicePixelRatio || 1)}px system-ui, sans-serif`;
    const legend = p.series.map((b, k) => `${b.label} ${fmtLegend(lastFinite(p.data[k + 1]))}`).join('   ');
    ctx.fillText(`${p.def.title}  (t ${this.x0.toFixed(1)}…${this.x1.toFixed(1)} s)   ${legend}`, 6, head - 6);
    return c.toDataURL('image/png');
  }

  private downloadPng(p: Panel): void {
    const url = this.pngDataUrl(p.def.id);
    if (url) this.save(`uvms-${p.def.id}.png`, url);
  }

  setLayout(layout: Layout): void {
    const key = layout.plants.map((p) => `${p.label}:${p.modes.depth}:${p.modes.heading}`).join('|');
    if (key === this.layoutKey) return;
    this.layoutKey = key;
    this.layout = structuredClone(layout);
    for (const p of this.panels) this.build(p);
    this.dirty = true;
  }

  invalidate(): void {
    this.dirty = true;
  }

  /** Stop observing and drop the uPlot instances (the panels are being replaced). */
  destroy(): void {
    this.resize.disconnect();
    this.seen.disconnect();
    for (const p of this.panels) {
      p.plot?.destroy();
      p.plot = null;
      p.el.remove();
    }
  }

  addMarker(t: number, text: string, color = '#c8d0da'): void {
    this.markers.push({ t, text, color });
    if (this.markers.length > 40) this.markers.shift();
    this.dirty = true;
  }

  clearMarkers(): void {
    this.markers.length = 0;
  }

  get xRange(): [number, number] {
    return [this.x0, this.x1];
  }

  private width(p: Panel): number {
    return Math.max(200, Math.floor(p.body.clientWidth || this.root.clientWidth / 2 || 600));
  }

  private build(p: Panel): void {
    p.plot?.destroy();
    p.body.textContent = '';
    const layout = this.layout;
    p.series = buildSeries(p.def, layout);
    const hasY2 = p.series.some((s) => s.signal.scale === 'y2');
    const def = p.def;
    const limits = def.limits;
    const opts: uPlot.Options = {
      width: this.width(p),
      height: def.height ?? 190,
      pxAlign: 0,
      // drag on a plot zooms every panel to that time range (setSelect below); double-click resets
      cursor: { sync: { key: this.syncKey, setSeries: false }, drag: { x: true, y: false, setScale: false } },
      legend: { live: true },
      scales: {
        x: { time: false, range: () => [this.x0, this.x1] },
        y: {
          range: (_u, lo, hi) => {
            if (limits) for (const l of limits()) {
              lo = Math.min(lo, l.value);
              hi = Math.max(hi, l.value);
            }
            if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [-1, 1];
            const pad = Math.max((hi - lo) * 0.08, 1e-3);
            return [lo - pad, hi + pad];
          },
        },
        y2: {
          range: (_u, lo, hi) => {
            if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [-1, 1];
            const pad = Math.max((hi - lo) * 0.08, 1e-3);
            return [lo - pad, hi + pad];
          },
        },
      },
      axes: [
        { ...AXIS, label: 't (s)', labelSize: 14, size: 36 },
        { ...AXIS, label: def.y, labelSize: 14, size: 56 },
        ...(hasY2 ? [{ ...AXIS, scale: 'y2', side: 1, label: def.y2, labelSize: 14, size: 56, grid: { show: false } }] : []),
      ],
      series: [
        { label: 't', value: (_u: uPlot, v: number | null) => (v == null ? '—' : v.toFixed(2)) },
        ...p.series.map((b) => ({
          label: b.label,
          scale: b.signal.scale ?? 'y',
          stroke: seriesColor(b, layout),
          width: b.signal.width ?? 1.5,
          dash: layout.plants.length > 1 && b.signal.perPlant !== false ? (b.signal.dash ?? DASHES[0]) : b.signal.dash,
          points: { show: false },
          spanGaps: false,
          value: (_u: uPlot, v: number | null) => fmtLegend(v),
        })),
      ],
      hooks: {
        draw: [(u: uPlot) => this.overlay(u, p)],
        setSelect: [
          (u: uPlot) => {
            if (u.select.width > 4) this.zoomTo(u.posToVal(u.select.left, 'x'), u.posToVal(u.select.left + u.select.width, 'x'));
            u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
          },
        ],
      },
    };
    p.data = [new Float64Array(0), ...p.series.map(() => new Float64Array(0))];
    p.plot = new uPlot(opts, p.data as uPlot.AlignedData, p.body);
  }

  private overlay(u: uPlot, p: Panel): void {
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    const dpr = devicePixelRatio || 1;
    ctx.font = `${11 * dpr}px system-ui, sans-serif`;
    ctx.textAlign = 'left';
    ctx.textBaseline = 'alphabetic';
    // limit lines
    const limits = p.def.limits?.() ?? [];
    for (const l of limits) {
      const y = u.valToPos(l.value, 'y', true);
      ctx.strokeStyle = l.color;
      ctx.globalAlpha = 0.55;
      ctx.setLineDash([8 * dpr, 4 * dpr]);
      ctx.lineWidth = dpr;
      ctx.beginPath();
      ctx.moveTo(left, y);
      ctx.lineTo(left + width, y);
      ctx.stroke();
      if (l.label) {
        ctx.globalAlpha = 0.9;
        ctx.fillStyle = l.color;
        ctx.fillText(l.label, left + 4 * dpr, y - 3 * dpr);
      }
    }
    ctx.setLineDash([]);
    ctx.globalAlpha = 1;
    // saturation marks: a red band at the top while a thruster is saturated
    if (p.def.satKeys && this.store.length) {
      const [i0, i1] = this.range();
      const t = this.store.time;
      const band = 5 * dpr;
      p.def.satKeys.forEach((key, k) => {
        if (!this.store.has(key)) return;
        const ring = this.store.ring(0, key);
        const y = top + k * (band + dpr);
        ctx.fillStyle = THRUST_COLORS[k];
        let runStart = -1;
        for (let i = i0; i <= i1; i++) {
          const on = i < i1 && ring.get(i) > 0.5;
          if (on && runStart < 0) runStart = i;
          if (!on && runStart >= 0) {
            const xa = u.valToPos(t.get(runStart), 'x', true);
            const xb = u.valToPos(t.get(i - 1), 'x', true);
            ctx.fillRect(xa, y, Math.max(xb - xa, 2 * dpr), band);
            runStart = -1;
          }
        }
      });
    }
    // event markers (controller switches, disturbances, ...)
    for (let k = 0; k < this.markers.length; k++) {
      const m = this.markers[k];
      if (m.t < this.x0 || m.t > this.x1) continue;
      const x = u.valToPos(m.t, 'x', true);
      ctx.strokeStyle = m.color;
      ctx.globalAlpha = 0.8;
      ctx.setLineDash([3 * dpr, 3 * dpr]);
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = m.color;
      ctx.fillText(m.text, x + 3 * dpr, top + height - (4 + (k % 3) * 13) * dpr); // staggered
    }
    ctx.restore();
  }

  private fit(): void {
    for (const p of this.panels) {
      if (!p.plot || !p.open) continue;
      const w = this.width(p);
      if (Math.abs(w - p.plot.width) > 1) p.plot.setSize({ width: w, height: p.plot.height });
    }
  }

  /** Sample index range of the current view. */
  private range(): [number, number] {
    const t = this.store.time;
    const i0 = Math.max(0, lowerBound(t, this.x0) - 1);
    let i1 = lowerBound(t, this.x1);
    if (i1 < t.length) i1++;
    return [i0, Math.min(i1, t.length)];
  }

  /** Oldest and newest stored times. */
  history(): [number, number] {
    const t = this.store.time;
    return t.length ? [t.get(0), t.last()] : [0, 0];
  }

  /** Redraw if anything changed; call once per animation frame. */
  render(force = false): boolean {
    if (!this.dirty && !force) return false;
    this.dirty = false;
    const [tMin, tMax] = this.history();
    const w = this.view.windowS;
    const end = this.view.follow ? tMax : Math.min(Math.max(this.view.endT, tMin), tMax);
    this.view.endT = end;
    this.x1 = this.view.anchorEnd && this.store.length ? end : Math.max(end, tMin + w);
    this.x0 = this.x1 - w;
    const [i0, i1] = this.range();
    const t = this.store.time;
    for (const p of this.panels) {
      if (!p.plot || !p.open || !p.visible) continue;
      p.data[0] = t.view(i0, i1);
      for (let k = 0; k < p.series.length; k++) {
        const b = p.series[k];
        p.data[k + 1] =
          b.plant < this.store.plantCount && this.store.has(b.signal.key)
            ? this.store.ring(b.plant, b.signal.key).view(i0, i1)
            : this.nan.subarray(0, i1 - i0);
      }
      p.plot.setData(p.data as uPlot.AlignedData);
      // live legend: the newest values while the pointer is not over a plot (uPlot shows "—")
      const c = p.plot.cursor;
      if ((c.left == null || c.left < 0) && i1 > i0) p.plot.setLegend({ idx: i1 - i0 - 1 });
    }
    return true;
  }

  /**
   * For the debug hook and tests: series labels, colours and the newest value in the current
   * view per series (what the panel shows; off-screen panels are drawn when they scroll in).
   */
  describe(): {
    id: string;
    open: boolean;
    visible: boolean;
    series: { label: string; color: string; last: number; points: number; drawn: number }[];
  }[] {
    const [i0, i1] = this.range();
    return this.panels.map((p) => ({
      id: p.def.id,
      open: p.open,
      visible: p.visible,
      series: p.series.map((b, k) => {
        const ok = b.plant < this.store.plantCount && this.store.has(b.signal.key);
        const v = ok ? this.store.ring(b.plant, b.signal.key).view(i0, i1) : undefined;
        const drawn = p.data[k + 1] as Float64Array | undefined;
        return {
          label: b.label,
          color: seriesColor(b, this.layout),
          last: v && v.length ? v[v.length - 1] : NaN,
          points: v ? v.length : 0,
          drawn: drawn ? drawn.length : 0,
        };
      }),
    }));
  }
}
