// Telemetry into the page: each hello (re)builds the ring buffers and the plots, each frame
// lands in the ring buffers (for the plots) and in the store (newest values, plants, run state).
// Controller switches become plot markers and notices.

import type { AlertManager } from './alerts';
import { h } from './dom';
import { modeColor, modeName } from './modes';
import { channelUnit, loadCustomChannels, MAX_CUSTOM, saveCustomChannels } from './plotprefs';
import { customDef, plottedChannels, type PlotDef } from './plotdefs';
import { PlotManager } from './plots';
import { TelemetryStore } from './ring';
import { perJoint, perThruster, type SignalName } from './signals';
import type { PageStore } from './state';
import type { Frame, Hello } from './telemetry';

const HISTORY_S = 240; // ring capacity in seconds of telemetry at the server's rate
const MAX_PLANTS = 3; // plants the ring buffers keep (compare mode runs one per controller)
/** channels the readouts and the arm panel show besides the plotted ones */
export const READOUT_CHANNELS: SignalName[] = [
  'depth_m', 'depth_setpoint_m', 'heading_deg', 'heading_setpoint_deg', 'pitch_deg', 'roll_deg',
  'surge_setpoint_mps', 'u_mps', ...perThruster((i) => `sat_${i}`),
  ...perJoint((i) => `joint_${i}_deg`), ...perJoint((i) => `joint_torque_${i}_Nm`),
]; // prettier-ignore

/** Plots fed by something other than the live socket (a replay), in a grid of their own. */
interface Shown {
  hello: Hello;
  telemetry: TelemetryStore;
  plots: PlotManager;
  grid: HTMLElement;
}

export class Live {
  /** the live ring buffers and plots: they keep receiving the live frames during a replay */
  private liveRing: TelemetryStore | null = null;
  private livePlots: PlotManager | null = null;
  private other: Shown | null = null;
  /** plot window (s) for plots built on the next hello */
  windowS = 30;
  readonly perf = { renders: 0, renderMsAvg: 0, renderMsMax: 0 };
  private layoutKey = '';

  constructor(
    private readonly store: PageStore,
    private readonly alerts: AlertManager,
    private readonly grid: HTMLElement,
    readonly defs: PlotDef[],
  ) {}

  /** the custom panel's channels (plot chooser; kept in the browser) */
  custom: string[] = loadCustomChannels();
  private lastHello: Hello | null = null;

  /** The panels: the fixed ones, then the custom one when channels are chosen. */
  allDefs(hl = this.lastHello): PlotDef[] {
    const avail = hl ? new Set(hl.channels) : null;
    const custom = this.custom.filter((c) => !avail || avail.has(c));
    return custom.length ? [...this.defs, customDef(custom, channelUnit)] : this.defs;
  }

  /** The channels the server sends (the last hello's), for the plot chooser. */
  channelNames(): string[] {
    return this.lastHello ? [...this.lastHello.channels] : [];
  }

  /** The ring buffers the plots show: the replay's while one is shown, else the live ones. */
  get telemetry(): TelemetryStore | null {
    return this.other?.telemetry ?? this.liveRing;
  }

  /** The plots on screen (the toolbar, the debug hook and the render loop act on them). */
  get plots(): PlotManager | null {
    return this.other?.plots ?? this.livePlots;
  }

  /** True while the plots show something other than live telemetry. */
  get replaying(): boolean {
    return this.other !== null;
  }

  /**
   * Show other data (a replay) in the same plots: a fresh ring and plot set for `hl`'s channels
   * in a grid put in place of the live one, which is hidden and keeps its history. Returns the
   * ring to push into (`pushOther`); calling it again starts over (a seek).
   */
  showOther(hl: Hello): TelemetryStore {
    this.dropOther();
    const grid = h('div', { class: 'plot-grid replay-grid', id: 'plots-replay', 'data-testid': 'replay-plots' });
    this.grid.after(grid);
    this.grid.hidden = true;
    const defs = this.allDefs(hl);
    const wanted = plottedChannels(defs, READOUT_CHANNELS).filter((c) => hl.channels.includes(c));
    const telemetry = new TelemetryStore(wanted, Math.max(1000, Math.ceil(HISTORY_S * Math.max(1, hl.rate_hz || 50))), MAX_PLANTS);
    telemetry.bindSource(hl.channels);
    const plots = new PlotManager(grid, telemetry, defs);
    plots.view.windowS = this.windowS;
    plots.view.anchorEnd = true; // the replay's position at the right edge, as live
    this.other = { hello: hl, telemetry, plots, grid };
    return telemetry;
  }

  /** One frame of the shown data at x = t (its plants in the layout; markers cleared on a restart). */
  pushOther(t: number, f: Frame): void {
    const o = this.other;
    if (!o) return;
    if (o.telemetry.push(t, f.plants.map((p) => p.values))) o.plots.clearMarkers();
    o.plots.setLayout({ plants: f.plants.map((p) => ({ label: p.label, modes: { ...p.modes } })) });
    if (o.plots.view.follow) o.plots.invalidate();
  }

