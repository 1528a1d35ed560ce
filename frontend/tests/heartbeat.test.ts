// @vitest-environment happy-dom
// The pilot's heartbeat (src/heartbeat.ts): the beat loop, the worker's protocol, the fallback
// without a Worker, and the Control panel driving it.
import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import { AlertManager } from '../src/alerts';
import { ApiClient } from '../src/api';
import type { Credentials } from '../src/auth';
import { beatLoop, createHeartbeat, MIN_INTERVAL_MS, serveBeats, type BeatCommand, type BeatReport, type Heartbeat } from '../src/heartbeat';
import { authorityPanel, START_TRIES } from '../src/panels/authority';
import { settle } from './helpers';

const json = (status: number, body: unknown) => new Response(JSON.stringify(body), { status, headers: { 'Content-Type': 'application/json' } });
const conflict = () => json(409, { ok: false, error: 'lease', message: 'lease expired', detail: null });

beforeEach(() => {
  document.body.innerHTML = '';
  vi.useFakeTimers();
});
afterEach(() => {
  vi.useRealTimers();
});

describe('beat loop', () => {
  it('beats every interval until stopped', async () => {
    const heartbeat = vi.fn(async () => ({ ok: true }) as never);
    const reports: BeatReport[] = [];
    const stop = beatLoop({ heartbeat }, 1000, (r) => reports.push(r));
    expect(heartbeat).toHaveBeenCalledTimes(1); // the first beat at once, not a period later
    await vi.advanceTimersByTimeAsync(3500);
    expect(heartbeat).toHaveBeenCalledTimes(4);
    stop();
    await vi.advanceTimersByTimeAsync(5000);
    expect(heartbeat).toHaveBeenCalledTimes(4);
    expect(reports).toEqual([]);
  });

  it('never beats faster than the floor, whatever the server asks', async () => {
    const heartbeat = vi.fn(async () => ({ ok: true }) as never);
    beatLoop({ heartbeat }, 1, () => {});
    await vi.advanceTimersByTimeAsync(1000);
    expect(heartbeat).toHaveBeenCalledTimes(1 + 1000 / MIN_INTERVAL_MS);
  });

  it('a 409 is reported once as lost and stops the beat; other failures are retried', async () => {
    const answers = [json(503, { ok: false, error: 'physics', message: 'physics process down' }), conflict()];
    const fetchFn = vi.fn(async () => answers.shift() ?? json(200, { ok: true }));
    const reports: BeatReport[] = [];
    beatLoop(new ApiClient('http://x', fetchFn), 1000, (r) => reports.push(r));
    await vi.advanceTimersByTimeAsync(5000);
    expect(fetchFn).toHaveBeenCalledTimes(2);
    expect(reports).toEqual([
      { kind: 'failed', status: 503, message: 'physics process down' },
      { kind: 'lost', message: 'lease expired' },
    ]);
  });
});

describe('worker protocol', () => {
  it('start sends the given headers to the absolute URL; a new start replaces the old loop; stop ends it', async () => {
    const seen: { url: string; lease: string | undefined }[] = [];
    const fetchFn = vi.fn(async (url: string, init?: RequestInit) => {
      seen.push({ url, lease: (init?.headers as Record<string, string>)['X-Lease'] });
      return json(200, { ok: true });
    });
    const serve = serveBeats(() => {}, fetchFn);
    serve({ kind: 'start', base: 'http://127.0.0.1:8000', headers: { Authorization: 'Bearer t', 'X-Lease': 'a' }, intervalMs: 1000 });
    await vi.advanceTimersByTimeAsync(1000);
    serve({ kind: 'start', base: 'http://127.0.0.1:8000', headers: { Authorization: 'Bearer t', 'X-Lease': 'b' }, intervalMs: 1000 });
    await vi.advanceTimersByTimeAsync(2000);
    serve({ kind: 'stop' });
    await vi.advanceTimersByTimeAsync(3000);
    const u = 'http://127.0.0.1:8000/api/lease/heartbeat';
    // each start beats at once, then every interval
    expect(seen).toEqual([
      { url: u, lease: 'a' },
      { url: u, lease: 'a' },
      { url: u, lease: 'b' },
      { url: u, lease: 'b' },
      { url: u, lease: 'b' },
    ]);
  });

  it('with a worker, the page only posts commands and hears reports', () => {
    const posted: BeatCommand[] = [];
    const fake = { postMessage: (m: BeatCommand) => posted.push(m), onmessage: null as ((ev: MessageEvent) => void) | null };
    const reports: BeatReport[] = [];
    const hb = createHeartbeat('http://h', (r) => reports.push(r), () => fake as unknown as Worker);
    expect(hb.inWorker).toBe(true);
    hb.start({ 'X-Lease': 'l' }, 1000);
    hb.stop();
    expect(posted).toEqual([{ kind: 'start', base: 'http://h', headers: { 'X-Lease': 'l' }, intervalMs: 1000 }, { kind: 'stop' }]);
    fake.onmessage!({ data: { kind: 'lost', message: 'taken over' } } as MessageEvent);
    expect(reports).toEqual([{ kind: 'lost', message: 'taken over' }]);
  });

  it('without a worker (or when making one throws) the loop runs on the page', () => {
    expect(createHeartbeat('http://h', () => {}, () => null).inWorker).toBe(false);
    expect(
      createHeartbeat('http://h', () => {}, () => {
        throw new Error('blocked');
      }).inWorker,
    ).toBe(false);
  });
});

