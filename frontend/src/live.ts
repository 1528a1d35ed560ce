// Telemetry into the page: each hello (re)builds the ring buffers and the plots, each frame
// lands in the ring buffers (for the plots) and in the store (newest values, plants, run state).
// Controller switches become plot markers and notices.

import type { AlertManager } from './alerts';
import { modeColor, modeName } from './modes';
import { channelUnit, loadCustomChannels, MAX_CUSTOM, saveCustomChannels } from './plotprefs';
import { customDef, PlotManager, plottedChannels, type PlotDef } from './plots';
import { TelemetryStore } from './ring';
import type { PageStore } from './state';
import type { Frame, Hello } from './telemetry';

const HISTORY_S = 240; // ring capacity in seconds of telemetry at the server's rate
const MAX_PLANTS = 3; // plants the ring buffers keep (compare mode runs one per controller)
/** channels the readouts and the arm panel show besides the plotted ones */
export const READOUT_CHANNELS = [
  'depth_m', 'depth_setpoint_m', 'heading_deg', 'heading_setpoint_deg', 'pitch_deg', 'roll_deg',
  'surge_setpoint_mps', 'u_mps', 'sat_1', 'sat_2', 'sat_3', 'sat_4',
  'joint_1_deg', 'joint_2_deg', 'joint_3_deg', 'joint_4_deg',
  'joint_torque_1_Nm', 'joint_torque_2_Nm', 'joint_torque_3_Nm', 'joint_torque_4_Nm',
]; // prettier-ignore

export class Live {
  telemetry: TelemetryStore | null = null;
  plots: PlotManager | null = null;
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
  allDefs(): PlotDef[] {
    const avail = this.lastHello ? new Set(this.lastHello.channels) : null;
    const custom = this.custom.filter((c) => !avail || avail.has(c));
    return custom.length ? [...this.defs, customDef(custom, channelUnit)] : this.defs;
  }

  /** The channels the server sends (the last hello's), for the plot chooser. */
  channelNames(): string[] {
    return this.lastHello ? [...this.lastHello.channels] : [];
  }

  /** A new choice of custom channels: kept, and the plots rebuilt (their history restarts). */
  setCustom(channels: string[]): void {
    this.custom = channels.slice(0, MAX_CUSTOM);
    saveCustomChannels(this.custom);
    if (this.lastHello) this.onHello(this.lastHello, true);
  }

  onHello(hl: Hello, rebuild = false): void {
    this.lastHello = hl;
    const channels = new Map(hl.channels.map((c, i) => [c, i]));
    const defs = this.allDefs();
    const wanted = plottedChannels(defs, READOUT_CHANNELS).filter((c) => channels.has(c));
    const cap = Math.max(1000, Math.ceil(HISTORY_S * Math.max(1, hl.rate_hz || 50)));
    const t = this.telemetry;
    if (!t || rebuild || t.capacity !== cap || t.channels.join() !== wanted.join()) {
      this.telemetry = new TelemetryStore(wanted, cap, MAX_PLANTS);
      this.grid.textContent = '';
      this.plots = new PlotManager(this.grid, this.telemetry, defs);
      this.plots.view.windowS = this.windowS;
      this.layoutKey = '';
    }
    this.telemetry!.bindSource(hl.channels);
    this.store.set({ hello: hl, channels });
  }

  onFrame(f: Frame): void {
    const { telemetry, plots, store } = this;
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
    if (plots.view.follow || cleared) plots.invalidate(); // a frozen view does not redraw
  }

  marker(t: number, text: string, color: string): void {
    this.plots?.addMarker(t, text, color);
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
