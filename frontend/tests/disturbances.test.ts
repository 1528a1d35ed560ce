import { describe, expect, it } from 'vitest';
import { bodyFromForm, describeBody, fieldsFor, isLarge, KINDS, PAPER_K, PRESETS } from '../src/disturbances';

describe('disturbance presets', () => {
  it("include the paper's k(t) on Z and on M for 20 s", () => {
    expect(PAPER_K).toBe('5*sin(0.1*t) + 6*cos(0.3*t)');
    const z = PRESETS.find((p) => p.id === 'paper-z')!.body;
    expect(z).toEqual({ kind: 'time_function', expression: PAPER_K, axis: 'Z', frame: 'body', t_off: 20 });
    expect(PRESETS.find((p) => p.id === 'paper-m')!.body).toMatchObject({ axis: 'M', t_off: 20 });
  });
  it('cover water jet, current and waves', () => {
    const kinds = new Set(PRESETS.map((p) => p.body.kind));
    for (const k of ['water_jet', 'current', 'wave', 'time_function']) expect(kinds.has(k as never)).toBe(true);
  });
  it('mark large ones for confirmation', () => {
    expect(isLarge(PRESETS.find((p) => p.id === 'kick')!.body)).toMatch(/120/);
    expect(isLarge(PRESETS.find((p) => p.id === 'paper-z')!.body)).toBeNull();
    expect(isLarge({ kind: 'water_jet', direction: [1, 0, 0], speed: 4, duration: 1 })).toMatch(/4 m\/s/);
    expect(isLarge({ kind: 'current', mean: [1, 1, 0] })).toMatch(/1\.41/);
    expect(isLarge({ kind: 'step', axis: 'Z', magnitude: -80 })).toMatch(/80/);
  });
});

describe('custom form', () => {
  it('has fields for every kind plus id, t_on, t_off', () => {
    for (const k of Object.keys(KINDS)) {
      const names = fieldsFor(k).map((f) => f.name);
      expect(names).toEqual(expect.arrayContaining(['id', 't_on', 't_off']));
    }
  });
  it('builds typed bodies and leaves empty fields to the server defaults', () => {
    expect(bodyFromForm('time_function', { expression: ' 2*t ', axis: 'M', frame: 'body', id: '', t_on: '0', t_off: '' })).toEqual({
      kind: 'time_function', expression: '2*t', axis: 'M', frame: 'body', t_on: 0,
    }); // prettier-ignore
    expect(bodyFromForm('water_jet', { direction: '1, 0.3 0', speed: '0.6', duration: '8', period: '', jitter: '0.2' })).toEqual({
      kind: 'water_jet', direction: [1, 0.3, 0], speed: 0.6, duration: 8, jitter: 0.2,
    }); // prettier-ignore
    expect(bodyFromForm('wave', { axes: 'x, z', start_stationary: 'true' })).toEqual({ kind: 'wave', axes: ['X', 'Z'] });
    expect(bodyFromForm('current', { mean: '0.1,0,0', start_stationary: 'true' })).toEqual({
      kind: 'current', mean: [0.1, 0, 0], start_stationary: true,
    }); // prettier-ignore
  });
  it('does not second-guess the server on bad numbers (NaN goes out and is rejected there)', () => {
    const b = bodyFromForm('step', { axis: 'Z', magnitude: 'lots' }) as unknown as { magnitude: number };
    expect(Number.isNaN(b.magnitude)).toBe(true);
  });
  it('describes bodies', () => {
    expect(describeBody({ kind: 'time_function', expression: PAPER_K, axis: 'Z' })).toBe(`${PAPER_K} on Z`);
    expect(describeBody({ kind: 'current', mean: [0.3, 0, 0] })).toMatch(/current/);
  });
});
