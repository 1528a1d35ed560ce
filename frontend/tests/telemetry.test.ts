import { describe, expect, it } from 'vitest';
import { BINARY_HEADER_BYTES, DecodeError, encodeBinary, parseHello, TelemetryDecoder } from '../src/telemetry';
import { SIGNAL_NAMES } from '../src/generated/signals';

// the hello channel list: the server's signal catalogue, generated (not a copy)
const NAMES: string[] = [...SIGNAL_NAMES];

const hello = parseHello({ type: 'hello', schema: 'uvms-telemetry/1', channels: NAMES, rate_hz: 50, encoding: 'json' });

function jsonFrame(seq: number, t: number, plants: { label: string; channels: Record<string, number> }[]) {
  return {
    type: 'telemetry', schema: 'uvms-telemetry/1', seq, sim_time: t, wall_time: 1765600000.123, running: true,
    time_scale: 1.0, compare: plants.length > 1,
    health: { tick_p50_us: 48, tick_p99_us: 160, overruns: 0, late_ticks: 0, real_time_factor: 1, clients: 2, dropped_frames: 3 },
    plants: plants.map((p) => ({ label: p.label, modes: { depth: p.label, heading: p.label }, channels: p.channels })),
    disturbances: [{ id: 'jet-1', kind: 'water_jet', remaining_s: 3.2, active: true }],
  }; // prettier-ignore
}

describe('hello', () => {
  it('parses the documented hello', () => {
    expect(hello.channels).toEqual(NAMES);
    expect(hello.rate_hz).toBe(50);
    expect(hello.encoding).toBe('json');
    expect(parseHello({ type: 'hello', channels: ['t_s'], encoding: 'binary' }).encoding).toBe('binary');
  });
  it('rejects other messages', () => {
    expect(() => parseHello({ type: 'telemetry' })).toThrow(DecodeError);
    expect(() => parseHello({ type: 'hello', channels: [1, 2] })).toThrow(/channel list/);
  });
});

describe('JSON frames', () => {
  it('maps the channels map onto the hello order, missing channels NaN', () => {
    const d = new TelemetryDecoder(hello);
    const f = d.decodeJson(jsonFrame(7, 12.34, [{ label: 'ndo-asmc', channels: { t_s: 12.34, depth_m: 1.002, k_hat_depth_N: -3.5 } }]));
    expect(f.seq).toBe(7);
    expect(f.sim_time).toBeCloseTo(12.34);
    expect(f.running).toBe(true);
    expect(f.compare).toBe(false);
    expect(f.time_scale).toBe(1);
    expect(f.health?.dropped_frames).toBe(3);
    expect(f.disturbances).toEqual([{ id: 'jet-1', kind: 'water_jet', remaining_s: 3.2, active: true }]);
    expect(f.plants).toHaveLength(1);
    const p = f.plants[0];
    expect(p.label).toBe('ndo-asmc');
    expect(p.modes).toEqual({ depth: 'ndo-asmc', heading: 'ndo-asmc' });
    expect(p.values).toBeInstanceOf(Float64Array);
    expect(p.values.length).toBe(NAMES.length);
    expect(p.values[NAMES.indexOf('depth_m')]).toBe(1.002);
    expect(p.values[NAMES.indexOf('k_hat_depth_N')]).toBe(-3.5);
    expect(Number.isNaN(p.values[NAMES.indexOf('heading_deg')])).toBe(true);
  });

  it('decodes three plants in compare mode', () => {
    const d = new TelemetryDecoder(hello);
    const f = d.decodeJson(
      jsonFrame(1, 1, ['pid', 'asmc', 'ndo-asmc'].map((label, i) => ({ label, channels: { depth_m: i + 1 } }))),
    );
    expect(f.compare).toBe(true);
    expect(f.plants.map((p) => p.label)).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(f.plants.map((p) => p.values[1])).toEqual([1, 2, 3]);
  });

  it('reuses its value arrays (no per-frame allocation of value buffers)', () => {
    const d = new TelemetryDecoder(hello);
    const a = d.decodeJson(jsonFrame(1, 1, [{ label: 'pid', channels: { depth_m: 1 } }])).plants[0].values;
    const b = d.decodeJson(jsonFrame(2, 2, [{ label: 'pid', channels: { depth_m: 2 } }])).plants[0].values;
    expect(b).toBe(a);
    expect(b[1]).toBe(2);
  });

  it('rejects frames that are not telemetry', () => {
    const d = new TelemetryDecoder(hello);
    expect(() => d.decodeJson({ type: 'state' })).toThrow(DecodeError);
    expect(() => d.decodeJson({ type: 'telemetry' })).toThrow(/plants/);
  });
});

