// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true}}
// The replay player against a fake server: it reads the session, streams its segments one after
// the other into the replay plots (x = timeline position), restarts the stream at a seek (the
// old one aborted), follows a session still being recorded, reports a deleted session, and
// gives the plots back to live telemetry.
import { beforeAll, describe, expect, it } from 'vitest';
import { AlertManager } from '../src/alerts';
import { ApiClient } from '../src/api';
import { Live } from '../src/live';
import { plotDefs } from '../src/plotdefs';
import { ReplayPlayer } from '../src/replay';
import { createPageStore } from '../src/state';

beforeAll(() => {
  const Noop = class {
    observe() {}
    unobserve() {}
    disconnect() {}
  };
  globalThis.ResizeObserver ??= Noop as unknown as typeof ResizeObserver;
  globalThis.IntersectionObserver ??= Noop as unknown as typeof IntersectionObserver;
  const ctx: object = new Proxy({}, { get: (_, k) => (k === 'measureText' ? () => ({ width: 0 }) : k === 'canvas' ? undefined : () => undefined), set: () => true });
  HTMLCanvasElement.prototype.getContext = (() => ctx) as unknown as HTMLCanvasElement['getContext'];
  // uPlot builds its paths in Path2D objects: ones that do nothing
  globalThis.Path2D ??= function () {
    return new Proxy({}, { get: () => () => undefined });
  } as unknown as typeof Path2D;
});

const CH = ['t_s', 'depth_m', 'heading_deg'];
const tele = (segment: number, t: number) => ({ type: 'telemetry', seq: 1, segment, sim_time: t, plants: [{ label: 'ndo-asmc', modes: { depth: 'ndo-asmc', heading: 'ndo-asmc' }, channels: { t_s: t, depth_m: 1 + t, heading_deg: 0 } }] });
const lines = (msgs: unknown[]) => msgs.map((m) => JSON.stringify(m)).join('\n') + '\n';

interface Seen {
  url: string;
  signal?: AbortSignal;
}

/** A server with one session of two segments (sim 2..4, then 0..1) and a marker at sim 3. */
function server(opts: { status?: string; hold?: boolean; gone?: boolean } = {}) {
  const seen: Seen[] = [];
  let segments = [{ idx: 0, t_first: 2, t_last: 4, rows: 100, plants: ['ndo-asmc'], scenario: 'x' }, { idx: 1, t_first: 0, t_last: 1, rows: 50, plants: ['ndo-asmc'], scenario: 'x' }];
  const fetchFn = async (url: string, init?: RequestInit): Promise<Response> => {
    seen.push({ url, signal: init?.signal ?? undefined });
    const json = (b: unknown, status = 200) => new Response(JSON.stringify(b), { status, headers: { 'Content-Type': 'application/json' } });
    if (url === '/api/sessions/s1') return json({ id: 's1', name: 'dive', status: opts.status ?? 'closed', started: 1, segment_list: segments });
    if (url === '/api/sessions/s1/events') return json({ events: [{ segment: 0, sim_time: 3, kind: 'marker', summary: 'jets on' }] });
    if (url.startsWith('/api/sessions/s1/replay')) {
      if (opts.gone) return json({ error: 'not_found', message: 'session: no session s1' }, 404);
      const q = new URLSearchParams(url.split('?')[1]);
      const sg = Number(q.get('segment'));
      const from = q.has('from') ? Number(q.get('from')) : sg === 0 ? 2 : 0;
      const end = segments[sg].t_last;
      const msgs: unknown[] = [{ type: 'hello', channels: CH, rate_hz: 50 }];
      for (let t = from; t <= end + 1e-9; t += 0.5) {
        if (sg === 0 && Math.abs(t - 3) < 1e-9) msgs.push({ type: 'event', segment: 0, sim_time: 3, kind: 'marker', summary: 'jets on' });
        msgs.push(tele(sg, t));
      }
      if (opts.hold) return new Response(new ReadableStream({ start: (c) => c.enqueue(new TextEncoder().encode(lines(msgs.slice(0, 2)))) })); // never ends
      return new Response(lines([...msgs, { type: 'end' }]));
    }
    return json({ error: 'not_found', message: `no ${url}` }, 404);
  };
  return { seen, fetchFn, grow: () => (segments = [...segments.slice(0, 1), { ...segments[1], t_last: 2 }]) };
}

function setup(srv: ReturnType<typeof server>) {
  const store = createPageStore();
  const grid = document.createElement('div');
  document.body.append(grid);
  const live = new Live(store, new AlertManager(), grid, plotDefs(() => [], () => null));
  live.onHello({ type: 'hello', schema: 'uvms-telemetry/1', channels: CH, rate_hz: 50, encoding: 'json' });
  const player = new ReplayPlayer(store, new ApiClient('', srv.fetchFn), live, new AlertManager(), 20);
  return { store, live, player, grid };
}
const until = async (what: string, f: () => boolean) => {
  for (let i = 0; i < 400 && !f(); i++) await new Promise((r) => setTimeout(r, 5));
  if (!f()) throw new Error(`never: ${what}`);
};
const replays = (s: Seen[]) => s.filter((x) => x.url.includes('/replay')).map((x) => x.url.split('?')[1]);