describe('Control panel and its heartbeat', () => {
  /** `takes`: the answers to POST /api/lease in turn (then 200 with lease L1). */
  function setup(takes: (() => Response | Promise<Response>)[] = []) {
    const calls: string[] = [];
    const fetchFn = vi.fn(async (url: string, init?: RequestInit) => {
      calls.push(`${init?.method} ${url}`);
      if (url === '/api/lease' && init?.method === 'GET') return json(200, { holder: null, timeout_s: 3, action: 'hold', last_event: null, failsafe: { state: 'armed' } });
      if (url === '/api/lease' && init?.method === 'POST') return (takes.shift() ?? (() => json(200, { ok: true, lease: 'L1', heartbeat_s: 1, timeout_s: 3 })))();
      return json(200, { ok: true });
    });
    const creds: Credentials = { token: 'pilot-token', lease: null };
    const alerts = new AlertManager();
    const starts: { headers: Record<string, string>; intervalMs: number }[] = [];
    let stops = 0;
    let report: (r: BeatReport) => void = () => {};
    const beats = (r: (x: BeatReport) => void): Heartbeat => {
      report = r;
      return { start: (headers, intervalMs) => starts.push({ headers, intervalMs }), stop: () => stops++, inWorker: true };
    };
    const p = authorityPanel(new ApiClient('', fetchFn), creds, alerts, 'dashboard-test', () => {}, beats);
    document.body.append(p.el);
    return { p, creds, alerts, starts, stops: () => stops, report: (r: BeatReport) => report(r), calls };
  }

  it('taking control starts the beat with the lease; a 409 from the beat loses control with an alert', async () => {
    vi.useRealTimers();
    const t = setup();
    await t.p.start();
    await settle();
    expect(t.creds.lease).toBe('L1');
    expect(t.starts).toEqual([{ headers: { Authorization: 'Bearer pilot-token', 'X-Lease': 'L1' }, intervalMs: 1000 }]);
    // the page beats once itself at the take (the worker's first beat waits for its script), then
    // only the worker beats
    expect(t.calls.filter((c) => c.includes('heartbeat'))).toEqual(['POST /api/lease/heartbeat']);
    t.report({ kind: 'lost', message: 'lease expired' });
    expect(t.creds.lease).toBeNull();
    expect(t.stops()).toBe(1);
    expect(t.alerts.active.map((a) => a.message)).toContain('Control lost: lease expired');
  });

  it('failures short of a 409 leave control alone and say so once', async () => {
    vi.useRealTimers();
    const t = setup();
    await t.p.start();
    await settle();
    const notes = vi.spyOn(t.alerts, 'note');
    t.report({ kind: 'failed', status: 0, message: 'network error: offline' });
    t.report({ kind: 'failed', status: 0, message: 'network error: offline' });
    expect(t.creds.lease).toBe('L1');
    expect(notes).toHaveBeenCalledTimes(1);
    expect(notes.mock.calls[0][1]).toBe('Heartbeat: network error: offline');
  });

  it('Release stops the beat', async () => {
    vi.useRealTimers();
    const t = setup();
    await t.p.start();
    await settle();
    document.querySelector<HTMLButtonElement>('[data-testid="btn-release-control"]')!.click();
    await settle();
    expect(t.stops()).toBe(1);
    expect(t.creds.lease).toBeNull();
  });

  it('a take at load that failed for a transient reason (network, 503) is tried again until it holds', async () => {
    vi.useFakeTimers();
    const t = setup([
      () => Promise.reject(new TypeError('Failed to fetch')),
      () => json(503, { ok: false, error: 'unavailable', message: 'physics process starting' }),
    ]);
    const started = t.p.start();
    await vi.runAllTimersAsync();
    await started;
    vi.useRealTimers();
    expect(t.calls.filter((c) => c === 'POST /api/lease')).toHaveLength(3);
    expect(t.creds.lease).toBe('L1');
    expect(t.starts).toHaveLength(1);
    expect(t.alerts.active.some((a) => a.key === 'authority')).toBe(false);
  });

  it('a take refused (409: someone took it first) is not retried, and the page takes at most START_TRIES times', async () => {
    vi.useFakeTimers();
    const refused = setup([() => json(409, { ok: false, error: 'conflict', message: "lease: held by 'other'" })]);
    let started = refused.p.start();
    await vi.runAllTimersAsync();
    await started;
    expect(refused.calls.filter((c) => c === 'POST /api/lease')).toHaveLength(1);
    expect(refused.creds.lease).toBeNull();
    const down = setup(Array.from({ length: 20 }, () => () => json(502, { ok: false, error: 'bad_gateway', message: 'down' })));
    started = down.p.start();
    await vi.runAllTimersAsync();
    await started;
    vi.useRealTimers();
    expect(down.calls.filter((c) => c === 'POST /api/lease')).toHaveLength(START_TRIES);
    expect(down.creds.lease).toBeNull();
  });
});
