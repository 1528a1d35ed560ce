// The read-only debug hook `window.__uvms` the browser tests read (copies, never live objects).

import type { AlertManager } from './alerts';
import type { LinkStats, TelemetryConnection } from './connection';
import type { Live } from './live';
import type { PageStore } from './state';

export function debugHook(store: PageStore, live: Live, conn: TelemetryConnection, alerts: AlertManager) {
  const s = () => store.state;
  return Object.freeze({
    get connected(): boolean {
      return conn.stats.state === 'open';
    },
    get link(): LinkStats {
      return { ...conn.stats };
    },
    get hello() {
      return s().hello ? structuredClone(s().hello) : null;
    },
    get state() {
      return s().session ? structuredClone(s().session) : null;
    },
    get capabilities() {
      return s().caps ? structuredClone(s().caps) : null;
    },
    get simTime(): number {
      return s().simTime;
    },
    get running(): boolean {
      return s().running;
    },
    get plants() {
      return s().plants.map((m) => ({ label: m.label, modes: { ...m.modes } }));
    },
    /** the plant the readouts show */
    get hudPlant(): number {
      return s().hudPlant;
    },
    /** newest channel values of plant p (default 0) */
    latest(p = 0): Record<string, number> | null {
      const { hello, latest } = s();
      if (!hello || !latest[p]) return null;
      const out: Record<string, number> = {};
      hello.channels.forEach((c, i) => (out[c] = latest[p][i]));
      return out;
    },
    get disturbances() {
      return structuredClone(s().disturbances);
    },
    plots() {
      return live.plots?.describe() ?? [];
    },
    get xRange(): [number, number] {
      return live.plots ? live.plots.xRange : [0, 0];
    },
    alerts() {
      return alerts.active.map((a) => ({ key: a.key, severity: a.severity, message: a.message }));
    },
    get viewerUrl(): string | null | undefined {
      return s().viewerUrl;
    },
    /** plot redraw cost: count, moving average and max (ms) */
    get perf() {
      return { ...live.perf };
    },
    /** the gamepad pilot's state */
    get pad() {
      return { ...s().pad };
    },
    get manualControl(): boolean {
      return s().manualControl;
    },
    /** the replay the plots show (null: live) */
    get replay() {
      return structuredClone(s().replay);
    },
    /** this page's replay 3D view (null: the 3D view is live) */
    get replayScene() {
      return structuredClone(s().replayScene);
    },
    /** the recording switch's state */
    get recording() {
      return structuredClone(s().recording);
    },
    /** true while the plots show a replay */
    get replaying(): boolean {
      return live.replaying;
    },
    get bufferedSamples(): number {
      return live.telemetry?.length ?? 0;
    },
  });
}
