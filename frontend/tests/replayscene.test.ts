// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true}}
// The replay's 3D view in the page, against a fake server and a fake clock: opened once the
// session is read, moved at most every SEND_MS while playing (the last position always sent),
// at once on pause, play, speed change and seek, one request at a time, touched while paused,
// opened again when the server closed it, closed on back to live; the 3D panel's frame shows
// the replay view's URL during the replay and the live one again after, and says why when no
// replay view could be had.
import { describe, expect, it } from 'vitest';
import { ApiClient } from '../src/api';
import { viewerPanel, viewerSource } from '../src/panels/viewer';
import { KEEPALIVE_MS, ReplayScene, SEND_MS, urgent, type Timers } from '../src/replayscene';
import { createPageStore, type PageStore, type ReplayView } from '../src/state';

interface Req {
  method: string;
  url: string;
  body: Record<string, unknown> | undefined;
  keepalive: boolean;
}

/** A manual clock: `advance(ms)` runs the timers due, in order. */
function clock(): Timers & { advance(ms: number): void; t: number } {
  const tasks: { at: number; fn: () => void; id: number }[] = [];
  let seq = 0;
  const c = {
    t: 0,
    now: () => c.t,
    set: (fn: () => void, ms: number) => {
      const id = ++seq;
      tasks.push({ at: c.t + ms, fn, id });
      return id;
    },
    clear: (h: unknown) => {
      const i = tasks.findIndex((x) => x.id === h);
      if (i >= 0) tasks.splice(i, 1);
    },
    advance(ms: number) {
      const end = c.t + ms;
      for (;;) {
        tasks.sort((a, b) => a.at - b.at);
        const next = tasks[0];
        if (!next || next.at > end) break;
        tasks.shift();
        c.t = next.at;
        next.fn();
      }
      c.t = end;
    },
  };
  return c;
}

const info = (id: string, b: Record<string, unknown> = {}) => ({
  id, session: 's1', url: `http://127.0.0.1:9${id.length}00`, position: Number(b.position ?? 0), length: 60, segment: 0,
  sim_time: Number(b.position ?? 0), speed: Number(b.speed ?? 1), playing: Boolean(b.playing ?? false), idle_close_s: 45,
}); // prettier-ignore

/** A fake server: POST opens views v1, v2, ...; `reply` decides each answer (default 200). */
function server(reply: (r: Req) => Response | Promise<Response | undefined> | undefined = () => undefined) {
  const reqs: Req[] = [];
  let views = 0;
  const fetchFn = async (url: string, init?: RequestInit): Promise<Response> => {
    const r: Req = { method: init?.method ?? 'GET', url, body: init?.body ? JSON.parse(String(init.body)) : undefined, keepalive: !!init?.keepalive };
    reqs.push(r);
    const custom = await reply(r);
    if (custom) return custom;
    const json = (b: unknown, status = 200) => new Response(JSON.stringify(b), { status, headers: { 'Content-Type': 'application/json' } });
    if (r.method === 'POST') return json(info(`v${++views}`, r.body));
    if (r.method === 'PUT') return json(info(url.split('/').pop()!, r.body));
    return json({ closed: true, id: url.split('/').pop() });
  };
  return { reqs, api: new ApiClient('', fetchFn), puts: () => reqs.filter((r) => r.method === 'PUT') };
}

const settle = async () => {
  for (let i = 0; i < 10; i++) await Promise.resolve();
  await new Promise((r) => setTimeout(r, 0));
};

function replay(p: Partial<ReplayView> = {}): ReplayView {
  return { session: 's1', name: 's1', recording: false, length: 60, position: 0, segment: 0, simTime: 0, speed: 1, playing: true,
    status: 'playing', error: null, marks: [], boundaries: [], frames: 0, ...p }; // prettier-ignore
}

function setup(reply?: Parameters<typeof server>[0]) {
  const store = createPageStore();
  store.set({ viewerUrl: 'http://127.0.0.1:8080' });
  const srv = server(reply);
  const t = clock();
  const scene = new ReplayScene(store, srv.api, t);
  const set = (p: Partial<ReplayView> | null) => {
    store.set({ replay: p === null ? null : replay({ ...(store.state.replay ?? {}), ...p }) });
    store.flush();
  };
  return { store, srv, t, scene, set };
}

async function opened(s: ReturnType<typeof setup>, at: Partial<ReplayView> = {}) {
  s.set({ status: 'loading', session: 'latest', position: 0 });
  await settle();
  expect(s.srv.reqs).toEqual([]); // not before the session is read
  s.set({ status: 'playing', session: 's1', ...at });
  await settle();
}

