// Operator alerts: conditions raised and cleared from telemetry, one-shot notices, and a
// bounded history. Pure logic (no DOM) so it is unit-tested.

import { perThruster, THRUSTER_NUMBERS } from './signals';
import type { Frame } from './telemetry';

export type Severity = 'info' | 'warning' | 'critical';

/**
 * What an alert is about, in the order the operator should see them: loss of control first
 * (the observer estimate out of range or not finite, a saturated thruster: the controller no
 * longer has the authority it assumes; the backend's per-plant loss-of-control alerts, keys
 * `loc-*` and `surfaced-*`), then safety (the link), then the rest, engine health last.
 */
export type AlertCategory = 'control' | 'safety' | 'other' | 'engine';
const CATEGORY_RANK: Record<AlertCategory, number> = { control: 0, safety: 1, other: 2, engine: 3 };
const ENGINE_KEYS = new Set(['behind', 'resyncs', 'overruns', 'dropped', 'late-ticks', 'late-frames']);

/** Sim time behind the wall clock (ms) past which the engine is said to fall behind, and under
 *  which that clears. A single step longer than its 1 ms period (an "overrun") or a frame a
 *  period late is no alert: the loop runs steps in batches, and what the operator feels is sim
 *  time falling behind. Those counts go to the history as notes. */
export const BEHIND_RAISE_MS = 100;
export const BEHIND_CLEAR_MS = 20;

export function alertCategory(key: string): AlertCategory {
  if (key.startsWith('loc-') || key.startsWith('surfaced-') || key.startsWith('observer-') || key.startsWith('sat-')) return 'control';
  if (key === 'link' || key.startsWith('safety-') || key.startsWith('failsafe')) return 'safety';
  if (ENGINE_KEYS.has(key)) return 'engine';
  return 'other';
}

export interface Alert {
  key: string;
  category?: AlertCategory;
  severity: Severity;
  message: string;
  firstAt: number;
  lastAt: number;
  simTime: number;
  count: number;
  active: boolean;
}

export interface AlertLimits {
  /** |k̂ heave| above this (N) is "observer estimate out of range" */
  heaveN: number;
  /** |k̂ yaw| above this (N·m) */
  yawNm: number;
  /** a thruster saturated for this long (s of sim time) raises an alert */
  satHoldS: number;
}
export const DEFAULT_LIMITS: AlertLimits = { heaveN: 60, yawNm: 15, satHoldS: 0.2 };

/** The backend's loss-of-control alert channels (`alert_<name>`), what they mean, and the
 *  telemetry signal of the quantity, whose name is also its threshold's key in GET /api/alerts
 *  (sim/uvms/alerts.py AlertThresholds) and ends in its unit (`_m`, `_deg`). */
export const LOSS_OF_CONTROL: ReadonlyArray<readonly [string, string, string]> = [
  ['depth', 'depth error', 'depth_error_m'],
  ['heading', 'heading error', 'heading_error_deg'],
  ['pitch', 'pitch', 'pitch_deg'],
  ['roll', 'roll', 'roll_deg'],
];

/** "depth error 0.73 m (limit 0.5 m)": the value now (telemetry) and the limit (GET /api/alerts). */
export function lossText(what: string, signal: string, value: number, limit: number | undefined): string {
  const unit = signal.endsWith('_deg') ? '°' : signal.endsWith('_m') ? ' m' : '';
  const digits = unit === '°' ? 1 : 2;
  const v = Number.isFinite(value) ? `${Math.abs(value).toFixed(digits)}${unit}` : '?';
  return `${what} ${v}${limit !== undefined ? ` (limit ${limit}${unit})` : ''}`;
}

export class AlertManager {
  readonly history: Alert[] = [];
  private readonly activeMap = new Map<string, Alert>();
  private satSince: number[] = THRUSTER_NUMBERS.map(() => NaN);
  private lastResyncs = -1;
  /** the loss-of-control limits (GET /api/alerts `thresholds`), for the alerts' numbers */
  private lossLimits: Record<string, number> = {};
  version = 0;

  setLossLimits(thresholds: Record<string, number>): void {
    this.lossLimits = { ...thresholds };
  }

  constructor(
    private readonly limits: AlertLimits = DEFAULT_LIMITS,
    private readonly now: () => number = () => Date.now(),
    private readonly maxHistory = 200,
  ) {}

