import { describe, expect, it } from 'vitest';
import openapi from '../../docs/openapi.json';
import { filterEvents, type LoggedEvent } from '../src/panels/events';
import { gainRanges, outOfRange, rangeLabel } from '../src/panels/gains';

describe('gain ranges from the OpenAPI document', () => {
  const r = gainRanges(openapi);
  it('finds every gain of GainsBody with its bound', () => {
    for (const k of ['k1', 'm1', 'm2', 'a', 'b', 'lambda', 'eta_plus_gamma', 'Delta', 'tau_max']) expect(r[k], k).toBeDefined();
    expect(rangeLabel(r.k1)).toBe('> 0');
    expect(r.tau_max.unit).toEqual({ depth: 'N', heading: 'N*m' });
  });
  it('refuses what the server would', () => {
    expect(outOfRange(0, r.k1)).toBe('must be > 0');
    expect(outOfRange(-1, r.k1)).toBe('must be > 0');
    expect(outOfRange(1.5, r.k1)).toBe('');
    expect(outOfRange(5, { min: 0, max: 2 })).toBe('must be ≤ 2');
    expect(rangeLabel({ min: 0, max: 2 })).toBe('≥ 0, ≤ 2');
    expect(gainRanges(null)).toEqual({});
  });
});

describe('event log filter', () => {
  const ev: LoggedEvent[] = [
    { seq: 1, command: 'setpoints', ok: true, sim_time: 1, params: { depth: 2 } },
    { seq: 2, command: 'setpoints', ok: false, sim_time: 2, params: { depth: 1000 }, message: 'depth: Input should be less than or equal to 300' },
    { seq: 3, command: 'controller', ok: true, sim_time: 3, params: { channel: 'depth', mode: 'pid' } },
  ];
  it('filters by outcome and by text in the command, its values and its message', () => {
    expect(filterEvents(ev, '', 'all')).toHaveLength(3);
    expect(filterEvents(ev, '', 'rejected').map((e) => e.seq)).toEqual([2]);
    expect(filterEvents(ev, '', 'ok').map((e) => e.seq)).toEqual([1, 3]);
    expect(filterEvents(ev, 'PID', 'all').map((e) => e.seq)).toEqual([3]);
    expect(filterEvents(ev, '300', 'all').map((e) => e.seq)).toEqual([2]);
    expect(filterEvents(ev, 'setpoints', 'ok').map((e) => e.seq)).toEqual([1]);
  });
});

describe('alert thresholds ranges', () => {
  it('come from the AlertsBody schema', async () => {
    const { schemaRanges } = await import('../src/panels/gains');
    const r = schemaRanges(openapi, 'AlertsBody');
    expect(Object.keys(r)).toEqual(expect.arrayContaining(['depth_error_m', 'heading_error_deg', 'surfaced_m', 'raise_after_s', 'clear_fraction']));
    // the bounds are AlertThresholds' own (the body's fields are its fields made optional)
    expect(outOfRange(2000, r.depth_error_m)).not.toBe('');
    expect(outOfRange(0.5, r.depth_error_m)).toBe('');
  });

  it('are labelled with readable names and units, not raw API keys (the schema titles and units)', async () => {
    const { schemaRanges } = await import('../src/panels/gains');
    const { thresholdLabel } = await import('../src/panels/thresholds');
    const r = schemaRanges(openapi, 'AlertsBody');
    const labels = Object.keys(r).map((k) => thresholdLabel(k, r[k]));
    expect(labels).toEqual(['depth error (m)', 'heading error (°)', 'pitch (°)', 'roll (°)', 'hull out of the water (m)', 'raise after (s)', 'clear after (s)', 'clear level']);
    expect(thresholdLabel('depth_error_m', undefined)).toBe('depth_error_m'); // before the schema arrives: the key
  });
});