describe('urgent', () => {
  const m = (position: number, speed = 1, playing = true) => ({ position, speed, playing });
  it('is play/pause, speed and seeks, not playing on', () => {
    expect(urgent(null, m(0), 0)).toBe(true);
    expect(urgent(m(1), m(1.05), 50)).toBe(false); // playing at 1x
    expect(urgent(m(1), m(1.5), 50)).toBe(false); // within a second of slack
    expect(urgent(m(1), m(3), 50)).toBe(true); // a seek forward
    expect(urgent(m(10), m(9.9), 50)).toBe(true); // backwards
    expect(urgent(m(1, 10), m(3, 10), 200)).toBe(false); // 10x: 2 s in 0.2 s is playing
    expect(urgent(m(1), m(1, 2), 0)).toBe(true);
    expect(urgent(m(1), m(1, 1, false), 0)).toBe(true);
  });
});

describe('the replay 3D view', () => {
  it('opens at the player position once the session is read, and the panel shows it', async () => {
    const s = setup();
    await opened(s, { position: 12, speed: 2 });
    expect(s.srv.reqs.map((r) => `${r.method} ${r.url}`)).toEqual(['POST /api/replay/views']);
    expect(s.srv.reqs[0].body).toEqual({ session: 's1', position: 12, speed: 2, playing: true });
    expect(s.store.state.replayScene).toEqual({ session: 's1', id: 'v1', url: 'http://127.0.0.1:9200', error: null });
    expect(viewerSource(s.store.state)).toEqual({ url: 'http://127.0.0.1:9200', mode: 'replay', note: 'REPLAY s1' });
  });

  it('while playing: at most one position per SEND_MS, the last one always sent', async () => {
    const s = setup();
    await opened(s);
    const before = s.srv.puts().length;
    for (let k = 1; k <= 50; k++) {
      s.t.advance(20); // frames every 20 ms at 1x (the player's position)
      s.set({ position: k * 0.02 });
      await settle();
    }
    s.t.advance(SEND_MS);
    await settle();
    const puts = s.srv.puts().slice(before);
    expect(puts.length).toBeGreaterThanOrEqual(8);
    expect(puts.length).toBeLessThanOrEqual(1000 / SEND_MS + 1);
    expect(puts.at(-1)!.body).toEqual({ position: 1, speed: 1, playing: true });
    const ts = puts.map((p) => Number(p.body!.position));
    expect(ts).toEqual([...ts].sort((a, b) => a - b));
  });

  it('pause, play, speed and a seek go out at once', async () => {
    const s = setup();
    await opened(s, { position: 5 });
    const last = () => s.srv.puts().at(-1)?.body;
    s.t.advance(10);
    s.set({ position: 5.01 });
    await settle();
    expect(s.srv.puts().length).toBe(0); // 10 ms after the open: throttled
    s.set({ playing: false, status: 'paused' });
    await settle();
    expect(last()).toEqual({ position: 5.01, speed: 1, playing: false });
    s.set({ position: 40 }); // a seek while paused
    await settle();
    s.t.advance(SEND_MS);
    await settle();
    expect(last()).toEqual({ position: 40, speed: 1, playing: false });
    s.set({ playing: true, status: 'playing', speed: 10 });
    await settle();
    expect(last()).toEqual({ position: 40, speed: 10, playing: true });
    s.t.advance(5);
    s.set({ position: 2 }); // a seek back while playing
    await settle();
    expect(last()).toEqual({ position: 2, speed: 10, playing: true });
    // waiting at the live edge of a session still being recorded: not playing for the view
    s.t.advance(5);
    s.set({ status: 'waiting' });
    await settle();
    expect(last()).toEqual({ position: 2, speed: 10, playing: false });
  });

  it('one request at a time: the newest state goes when the reply comes', async () => {
    let release: (() => void) | null = null;
    const s = setup((r) => (r.method === 'PUT' && !release ? new Promise<undefined>((ok) => (release = () => ok(undefined))) : undefined));
    await opened(s);
    s.set({ playing: false, status: 'paused', position: 1 });
    await settle();
    expect(s.srv.puts().length).toBe(1);
    s.set({ position: 20 });
    s.set({ position: 30 });
    await settle();
    s.t.advance(SEND_MS * 3);
    await settle();
    expect(s.srv.puts().length).toBe(1); // still waiting for the first reply
    release!();
    await settle();
    expect(s.srv.puts().map((p) => p.body!.position)).toEqual([1, 30]);
  });

  it('a paused view is touched every KEEPALIVE_MS, and opened again when the server closed it', async () => {
    let gone = false;
    const s = setup((r) => (gone && r.method === 'PUT' ? new Response(JSON.stringify({ ok: false, error: 'not_found', message: 'replay view: no view' }), { status: 404 }) : undefined));
    await opened(s, { playing: false, status: 'paused', position: 7 });
    expect(s.srv.puts().length).toBe(0); // opened where it is
    s.t.advance(KEEPALIVE_MS - 1);
    await settle();
    expect(s.srv.puts().length).toBe(0);
    s.t.advance(1);
    await settle();
    expect(s.srv.puts().map((p) => p.body)).toEqual([{ position: 7, speed: 1, playing: false }]);
    gone = true;
    s.t.advance(KEEPALIVE_MS);
    await settle();
    gone = false;
    await settle();
    const posts = s.srv.reqs.filter((r) => r.method === 'POST');
    expect(posts.length).toBe(2);
    expect(posts[1].body).toEqual({ session: 's1', position: 7, speed: 1, playing: false });
    expect(s.store.state.replayScene?.id).toBe('v2');
  });

  it('back to live closes the view and the panel shows the live view again', async () => {
    const s = setup();
    await opened(s);
    s.set(null);
    await settle();
    expect(s.srv.reqs.at(-1)).toMatchObject({ method: 'DELETE', url: '/api/replay/views/v1' });
    expect(s.store.state.replayScene).toBeNull();
    expect(viewerSource(s.store.state)).toEqual({ url: 'http://127.0.0.1:8080', mode: 'live', note: '' });
    s.t.advance(KEEPALIVE_MS * 3);
    await settle();
    expect(s.srv.puts().length).toBe(0); // nothing left running
  });

  it('another session closes the first view and opens one of the other', async () => {
    const s = setup();
    await opened(s);
    s.set({ session: 's2' });
    await settle();
    expect(s.srv.reqs.map((r) => `${r.method} ${r.url}`)).toEqual(['POST /api/replay/views', 'DELETE /api/replay/views/v1', 'POST /api/replay/views']);
    expect(s.srv.reqs[2].body).toMatchObject({ session: 's2' });
  });

  it('a view closed before its open replied is deleted when the reply comes', async () => {
    let release: (() => void) | null = null;
    const s = setup((r) => (r.method === 'POST' && !release ? new Promise<undefined>((ok) => (release = () => ok(undefined))) : undefined));
    s.set({ status: 'playing' });
    await settle();
    s.set(null);
    release!();
    await settle();
    expect(s.srv.reqs.map((r) => `${r.method} ${r.url}`)).toEqual(['POST /api/replay/views', 'DELETE /api/replay/views/v1']);
    expect(s.store.state.replayScene).toBeNull();
  });

  it('no replay view to be had: the panel stays live and says why', async () => {
    const s = setup((r) => (r.method === 'POST' ? new Response(JSON.stringify({ ok: false, error: 'unavailable', message: 'replay views: all 4 are in use' }), { status: 503 }) : undefined));
    await opened(s);
    const src = viewerSource(s.store.state);
    expect(src.url).toBe('http://127.0.0.1:8080');
    expect(src.mode).toBe('live');
    expect(src.note).toBe('live, not the replay (replay views: all 4 are in use)');
  });

  it('the page going away closes the view with a keepalive request', async () => {
    const s = setup();
    await opened(s);
    s.scene.unload();
    await settle();
    expect(s.srv.reqs.at(-1)).toMatchObject({ method: 'DELETE', url: '/api/replay/views/v1', keepalive: true });
  });
});

