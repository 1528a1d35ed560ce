import { describe, expect, it } from 'vitest';
import { lowerBound, MirrorRing, TelemetryStore } from '../src/ring';

describe('MirrorRing', () => {
  it('keeps the newest `capacity` samples in order', () => {
    const r = new MirrorRing(4);
    expect(r.length).toBe(0);
    expect(Number.isNaN(r.last())).toBe(true);
    for (let i = 1; i <= 3; i++) r.push(i);
    expect(r.toArray()).toEqual([1, 2, 3]);
    for (let i = 4; i <= 10; i++) r.push(i);
    expect(r.length).toBe(4);
    expect(r.toArray()).toEqual([7, 8, 9, 10]);
    expect(r.get(0)).toBe(7);
    expect(r.get(-1)).toBe(10);
    expect(r.last()).toBe(10);
    expect(Number.isNaN(r.get(4))).toBe(true);
  });

  it('gives contiguous views into one preallocated buffer at every wrap position', () => {
    const cap = 5;
    const r = new MirrorRing(cap);
    const buffer = r.data.buffer;
    for (let i = 0; i < 23; i++) {
      r.push(i);
      const v = r.view();
      expect(v.buffer).toBe(buffer); // a view, never a copy
      const n = Math.min(i + 1, cap);
      expect(Array.from(v)).toEqual(Array.from({ length: n }, (_, k) => i - n + 1 + k));
      expect(Array.from(r.view(1, 3))).toEqual(Array.from(v.subarray(1, 3)));
    }
    expect(r.data.length).toBe(2 * cap);
  });

  it('clamps view bounds and clears', () => {
    const r = new MirrorRing(3);
    [1, 2, 3].forEach((v) => r.push(v));
    expect(Array.from(r.view(-5, 99))).toEqual([1, 2, 3]);
    expect(r.view(2, 1).length).toBe(0);
    r.clear();
    expect(r.length).toBe(0);
    r.push(9);
    expect(r.toArray()).toEqual([9]);
  });

  it('rejects a bad capacity', () => {
    expect(() => new MirrorRing(0)).toThrow(RangeError);
    expect(() => new MirrorRing(2.5)).toThrow(RangeError);
  });

  it('lowerBound finds the first sample >= x', () => {
    const r = new MirrorRing(8);
    for (let i = 0; i < 12; i++) r.push(i * 0.5); // keeps 2.0 .. 5.5
    expect(lowerBound(r, -1)).toBe(0);
    expect(lowerBound(r, 2)).toBe(0);
    expect(lowerBound(r, 3.2)).toBe(3); // 3.5
    expect(lowerBound(r, 5.5)).toBe(7);
    expect(lowerBound(r, 6)).toBe(8);
  });
});

describe('TelemetryStore', () => {
  const source = ['t_s', 'depth_m', 'heading_deg', 'sat_1'];

  it('stores selected channels per plant on a shared time axis', () => {
    const s = new TelemetryStore(['depth_m', 'sat_1', 'missing'], 100, 3);
    s.bindSource(source);
    s.push(0.02, [Float64Array.of(0.02, 1.5, 10, 0)]);
    s.push(0.04, [Float64Array.of(0.04, 1.6, 11, 1)]);
    expect(s.length).toBe(2);
    expect(s.plantCount).toBe(1);
    expect(s.ring(0, 'depth_m').toArray()).toEqual([1.5, 1.6]);
    expect(s.ring(0, 'sat_1').toArray()).toEqual([0, 1]);
    expect(Number.isNaN(s.ring(0, 'missing').last())).toBe(true);
    expect(s.has('heading_deg')).toBe(false);
    expect(() => s.ring(0, 'heading_deg')).toThrow(/not stored/);
  });

  it('clears when time runs backwards (reset) or the number of plants changes (compare)', () => {
    const s = new TelemetryStore(['depth_m'], 10, 3);
    s.bindSource(source);
    const g0 = s.generation;
    expect(s.push(5, [Float64Array.of(5, 1, 0, 0)])).toBe(true); // first sample sets the layout
    expect(s.push(6, [Float64Array.of(6, 2, 0, 0)])).toBe(false);
    expect(s.push(0, [Float64Array.of(0, 3, 0, 0)])).toBe(true);
    expect(s.length).toBe(1);
    const three = [Float64Array.of(0, 1, 0, 0), Float64Array.of(0, 2, 0, 0), Float64Array.of(0, 3, 0, 0)];
    expect(s.push(0.02, three)).toBe(true);
    expect(s.plantCount).toBe(3);
    expect(s.ring(2, 'depth_m').last()).toBe(3);
    expect(s.generation).toBeGreaterThan(g0);
  });

  it('never grows: memory is fixed after construction', () => {
    const s = new TelemetryStore(['depth_m', 'heading_deg'], 50, 3);
    s.bindSource(source);
    const buffers = [s.time.data.buffer, ...s.series.flat().map((r) => r.data.buffer)];
    for (let i = 0; i < 1000; i++) s.push(i * 0.02, [Float64Array.of(i, i, i, 0)]);
    expect(s.length).toBe(50);
    expect([s.time.data.buffer, ...s.series.flat().map((r) => r.data.buffer)]).toEqual(buffers);
    expect(s.time.data.length).toBe(100);
  });

  it('windowRange selects [tEnd - window, tEnd]', () => {
    const s = new TelemetryStore(['depth_m'], 1000, 1);
    s.bindSource(source);
    for (let i = 0; i <= 100; i++) s.push(i * 0.1, [Float64Array.of(0, i, 0, 0)]);
    const [i0, i1] = s.windowRange(10, 2);
    expect(s.time.get(i0)).toBeCloseTo(8);
    expect(i1).toBe(101);
    const [j0, j1] = s.windowRange(5, 1);
    expect(s.time.get(j0)).toBeCloseTo(4);
    expect(s.time.get(j1 - 1)).toBeCloseTo(5);
  });
});
