import { describe, expect, it } from 'vitest';
import { AlertManager, alertCategory } from '../src/alerts';
import type { Frame } from '../src/telemetry';

const CH = ['t_s', 'depth_m', 'depth_error_m', 'heading_error_deg', 'pitch_deg', 'roll_deg', 'sat_1', 'sat_2', 'sat_3', 'sat_4', 'k_hat_depth_N', 'k_hat_heading_Nm', 'alert_depth', 'alert_heading', 'alert_pitch', 'alert_roll', 'alert_surfaced', 'submerged_fraction'];
const IDX = new Map(CH.map((c, i) => [c, i]));
function frame(t: number, vals: Partial<Record<string, number>>, health?: Frame['health'], labels = ['ndo-asmc']): Frame {
  return {
    seq: 0, sim_time: t, wall_time: 0, running: true, compare: labels.length > 1, time_scale: 1, health, disturbances: [],
    plants: labels.map((label) => ({ label, modes: { depth: label, heading: label }, values: Float64Array.from(CH, (c) => vals[c] ?? 0) })),
  }; // prettier-ignore
}

describe('AlertManager', () => {
  it('raises thruster saturation only after it is held, and clears it', () => {
    const a = new AlertManager({ heaveN: 60, yawNm: 15, satHoldS: 0.2 });
    a.evaluate(frame(1.0, { sat_3: 1 }), IDX);
    expect(a.isActive('sat-3')).toBe(false);
    a.evaluate(frame(1.1, { sat_3: 1 }), IDX);
    expect(a.isActive('sat-3')).toBe(false);
    a.evaluate(frame(1.25, { sat_3: 1 }), IDX);
    expect(a.active.map((x) => x.message)).toEqual(['Thruster 3 saturated']);
    a.evaluate(frame(1.3, {}), IDX);
    expect(a.isActive('sat-3')).toBe(false);
    expect(a.history[0]).toMatchObject({ key: 'sat-3', active: false, severity: 'warning' });
  });

  it('flags the observer estimate out of range, critical when not finite', () => {
    const a = new AlertManager();
    a.evaluate(frame(0, { k_hat_depth_N: 75 }), IDX);
    expect(a.active[0]).toMatchObject({ severity: 'warning' });
    expect(a.active[0].message).toMatch(/heave k̂ = 75\.0 N/);
    a.evaluate(frame(0.1, { k_hat_heading_Nm: NaN }), IDX);
    expect(a.active[0].severity).toBe('critical');
    a.evaluate(frame(0.2, {}), IDX);
    expect(a.active).toEqual([]);
  });

  it('names the plant in compare mode', () => {
    const a = new AlertManager();
    a.evaluate(frame(0, { k_hat_depth_N: -100 }, undefined, ['pid', 'asmc', 'ndo-asmc']), IDX);
    expect(a.active.map((x) => x.key).sort()).toEqual(['observer-asmc', 'observer-ndo-asmc', 'observer-pid']);
  });

  it('notes engine counters (overruns, late frames, drops) in the history, never as standing alerts', () => {
    const a = new AlertManager();
    a.evaluate(frame(0, {}, { overruns: 5, dropped_frames: 0, late_frames: 0 }), IDX);
    expect(a.history).toEqual([]); // the first reading is the baseline
    a.evaluate(frame(0.02, {}, { overruns: 7, dropped_frames: 2, late_frames: 1 }), IDX);
    expect(a.active).toEqual([]);
    expect(a.history.map((x) => x.key).sort()).toEqual(['group-dropped', 'group-late-frames']); // overruns: +2 < 50
    a.evaluate(frame(0.04, {}, { overruns: 60, dropped_frames: 3, late_frames: 1 }), IDX);
    a.evaluate(frame(0.06, {}, { overruns: 60, dropped_frames: 9, late_frames: 1 }), IDX);
    expect(a.active).toEqual([]);
    const dropped = a.history.find((x) => x.key === 'group-dropped')!;
    expect(dropped.count).toBe(3); // one line, counted
    expect(dropped.message).toMatch(/: 9$/);
    expect(a.history.find((x) => x.key === 'group-overruns')?.message).toMatch(/60 steps/);
    expect(alertCategory('overruns')).toBe('engine');
  });

  it('warns when sim time falls behind the wall clock, with hysteresis', () => {
    const a = new AlertManager();
    a.evaluate(frame(0, {}, { drift_ms: -40 }), IDX);
    expect(a.active).toEqual([]); // a batch's jitter
    a.evaluate(frame(1, {}, { drift_ms: -250 }), IDX);
    expect(a.active.map((x) => [x.key, x.severity, x.message])).toEqual([['behind', 'warning', 'Engine 250 ms behind the wall clock at this time scale']]);
    a.evaluate(frame(2, {}, { drift_ms: -50 }), IDX);
    expect(a.isActive('behind')).toBe(true); // between the thresholds: still behind
    a.evaluate(frame(3, {}, { drift_ms: -5 }), IDX);
    expect(a.isActive('behind')).toBe(false);
  });

  it('raises when the engine re-anchors its clock (resyncs)', () => {
    const a = new AlertManager();
    a.evaluate(frame(0, {}, { resyncs: 0 }), IDX);
    a.evaluate(frame(1, {}, { resyncs: 1 }), IDX);
    expect(a.active.map((x) => x.key)).toEqual(['resyncs']);
  });

  it('orders active alerts by severity and folds repeated notes', () => {
    let now = 0;
    const a = new AlertManager(undefined, () => ++now);
    a.raise('x', 'info', 'info one');
    a.raise('y', 'critical', 'link lost');
    a.raise('z', 'warning', 'warn');
    expect(a.active.map((x) => x.severity)).toEqual(['critical', 'warning', 'info']);
    expect(a.raise('y', 'critical', 'link lost')).toBe(false);
    a.note('info', 'rejected: depth');
    a.note('info', 'rejected: depth');
    expect(a.history[0]).toMatchObject({ message: 'rejected: depth', count: 2 });
  });

  it('bounds the history', () => {
    const a = new AlertManager(undefined, Date.now, 10);
    for (let i = 0; i < 50; i++) a.note('info', `n${i}`);
    expect(a.history).toHaveLength(10);
    expect(a.history[0].message).toBe('n49');
  });

  it('mirrors the backend loss-of-control alerts per plant, and drops plants that are gone', () => {
    const a = new AlertManager();
    a.setLossLimits({ depth_error_m: 0.5, heading_error_deg: 15, pitch_deg: 30, roll_deg: 20 });
    const three = ['pid', 'asmc', 'ndo-asmc'];
    a.evaluate(frame(0, { alert_depth: 1, alert_pitch: 1, depth_error_m: -0.734, pitch_deg: 34.06 }, undefined, three), IDX);
    expect(a.active.map((x) => x.key).sort()).toEqual(['loc-asmc', 'loc-ndo-asmc', 'loc-pid']);
    // which limits, the values now and the limits (issue 23.12)
    expect(a.active.find((x) => x.key === 'loc-asmc')).toMatchObject({ severity: 'critical', message: 'Loss of control [asmc]: depth error 0.73 m (limit 0.5 m), pitch 34.1° (limit 30°)' });
    a.evaluate(frame(0.1, {}, undefined, three), IDX);
    expect(a.active).toEqual([]);
    a.evaluate(frame(0.2, { alert_surfaced: 1, depth_m: 0.1, submerged_fraction: 0.42 }, undefined, three), IDX);
    expect(a.active.find((x) => x.key === 'surfaced-pid')?.message).toBe('Breaking the surface [pid]: 58 % of the hull out, depth 0.10 m');
    a.evaluate(frame(0.3, { alert_heading: 1, heading_error_deg: -21.4 }), IDX); // compare off: one plant left
    expect(a.active.map((x) => x.key)).toEqual(['loc-ndo-asmc']);
    expect(a.active[0].message).toBe('Loss of control: heading error 21.4° (limit 15°)');
  });
});