describe('the 3D panel', () => {
  const frame = () => document.querySelector<HTMLIFrameElement>('#viewer-frame')?.getAttribute('src');
  async function mount(store: PageStore) {
    const panel = viewerPanel(store, async () => undefined);
    document.body.replaceChildren(panel.el);
    store.flush();
    await settle();
    return panel;
  }
  it('switches its frame to the replay view and back, and says which it shows', async () => {
    const store = createPageStore();
    store.set({ viewerUrl: 'http://127.0.0.1:8080' });
    const panel = await mount(store);
    const note = panel.el.querySelector<HTMLElement>('[data-testid="viewer-mode-note"]')!;
    expect(frame()).toBe('http://127.0.0.1:8080');
    expect(note.hidden).toBe(true);
    store.set({ replay: replay(), replayScene: { session: 's1', id: null, url: null, error: null } });
    store.flush();
    await settle();
    expect(frame()).toBe('http://127.0.0.1:8080'); // still opening: live, and it says so
    expect(note.hidden).toBe(false);
    expect(note.textContent).toMatch(/^live, not the replay/);
    store.set({ replayScene: { session: 's1', id: 'v1', url: 'http://127.0.0.1:9200', error: null } });
    store.flush();
    await settle();
    expect(frame()).toBe('http://127.0.0.1:9200');
    expect(panel.el.dataset.mode).toBe('replay');
    expect(note.textContent).toBe('REPLAY s1');
    expect(document.querySelector('#viewer-pop')?.getAttribute('href')).toBe('http://127.0.0.1:9200');
    store.set({ replay: null, replayScene: null });
    store.flush();
    await settle();
    expect(frame()).toBe('http://127.0.0.1:8080');
    expect(panel.el.dataset.mode).toBe('live');
    expect(note.hidden).toBe(true);
  });
});
