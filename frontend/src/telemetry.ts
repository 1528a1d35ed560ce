// Telemetry decoding per docs/api.md ("Telemetry websocket /ws/telemetry").
// JSON frames carry a per-plant `channels` map; binary frames carry f64 values in the hello's
// channel order. Both decode into the same `Frame` shape, whose per-plant values are
// Float64Arrays in the hello's channel order (missing channels are NaN).

import type { components } from './api/schema';

export const SCHEMA = 'uvms-telemetry/1';
export const BINARY_MAGIC = 'UVT1';
export const BINARY_HEADER_BYTES = 28;

export interface Modes {
  depth: string;
  heading: string;
}

export interface Hello {
  type: 'hello';
  schema: string;
  channels: string[];
  rate_hz: number;
  encoding: 'json' | 'binary';
}

/** The real-time loop's health, as in GET /healthz's and every JSON frame (generated type). */
export type Health = Partial<components['schemas']['Health']>;

/** A disturbance as frames and the state list it (generated type). */
export type DisturbanceInfo = components['schemas']['DisturbanceSummary'];

export interface PlantFrame {
  label: string;
  modes: Modes;
  values: Float64Array;
}

export interface Frame {
  seq: number;
  sim_time: number;
  wall_time: number;
  running: boolean;
  compare: boolean;
  time_scale: number | null | undefined;
  health: Health | undefined;
  plants: PlantFrame[];
  /** undefined when the frame does not carry the list (binary frames). */
  disturbances: DisturbanceInfo[] | undefined;
}

/** Body of GET /api/state, also sent as `{"type": "state", ...}` on the socket (generated type). */
export type SessionState = components['schemas']['State'];

export class DecodeError extends Error {}

export function parseHello(msg: unknown): Hello {
  const m = msg as Partial<Hello>;
  if (!m || m.type !== 'hello') throw new DecodeError('not a hello message');
  if (!Array.isArray(m.channels) || m.channels.some((c) => typeof c !== 'string'))
    throw new DecodeError('hello without a channel list');
  return {
    type: 'hello',
    schema: String(m.schema ?? ''),
    channels: m.channels.slice(),
    rate_hz: Number(m.rate_hz ?? 0),
    encoding: m.encoding === 'binary' ? 'binary' : 'json',
  };
}

const MODE_FALLBACK: Modes = { depth: '?', heading: '?' };

/**
 * Decodes frames for one hello. Reuses one Float64Array per plant slot so that a steady
 * stream does not allocate value arrays per frame; a returned Frame is valid until the next
 * decode call (copy what you keep, the ring buffers do).
 */
export class TelemetryDecoder {
  readonly channels: string[];
  readonly index: Map<string, number>;
  private scratch: Float64Array[] = [];
  /** Labels and modes for binary frames, from the latest `state` message. */
  private plantLabels: string[] = [];
  private modes: Modes = MODE_FALLBACK;
  private plantModes: Record<string, Modes> = {};

  constructor(hello: Hello) {
    this.channels = hello.channels;
    this.index = new Map(hello.channels.map((c, i) => [c, i]));
  }

  /** Remember labels and modes for binary frames (from a `state` message or GET /api/state). */
  setState(state: Partial<Pick<SessionState, 'plants' | 'modes' | 'plant_modes'>>): void {
    if (Array.isArray(state.plants)) this.plantLabels = state.plants.map(String);
    if (state.plant_modes && typeof state.plant_modes === 'object')
      this.plantModes = Object.fromEntries(Object.entries(state.plant_modes).map(([k, m]) => [k, { depth: String(m.depth), heading: String(m.heading) }]));
    if (state.modes) this.modes = { depth: String(state.modes.depth), heading: String(state.modes.heading) };
  }

  private slot(i: number): Float64Array {
    let a = this.scratch[i];
    if (!a) {
      a = new Float64Array(this.channels.length);
      this.scratch[i] = a;
    }
    return a;
  }