/** A binary frame written byte by byte from the layout in docs/api.md (independent of encodeBinary). */
function handBinary(values: number[][], seq: number, t: number, wall: number, flags: number): ArrayBuffer {
  const n = values[0]?.length ?? 0;
  const buf = new ArrayBuffer(4 + 4 + 8 + 8 + 1 + 1 + 2 + values.length * n * 8);
  const dv = new DataView(buf);
  'UVT1'.split('').forEach((c, i) => dv.setUint8(i, c.charCodeAt(0)));
  dv.setUint32(4, seq, true);
  dv.setFloat64(8, t, true);
  dv.setFloat64(16, wall, true);
  dv.setUint8(24, values.length);
  dv.setUint8(25, flags);
  dv.setUint16(26, n, true);
  let off = 28;
  for (const row of values) for (const v of row) (dv.setFloat64(off, v, true), (off += 8));
  return buf;
}

describe('binary frames', () => {
  const n = NAMES.length;
  const row = (base: number) => Array.from({ length: n }, (_, i) => base + i / 8);

  it('has a 28-byte header', () => {
    expect(BINARY_HEADER_BYTES).toBe(28);
    expect(handBinary([row(0)], 0, 0, 0, 0).byteLength).toBe(28 + n * 8);
  });

  it('decodes the documented little-endian layout', () => {
    const d = new TelemetryDecoder({ ...hello, encoding: 'binary' });
    d.setState({ plants: ['ndo-asmc'], modes: { depth: 'pid', heading: 'asmc' } });
    const f = d.decodeBinary(handBinary([row(100)], 0xfffffffe, 12.5, 1765600000.125, 0b01));
    expect(f.seq).toBe(0xfffffffe);
    expect(f.sim_time).toBe(12.5);
    expect(f.wall_time).toBe(1765600000.125);
    expect(f.running).toBe(true);
    expect(f.compare).toBe(false);
    expect(f.disturbances).toBeUndefined();
    expect(f.plants[0].label).toBe('ndo-asmc');
    expect(f.plants[0].modes).toEqual({ depth: 'pid', heading: 'asmc' });
    expect(Array.from(f.plants[0].values)).toEqual(row(100));
  });

  it('decodes compare frames (flags bit 1) with labels from the state message', () => {
    const d = new TelemetryDecoder(hello);
    d.setState({ plants: ['pid', 'asmc', 'ndo-asmc'], modes: { depth: 'ndo-asmc', heading: 'ndo-asmc' } });
    const f = d.decodeBinary(handBinary([row(1), row(2), row(3)], 5, 1, 2, 0b10));
    expect(f.running).toBe(false);
    expect(f.compare).toBe(true);
    expect(f.plants.map((p) => p.label)).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(f.plants.map((p) => p.modes.depth)).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(f.plants[2].values[0]).toBe(3);
  });

  it('uses per-plant modes when the state carries them', () => {
    const d = new TelemetryDecoder(hello);
    d.setState({ plants: ['x'], modes: { depth: 'pid', heading: 'pid' }, plant_modes: { x: { depth: 'asmc', heading: 'pid' } } });
    expect(d.decodeBinary(handBinary([row(0)], 1, 0, 0, 1)).plants[0].modes).toEqual({ depth: 'asmc', heading: 'pid' });
  });

  it('round-trips through encodeBinary', () => {
    const d = new TelemetryDecoder(hello);
    const buf = encodeBinary(9, 3.25, 4.5, { running: true, compare: true }, [row(7), row(8)], n);
    expect(new Uint8Array(buf)).toEqual(new Uint8Array(handBinary([row(7), row(8)], 9, 3.25, 4.5, 3)));
    const f = d.decodeBinary(buf);
    expect(f.plants[1].values[n - 1]).toBe(row(8)[n - 1]);
  });

  it('rejects bad magic, truncation and a channel count that does not match the hello', () => {
    const d = new TelemetryDecoder(hello);
    const good = handBinary([row(0)], 1, 0, 0, 1);
    const bad = good.slice(0);
    new DataView(bad).setUint8(0, 'X'.charCodeAt(0));
    expect(() => d.decodeBinary(bad)).toThrow(/magic/);
    expect(() => d.decodeBinary(good.slice(0, good.byteLength - 8))).toThrow(/truncated/);
    expect(() => d.decodeBinary(good.slice(0, 10))).toThrow(/too short/);
    expect(() => d.decodeBinary(handBinary([[1, 2, 3]], 1, 0, 0, 0))).toThrow(/channels/);
  });
});