  get active(): Alert[] {
    const order: Record<Severity, number> = { critical: 0, warning: 1, info: 2 };
    const rank = (a: Alert) => CATEGORY_RANK[alertCategory(a.key)];
    return [...this.activeMap.values()].sort((a, b) => rank(a) - rank(b) || order[a.severity] - order[b.severity] || b.lastAt - a.lastAt);
  }

  private push(a: Alert): void {
    this.history.unshift(a);
    if (this.history.length > this.maxHistory) this.history.pop();
  }

  /** Raise (or keep) a condition; returns true when it became active now. */
  raise(key: string, severity: Severity, message: string, simTime = NaN): boolean {
    const t = this.now();
    const a = this.activeMap.get(key);
    if (a) {
      a.lastAt = t;
      if (a.message !== message || a.severity !== severity) {
        if (alertCategory(key) === 'engine') a.count++; // a repeated engine warning: one line, counted
        a.message = message;
        a.severity = severity;
        this.version++;
      }
      return false;
    }
    const alert: Alert = { key, category: alertCategory(key), severity, message, firstAt: t, lastAt: t, simTime, count: 1, active: true };
    this.activeMap.set(key, alert);
    this.push(alert);
    this.version++;
    return true;
  }

  clear(key: string): boolean {
    const a = this.activeMap.get(key);
    if (!a) return false;
    a.active = false;
    a.lastAt = this.now();
    this.activeMap.delete(key);
    this.version++;
    return true;
  }

  isActive(key: string): boolean {
    return this.activeMap.has(key);
  }

  /**
   * A one-shot event for the history (counted when repeated back to back). With a `group`, a
   * repeat of the same kind (engine late ticks, whose message carries a growing count) updates
   * the group's one line wherever it is in the history, and moves it to the top.
   */
  note(severity: Severity, message: string, simTime = NaN, group?: string): void {
    const t = this.now();
    const top = this.history[0];
    const gi = group ? this.history.findIndex((a) => !a.active && a.key === `group-${group}`) : -1;
    if (gi >= 0) {
      const [g] = this.history.splice(gi, 1);
      g.count++;
      g.lastAt = t;
      g.message = message;
      g.severity = severity;
      g.simTime = simTime;
      this.history.unshift(g);
    } else if (group) {
      this.push({ key: `group-${group}`, category: alertCategory(group), severity, message, firstAt: t, lastAt: t, simTime, count: 1, active: false });
    } else if (top && !top.active && top.message === message && top.severity === severity) {
      top.count++;
      top.lastAt = t;
    } else {
      this.push({ key: `note-${t}-${this.history.length}`, severity, message, firstAt: t, lastAt: t, simTime, count: 1, active: false });
    }
    this.version++;
  }

