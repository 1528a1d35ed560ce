import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { backoffDelay, DEFAULT_BACKOFF, TelemetryConnection, telemetryUrl } from '../src/connection';
import { encodeBinary } from '../src/telemetry';

class FakeWs {
  static all: FakeWs[] = [];
  readyState = 0;
  binaryType = 'blob';
  sent: string[] = [];
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: (() => void) | null = null;
  onerror: (() => void) | null = null;
  constructor(public url: string) {
    FakeWs.all.push(this);
  }
  send(s: string) {
    this.sent.push(s);
  }
  close() {
    this.readyState = 3;
    this.onclose?.();
  }
  recv(data: unknown) {
    this.readyState = 1;
    this.onmessage?.({ data: typeof data === 'string' || data instanceof ArrayBuffer ? data : JSON.stringify(data) });
  }
}

const CH = ['t_s', 'depth_m'];
const helloMsg = { type: 'hello', schema: 'uvms-telemetry/1', channels: CH, rate_hz: 50, encoding: 'json' };
const tele = (seq: number, t: number) => ({
  type: 'telemetry', seq, sim_time: t, wall_time: 0, running: true, compare: false, health: { dropped_frames: 4 },
  plants: [{ label: 'pid', modes: { depth: 'pid', heading: 'pid' }, channels: { t_s: t, depth_m: 1 } }],
}); // prettier-ignore

describe('backoff', () => {
  it('doubles from 0.5 s up to 10 s, with bounded jitter', () => {
    const mid = () => 0.5;
    expect([1, 2, 3, 4, 5, 6, 7].map((n) => backoffDelay(n, DEFAULT_BACKOFF, mid))).toEqual([500, 1000, 2000, 4000, 8000, 10000, 10000]);
    expect(backoffDelay(1, DEFAULT_BACKOFF, () => 0)).toBe(400);
    expect(backoffDelay(1, DEFAULT_BACKOFF, () => 1)).toBe(600);
  });
  it('builds the socket URL', () => {
    expect(telemetryUrl({ protocol: 'http:', host: 'h:8000' }, 'json')).toBe('ws://h:8000/ws/telemetry?encoding=json');
    expect(telemetryUrl({ protocol: 'https:', host: 'h' }, 'binary', 10)).toBe('wss://h/ws/telemetry?encoding=binary&rate=10');
  });
});

describe('TelemetryConnection', () => {
  beforeEach(() => {
    FakeWs.all = [];
    vi.useFakeTimers();
  });
  afterEach(() => vi.useRealTimers());

  it('hands a recording message (recording stopped by itself) to the page', () => {
    const seen: { enabled: boolean; error: string | null }[] = [];
    const c = new TelemetryConnection(() => 'ws://x/ws/telemetry', { onRecording: (m) => seen.push(m) }, FakeWs as never, DEFAULT_BACKOFF);
    c.start();
    FakeWs.all[0].recv(helloMsg);
    FakeWs.all[0].recv({ type: 'recording', enabled: false, error: 'recording stopped: No space left on device' });
    expect(seen).toEqual([{ type: 'recording', enabled: false, error: 'recording stopped: No space left on device' }]);
    c.stop();
  });

  it('decodes hello and frames, counts sequence gaps and the server drop count', () => {
    const frames: number[] = [];
    let now = 0;
    const c = new TelemetryConnection(() => 'ws://x/ws/telemetry', { onFrame: (f) => frames.push(f.seq) }, FakeWs as never, DEFAULT_BACKOFF, () => now);
    c.start();
    const ws = FakeWs.all[0];
    expect(ws.binaryType).toBe('arraybuffer');
    expect(c.stats.state).toBe('connecting');
    ws.recv(helloMsg);
    expect(c.stats.state).toBe('open');
    for (const [seq, t] of [[1, 0.02], [2, 0.04], [5, 0.1]]) {
      now += 20;
      ws.recv(tele(seq, t));
    }
    expect(frames).toEqual([1, 2, 5]);
    expect(c.stats.gaps).toBe(2);
    expect(c.stats.serverDropped).toBe(4);
    expect(c.measureRate()).toBe(3);
    now += 5000;
    expect(c.measureRate()).toBe(0);
    ws.recv('{not json');
    expect(c.stats.decodeErrors).toBe(1);
  });

  it('reports server error messages and frame latency', () => {
    const errors: string[] = [];
    const c = new TelemetryConnection(() => 'u', { onServerError: (m) => errors.push(m) }, FakeWs as never, DEFAULT_BACKOFF, () => 0, () => 1000_250);
    c.start();
    const ws = FakeWs.all[0];
    ws.recv({ type: 'error', message: 'rate: must be between 1 and 50' });
    expect(errors).toEqual(['rate: must be between 1 and 50']);
    expect(c.stats.lastError).toMatch(/rate/);
    ws.recv(helloMsg);
    ws.recv({ ...tele(1, 0.02), wall_time: 1000.2 });
    expect(c.stats.latencyMs).toBeCloseTo(50, 6);
  });

  it('handles binary frames after a binary hello and state messages', () => {
    const got: string[] = [];
    const c = new TelemetryConnection(() => 'u', { onFrame: (f) => got.push(`${f.plants[0].label}:${f.plants[0].values[1]}`), onState: (s) => got.push(`state:${s.scenario}`) }, FakeWs as never);
    c.start();
    const ws = FakeWs.all[0];
    ws.recv({ ...helloMsg, encoding: 'binary' });
    ws.recv({ type: 'state', scenario: 'sea', plants: ['asmc'], modes: { depth: 'asmc', heading: 'asmc' } });
    ws.recv(encodeBinary(1, 0.5, 0, { running: true, compare: false }, [[0.5, 2.5]], 2));
    expect(got).toEqual(['state:sea', 'asmc:2.5']);
  });

  it('reconnects with growing delays and resets the attempt count on hello', () => {
    const states: string[] = [];
    const c = new TelemetryConnection(() => 'u', { onLinkChange: (s) => states.push(`${s.state}:${s.attempt}`) }, FakeWs as never, { ...DEFAULT_BACKOFF, jitter: 0 });
    c.start();
    FakeWs.all[0].close();
    expect(c.stats.state).toBe('reconnecting');
    expect(c.stats.retryInMs).toBe(500);
    vi.advanceTimersByTime(499);
    expect(FakeWs.all).toHaveLength(1);
    vi.advanceTimersByTime(1);
    expect(FakeWs.all).toHaveLength(2);
    FakeWs.all[1].close();
    expect(c.stats.retryInMs).toBe(1000);
    vi.advanceTimersByTime(1000);
    FakeWs.all[2].recv(helloMsg);
    expect(c.stats.attempt).toBe(0);
    expect(c.stats.state).toBe('open');
    c.stop();
    expect(c.stats.state).toBe('closed');
    vi.advanceTimersByTime(60_000);
    expect(FakeWs.all).toHaveLength(3);
    expect(states[0]).toBe('connecting:0');
  });

  it('sends subscribe messages only when open', () => {
    const c = new TelemetryConnection(() => 'u', {}, FakeWs as never);
    c.start();
    c.send({ type: 'subscribe', rate: 10 });
    expect(FakeWs.all[0].sent).toEqual([]);
    FakeWs.all[0].recv(helloMsg);
    c.send({ type: 'subscribe', rate: 10 });
    expect(FakeWs.all[0].sent).toEqual(['{"type":"subscribe","rate":10}']);
  });
});