  decodeJson(msg: unknown): Frame {
    const m = msg as Record<string, unknown>;
    if (!m || m.type !== 'telemetry') throw new DecodeError('not a telemetry frame');
    const plantsIn = m.plants;
    if (!Array.isArray(plantsIn)) throw new DecodeError('telemetry frame without plants');
    const plants: PlantFrame[] = [];
    for (let p = 0; p < plantsIn.length; p++) {
      const pin = plantsIn[p] as { label?: unknown; modes?: Modes; channels?: Record<string, unknown> };
      const values = this.slot(p);
      const ch = pin.channels ?? {};
      for (let i = 0; i < this.channels.length; i++) {
        const v = ch[this.channels[i]];
        values[i] = typeof v === 'number' ? v : v == null ? NaN : Number(v);
      }
      const modes = pin.modes
        ? { depth: String(pin.modes.depth), heading: String(pin.modes.heading) }
        : this.modes;
      plants.push({ label: String(pin.label ?? this.plantLabels[p] ?? `plant ${p + 1}`), modes, values });
    }
    return {
      seq: Number(m.seq ?? 0),
      sim_time: Number(m.sim_time ?? NaN),
      wall_time: Number(m.wall_time ?? NaN),
      running: Boolean(m.running),
      compare: Boolean(m.compare),
      time_scale: m.time_scale as number | null | undefined,
      health: m.health as Health | undefined,
      plants,
      disturbances: Array.isArray(m.disturbances) ? (m.disturbances as DisturbanceInfo[]) : undefined,
    };
  }

  decodeBinary(buf: ArrayBuffer): Frame {
    if (buf.byteLength < BINARY_HEADER_BYTES) throw new DecodeError(`binary frame too short (${buf.byteLength} bytes)`);
    const dv = new DataView(buf);
    const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
    if (magic !== BINARY_MAGIC) throw new DecodeError(`bad magic ${JSON.stringify(magic)}`);
    const seq = dv.getUint32(4, true);
    const simTime = dv.getFloat64(8, true);
    const wallTime = dv.getFloat64(16, true);
    const nPlants = dv.getUint8(24);
    const flags = dv.getUint8(25);
    const nChannels = dv.getUint16(26, true);
    const need = BINARY_HEADER_BYTES + nPlants * nChannels * 8;
    if (buf.byteLength < need) throw new DecodeError(`binary frame truncated: ${buf.byteLength} < ${need} bytes`);
    if (nChannels !== this.channels.length)
      throw new DecodeError(`binary frame has ${nChannels} channels, hello had ${this.channels.length}`);
    const plants: PlantFrame[] = [];
    let off = BINARY_HEADER_BYTES;
    for (let p = 0; p < nPlants; p++) {
      const values = this.slot(p);
      for (let i = 0; i < nChannels; i++, off += 8) values[i] = dv.getFloat64(off, true);
      const label = this.plantLabels[p] ?? `plant ${p + 1}`;
      // The state's per-plant modes; in compare mode each plant is named for the controller it runs on both channels.
      const modes = this.plantModes[label] ?? (nPlants > 1 ? { depth: label, heading: label } : this.modes);
      plants.push({ label, modes, values });
    }
    return {
      seq,
      sim_time: simTime,
      wall_time: wallTime,
      running: (flags & 1) !== 0,
      compare: (flags & 2) !== 0,
      time_scale: undefined,
      health: undefined,
      plants,
      disturbances: undefined,
    };
  }
}

/** Build a binary frame (tests and tools). */
export function encodeBinary(
  seq: number,
  simTime: number,
  wallTime: number,
  flags: { running: boolean; compare: boolean },
  plants: ArrayLike<number>[],
  nChannels: number,
): ArrayBuffer {
  const buf = new ArrayBuffer(BINARY_HEADER_BYTES + plants.length * nChannels * 8);
  const dv = new DataView(buf);
  for (let i = 0; i < 4; i++) dv.setUint8(i, BINARY_MAGIC.charCodeAt(i));
  dv.setUint32(4, seq, true);
  dv.setFloat64(8, simTime, true);
  dv.setFloat64(16, wallTime, true);
  dv.setUint8(24, plants.length);
  dv.setUint8(25, (flags.running ? 1 : 0) | (flags.compare ? 2 : 0));
  dv.setUint16(26, nChannels, true);
  let off = BINARY_HEADER_BYTES;
  for (const p of plants) for (let i = 0; i < nChannels; i++, off += 8) dv.setFloat64(off, p[i], true);
  return buf;
}