describe('ReplayPlayer', () => {
  it('plays the segments end to end into the replay plots, the live ones kept aside', async () => {
    const srv = server();
    const { store, live, player, grid } = setup(srv);
    const livePlots = live.plots;
    await player.open('s1');
    await until('the end', () => store.state.replay?.status === 'ended');
    expect(replays(srv.seen)).toEqual(['speed=1&rate=50&segment=0&from=2', 'speed=1&rate=50&segment=1']);
    const v = store.state.replay!;
    expect(v.length).toBe(3);
    expect(v.position).toBe(3);
    expect(v.frames).toBe(5 + 3);
    expect(v.marks).toEqual([{ pos: 1, kind: 'marker', summary: 'jets on', segment: 0, simTime: 3 }]);
    expect(v.boundaries).toEqual([2]);
    expect(live.replaying).toBe(true);
    expect(grid.hidden).toBe(true);
    expect(live.plots).not.toBe(livePlots);
    // x is the timeline position: 0..2 for segment 0 (sim 2..4), 2..3 for segment 1 (sim 0..1)
    const t = live.telemetry!.time;
    expect(Array.from({ length: t.length }, (_, i) => t.get(i))).toEqual([0, 0.5, 1, 1.5, 2, 2, 2.5, 3]);
    expect(live.plots!.markers.map((m) => [m.t, m.text])).toEqual([[1, 'jets on']]);
    live.plots!.render(true);
    expect(live.plots!.xRange).toEqual([3 - 30, 3]); // the position at the right edge, as live
    player.close();
    expect(store.state.replay).toBeNull();
    expect(live.replaying).toBe(false);
    expect(live.plots).toBe(livePlots);
    expect(grid.hidden).toBe(false);
    expect(document.querySelector('#plots-replay')).toBeNull();
  });

  it('a seek aborts the stream and starts one at the place; a speed change too', async () => {
    const srv = server({ hold: true });
    const { store, player } = setup(srv);
    await player.open('s1');
    await until('first frame', () => (store.state.replay?.frames ?? 0) > 0);
    const first = srv.seen.find((x) => x.url.includes('/replay'))!;
    player.seek(2.5); // segment 1, sim 0.5
    expect(first.signal?.aborted).toBe(true);
    await until('second stream', () => replays(srv.seen).length === 2);
    expect(replays(srv.seen)[1]).toBe('speed=1&rate=50&segment=1&from=0.5');
    expect(store.state.replay).toMatchObject({ position: 2.5, segment: 1, simTime: 0.5, playing: true });
    player.setSpeed(10);
    await until('third stream', () => replays(srv.seen).length === 3);
    expect(replays(srv.seen)[2]).toBe('speed=10&rate=10&segment=1&from=0.5');
    player.setSpeed(50); // out of range: ignored
    expect(store.state.replay?.speed).toBe(10);
    player.pause();
    expect(srv.seen.filter((x) => x.url.includes('/replay')).every((x) => x.signal?.aborted)).toBe(true);
    expect(store.state.replay).toMatchObject({ playing: false, status: 'paused' });
    player.seek(1); // paused: a short stream shows the seconds up to the position, at 10x
    await until('preview', () => replays(srv.seen).length === 4);
    expect(replays(srv.seen)[3]).toBe('speed=10&rate=10&segment=0&from=2&to=3'); // clamped to the segment's start
    expect(store.state.replay?.playing).toBe(false);
    player.close();
  });

  it('follows a session still being recorded past its stored end', async () => {
    const srv = server({ status: 'recording' });
    const { store, player } = setup(srv);
    await player.open('s1');
    await until('at the live edge', () => store.state.replay?.status === 'waiting');
    srv.grow(); // segment 1 now runs to sim 2
    await until('more played', () => (store.state.replay?.position ?? 0) >= 4 - 1e-9);
    expect(store.state.replay?.length).toBe(4);
    expect(replays(srv.seen)[2]).toBe('speed=1&rate=50&segment=1&from=1');
    player.close();
  });

  it('says so when the session is gone (deleted meanwhile)', async () => {
    const srv = server({ gone: true });
    const { store, player } = setup(srv);
    await player.open('s1');
    await until('the error', () => store.state.replay?.status === 'error');
    expect(store.state.replay?.error).toMatch(/no longer exists/);
    expect(store.state.replay?.playing).toBe(false);
    player.close();
  });
});
