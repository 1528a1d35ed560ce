import { describe, expect, it } from 'vitest';
import { checkDisturbance, kindOf, parseCapabilities, rangeText } from '../src/capabilities';
import { bodyFromForm, FormError, describeBody, formFields, isLarge, PAPER_K, PRESETS, presetProblems } from '../src/disturbances';
import fixture from './capabilities.fixture.json';

const caps = parseCapabilities(fixture);
const kind = (k: string) => kindOf(caps, k)!;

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
  it("every preset is within the server's ranges (capabilities)", () => {
    for (const p of PRESETS) expect(presetProblems(p, caps), p.id).toEqual([]);
  });
  it('a preset outside a range, of an unknown kind or with a bad choice is refused, naming the field', () => {
    const kick = { ...PRESETS.find((p) => p.id === 'kick')!, body: { kind: 'pulse', axis: 'Z', magnitude: 900, duration: 2 } as never };
    expect(presetProblems(kick, caps)).toEqual(['magnitude: 900 is above 500']);
    expect(checkDisturbance({ kind: 'tsunami' }, caps)).toEqual(['unknown disturbance kind "tsunami"']);
    expect(checkDisturbance({ kind: 'step', axis: 'W', magnitude: 1 }, caps)).toEqual(['axis: "W" is not one of X, Y, Z, K, M, N']);
    expect(checkDisturbance({ kind: 'step', magnitude: 1, colour: 'red' }, caps)).toEqual(['colour: not a field of step', 'axis: required']);
    expect(checkDisturbance({ kind: 'current', mean: [0.1, 0] }, caps)).toEqual(['mean: 2 items, 3 expected']);
    expect(checkDisturbance({ kind: 'current', mean: [9, 0, 0] }, caps)).toEqual(['mean: 9 is above 5']);
    expect(checkDisturbance({ kind: 'wave', axes: 'X' }, caps)).toEqual(['axes: a list expected']);
  });
});

describe('custom form from the capabilities', () => {
  it("has the kind's fields first, then id, t_on, t_off, with the server's defaults", () => {
    const f = formFields(kind('pulse'));
    expect(f.map((x) => x.field.name)).toEqual(['duration', 'rise_time', 'period', 'axis', 'magnitude', 'frame', 'id', 't_on', 't_off']);
    const v = Object.fromEntries(f.map((x) => [x.field.name, x.value]));
    expect(v).toMatchObject({ rise_time: '0.2', frame: 'body', t_on: '0', t_off: '', period: '' });
    // required fields without a server default start from the page's suggestions
    expect(v).toMatchObject({ axis: 'Z', magnitude: '20', duration: '5' });
    expect(Object.fromEntries(formFields(kind('wave')).map((x) => [x.field.name, x.value])).axes).toBe('X, Y, Z');
    expect(Object.fromEntries(formFields(kind('water_jet')).map((x) => [x.field.name, x.value])).direction).toBe('1, 0, 0');
  });
  it('shows ranges and units', () => {
    const mag = kind('step').fields.find((f) => f.name === 'magnitude')!;
    expect(rangeText(mag)).toBe('-500 … 500 N or N·m');
    expect(rangeText(kind('step').fields.find((f) => f.name === 't_on')!)).toBe('≥ 0 s');
  });
  it('builds typed bodies and leaves empty fields to the server defaults', () => {
    expect(() => bodyFromForm(kind('time_function'), { expression: 't', axis: 'M', t_on: 'soon' })).toThrow(FormError);
    expect(() => bodyFromForm(kind('time_function'), { expression: 't', axis: 'M', t_on: 'soon' })).toThrow('t_on: "soon" is not a number');
    expect(() => bodyFromForm(kind('time_function'), { expression: 't', axis: 'M', t_on: '2,5' })).toThrow(/comma/);
    expect(bodyFromForm(kind('time_function'), { expression: ' 2*t ', axis: 'M', frame: 'body', id: '', t_on: '0', t_off: '' })).toEqual({
      kind: 'time_function', expression: '2*t', axis: 'M', frame: 'body', t_on: 0,
    }); // prettier-ignore
    expect(bodyFromForm(kind('water_jet'), { direction: '1, 0.3 0', speed: '0.6', duration: '8', period: '', jitter: '0.2' })).toEqual({
      kind: 'water_jet', direction: [1, 0.3, 0], speed: 0.6, duration: 8, jitter: 0.2,
    }); // prettier-ignore
    expect(bodyFromForm(kind('wave'), { axes: 'x, z', start_stationary: 'true' })).toEqual({ kind: 'wave', axes: ['X', 'Z'] });
    expect(bodyFromForm(kind('current'), { mean: '0.1,0,0', start_stationary: 'true' })).toEqual({
      kind: 'current', mean: [0.1, 0, 0], start_stationary: true,
    }); // prettier-ignore
  });
  it('refuses a number field that does not read as a number, naming it (NaN used to go out as null: "(got None)")', () => {
    expect(() => bodyFromForm(kind('step'), { axis: 'Z', magnitude: 'lots' })).toThrow('magnitude: "lots" is not a number');
    expect(() => bodyFromForm(kind('water_jet'), { direction: '1 x 0', speed: '0.6', duration: '8' })).toThrow('direction: "x" is not a number');
  });
  it('describes bodies', () => {
    expect(describeBody({ kind: 'time_function', expression: PAPER_K, axis: 'Z' })).toBe(`${PAPER_K} on Z`);
    expect(describeBody({ kind: 'current', mean: [0.3, 0, 0] })).toMatch(/current/);
  });
});