describe('alerts that matter first', () => {
  it('ranks loss of control, then safety, then engine health, whatever the severity', () => {
    let now = 0;
    const m = new AlertManager(undefined, () => ++now);
    m.raise('overruns', 'warning', 'Engine overruns: 3 (+3)');
    m.raise('link', 'critical', 'Connection lost');
    m.raise('observer-pid', 'warning', 'Observer estimate out of range');
    m.raise('loc-asmc', 'critical', 'loss of control (asmc)');
    expect(m.active.map((a) => a.key)).toEqual(['loc-asmc', 'observer-pid', 'link', 'overruns']);
    expect(alertCategory('sat-2')).toBe('control');
    expect(alertCategory('dropped')).toBe('engine');
  });
  it('collapses repeated engine warnings into one line with a count', () => {
    const m = new AlertManager();
    m.raise('overruns', 'warning', 'Engine overruns: 3 (+3)');
    m.raise('overruns', 'warning', 'Engine overruns: 5 (+2)');
    m.raise('overruns', 'warning', 'Engine overruns: 9 (+4)');
    expect(m.active).toHaveLength(1);
    expect(m.active[0]).toMatchObject({ message: 'Engine overruns: 9 (+4)', count: 3 });
    m.note('info', 'Engine late ticks: 60', 1, 'late-ticks');
    m.note('info', 'Setpoint applied', 2);
    m.note('info', 'Engine late ticks: 120', 3, 'late-ticks');
    m.note('info', 'Engine late ticks: 180', 4, 'late-ticks');
    const late = m.history.filter((a) => a.message.startsWith('Engine late ticks'));
    expect(late).toHaveLength(1);
    expect(late[0]).toMatchObject({ message: 'Engine late ticks: 180', count: 3 });
    expect(m.history[0]).toBe(late[0]); // the newest on top
    expect(m.history.filter((a) => a.message === 'Setpoint applied')).toHaveLength(1);
  });
});