  /** Check one telemetry frame. `channel` maps names to indexes in the plants' value arrays. */
  evaluate(frame: Frame, channel: Map<string, number>): void {
    const t = frame.sim_time;
    const sat = perThruster((i) => `sat_${i}`).map((name) => channel.get(name));
    const kh = channel.get('k_hat_depth_N');
    const ky = channel.get('k_hat_heading_Nm');
    // thruster saturation: any plant, held for satHoldS
    for (let i = 0; i < sat.length; i++) {
      const idx = sat[i];
      if (idx === undefined) continue;
      const labels: string[] = [];
      for (const p of frame.plants) if (p.values[idx] > 0.5) labels.push(p.label);
      const key = `sat-${i + 1}`;
      if (labels.length) {
        if (!(this.satSince[i] <= t)) this.satSince[i] = t;
        if (t - this.satSince[i] >= this.limits.satHoldS) {
          const who = frame.plants.length > 1 ? ` (${labels.join(', ')})` : '';
          this.raise(key, 'warning', `Thruster ${i + 1} saturated${who}`, t);
        }
      } else {
        this.satSince[i] = NaN;
        this.clear(key);
      }
    }
    // observer estimate range
    for (const p of frame.plants) {
      const problems: string[] = [];
      let crit = false;
      if (kh !== undefined) {
        const v = p.values[kh];
        if (!Number.isFinite(v)) {
          crit = true;
          problems.push('heave k̂ is not finite');
        } else if (Math.abs(v) > this.limits.heaveN) problems.push(`heave k̂ = ${v.toFixed(1)} N (|k̂| > ${this.limits.heaveN})`);
      }
      if (ky !== undefined) {
        const v = p.values[ky];
        if (!Number.isFinite(v)) {
          crit = true;
          problems.push('yaw k̂ is not finite');
        } else if (Math.abs(v) > this.limits.yawNm) problems.push(`yaw k̂ = ${v.toFixed(1)} N·m (|k̂| > ${this.limits.yawNm})`);
      }
      const key = `observer-${p.label}`;
      if (problems.length) {
        const who = frame.plants.length > 1 ? ` [${p.label}]` : '';
        this.raise(key, crit ? 'critical' : 'warning', `Observer estimate out of range${who}: ${problems.join('; ')}`, t);
      } else this.clear(key);
    }
    // loss of control, per plant, from the backend's monitor (sim/uvms/alerts.py: thresholds
    // and hysteresis live there, so this only mirrors its alert_* channels)
    const labels = new Set(frame.plants.map((p) => p.label));
    for (const key of [...this.activeMap.keys()])
      if ((key.startsWith('loc-') || key.startsWith('surfaced-')) && !labels.has(key.slice(key.indexOf('-') + 1))) this.clear(key);
    const depthIdx = channel.get('depth_m');
    const subIdx = channel.get('submerged_fraction');
    for (const p of frame.plants) {
      const who = frame.plants.length > 1 ? ` [${p.label}]` : '';
      const lost = LOSS_OF_CONTROL.filter(([name]) => {
        const i = channel.get(`alert_${name}`);
        return i !== undefined && p.values[i] > 0.5;
      });
      const what = lost.map(([, w, sig]) => {
        const i = channel.get(sig);
        return lossText(w, sig, i !== undefined ? p.values[i] : NaN, this.lossLimits[sig]);
      });
      if (lost.length) this.raise(`loc-${p.label}`, 'critical', `Loss of control${who}: ${what.join(', ')}`, t);
      else this.clear(`loc-${p.label}`);
      const si = channel.get('alert_surfaced');
      if (si !== undefined && p.values[si] > 0.5) {
        const z = depthIdx !== undefined ? p.values[depthIdx] : NaN;
        const s = subIdx !== undefined ? p.values[subIdx] : NaN;
        const out = Number.isFinite(s) ? `${Math.round(100 * (1 - s))} % of the hull out, ` : '';
        this.raise(`surfaced-${p.label}`, 'warning', `Breaking the surface${who}: ${out}depth ${Number.isFinite(z) ? z.toFixed(2) : '?'} m`, t);
      } else this.clear(`surfaced-${p.label}`);
    }
    // engine health counters
    const hl = frame.health;
    if (hl) {
      if (hl.drift_ms !== undefined && Number.isFinite(hl.drift_ms)) {
        const behind = -hl.drift_ms;
        if (behind > BEHIND_RAISE_MS) this.raise('behind', 'warning', `Engine ${behind.toFixed(0)} ms behind the wall clock at this time scale`, t);
        else if (behind < BEHIND_CLEAR_MS) this.clear('behind');
      }
      if (hl.resyncs !== undefined) {
        if (this.lastResyncs >= 0 && hl.resyncs > this.lastResyncs)
          this.raise('resyncs', 'warning', `Engine fell more than 1 s behind and re-anchored its clock (${hl.resyncs}×)`, t);
        this.lastResyncs = hl.resyncs;
      }
      // counts, noted (one grouped line each), never standing
      this.count('overruns', hl.overruns, 50, (n) => `Engine: ${n} steps took longer than their 1 ms period (the batches keep sim time)`, t);
      this.count('late-ticks', hl.late_ticks, 50, (n) => `Engine late ticks: ${n}`, t);
      this.count('late-frames', hl.late_frames, 1, (n) => `Telemetry frames built more than a frame period late: ${n}`, t);
      this.count('dropped', hl.dropped_frames, 1, (n) => `Server dropped telemetry frames for slow clients: ${n}`, t);
    }
  }

  private readonly counted = new Map<string, number>();
  /** A health counter: a grouped note when it has grown by `step` since the last note (the
   *  first reading is the baseline). */
  private count(key: string, value: number | undefined, step: number, text: (n: number) => string, t: number): void {
    if (value === undefined) return;
    const last = this.counted.get(key);
    if (last === undefined || value < last) this.counted.set(key, value);
    else if (value >= last + step) {
      this.note('info', text(value), t, key);
      this.counted.set(key, value);
    }
  }

  /** Edge-triggered alerts (resyncs) are the operator's to acknowledge. */
  acknowledge(key: string): void {
    this.clear(key);
  }

  resetCounters(): void {
    this.counted.clear();
    this.lastResyncs = -1;
    this.satSince = [NaN, NaN, NaN, NaN];
  }
}