  /** Empty the shown data (a seek): the plots start again from the next frame. */
  clearOther(): void {
    this.other?.telemetry.clear();
    this.other?.plots.clearMarkers();
    this.other?.plots.invalidate();
  }

  /** A marker on the shown (replay) plots. */
  markOther(t: number, text: string, color: string): void {
    this.other?.plots.addMarker(t, text, color);
  }

  /** Back to the live plots (their history kept while hidden). */
  showLive(): void {
    this.dropOther();
    this.grid.hidden = false;
    this.livePlots?.invalidate();
  }

  private dropOther(): void {
    if (!this.other) return;
    this.other.plots.destroy();
    this.other.grid.remove();
    this.other = null;
  }

  /** A new choice of custom channels: kept, and the plots rebuilt (their history restarts). */
  setCustom(channels: string[]): void {
    this.custom = channels.slice(0, MAX_CUSTOM);
    saveCustomChannels(this.custom);
    if (this.lastHello) this.onHello(this.lastHello, true);
    if (this.other) this.showOther(this.other.hello); // the replay's plots too (they restart)
  }

  onHello(hl: Hello, rebuild = false): void {
    this.lastHello = hl;
    const channels = new Map(hl.channels.map((c, i) => [c, i]));
    const defs = this.allDefs();
    const wanted = plottedChannels(defs, READOUT_CHANNELS).filter((c) => channels.has(c));
    const cap = Math.max(1000, Math.ceil(HISTORY_S * Math.max(1, hl.rate_hz || 50)));
    const t = this.liveRing;
    if (!t || rebuild || t.capacity !== cap || t.channels.join() !== wanted.join()) {
      this.livePlots?.destroy();
      this.liveRing = new TelemetryStore(wanted, cap, MAX_PLANTS);
      this.grid.textContent = '';
      this.livePlots = new PlotManager(this.grid, this.liveRing, defs);
      this.livePlots.view.windowS = this.windowS;
      this.layoutKey = '';
    }
    this.liveRing!.bindSource(hl.channels);
    this.store.set({ hello: hl, channels });
  }

  onFrame(f: Frame): void {
    const { liveRing: telemetry, livePlots: plots, store } = this;
    if (!telemetry || !plots) return;
    const n = f.plants.length;
    const latest = store.state.latest.slice(0, n);
    for (let p = 0; p < n; p++) {
      const v = f.plants[p].values; // reused by the decoder: copy
      if (!latest[p] || latest[p].length !== v.length) latest[p] = new Float64Array(v.length);
      latest[p].set(v);
    }
    const cleared = telemetry.push(f.sim_time, f.plants.map((p) => p.values));
    if (cleared) {
      plots.clearMarkers();
      this.layoutKey = '';
    }
    const patch: Parameters<PageStore['set']>[0] = {
      latest, simTime: f.sim_time, running: f.running, compare: f.compare, rtf: f.health?.real_time_factor,
    }; // prettier-ignore
    if (f.time_scale !== undefined) patch.timeScale = f.time_scale;
    if (f.disturbances) patch.disturbances = f.disturbances;
    // layout and mode switches (cheap check; rebuilds plots only on a change)
    let key = '';
    for (const p of f.plants) key += `${p.label}:${p.modes.depth}:${p.modes.heading}|`;
    if (key !== this.layoutKey) {
      const old = this.layoutKey;
      this.layoutKey = key;
      patch.plants = f.plants.map((p) => ({ label: p.label, modes: { ...p.modes } }));
      plots.setLayout({ plants: patch.plants });
      if (old && n === 1 && !cleared) {
        const { depth: d, heading: hd } = f.plants[0].modes;
        plots.addMarker(f.sim_time, `→ ${modeName(d)}${hd !== d ? ' / ' + modeName(hd) : ''}`, modeColor(d));
        this.alerts.note('info', `Controllers: depth ${modeName(d)}, heading ${modeName(hd)}`, f.sim_time);
      }
    }
    store.set(patch);
    this.alerts.evaluate(f, store.state.channels as Map<string, number>);
    if ((plots.view.follow || cleared) && !this.other) plots.invalidate(); // a frozen or hidden view does not redraw
  }

  /** A marker on the live plots (at live sim time t), also while a replay is shown. */
  marker(t: number, text: string, color: string): void {
    this.livePlots?.addMarker(t, text, color);
  }

  /** Redraw the plots when due; measures the cost (uPlot draws in a microtask queued by setData). */
  render(): void {
    const t0 = performance.now();
    if (!this.plots?.render()) return;
    queueMicrotask(() => {
      const dt = performance.now() - t0;
      const p = this.perf;
      p.renders++;
      p.renderMsAvg += (dt - p.renderMsAvg) * (p.renders < 20 ? 1 / p.renders : 0.05);
      p.renderMsMax = Math.max(p.renderMsMax, dt);
    });
  }
}
