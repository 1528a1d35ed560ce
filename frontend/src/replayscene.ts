// The replay in the 3D view (docs/recording.md "In the 3D view"): while the plots replay a
// recorded session, this page has a 3D view of that session of its own on the server
// (POST /api/replay/views: a viser scene per replaying page, so other pages are not moved),
// and the 3D panel shows it in place of the live view (store `replayScene`, panels/viewer.ts).
//
// The page's replay player (replay.ts) is the clock: its position, speed and play state are
// sent with PUT /api/replay/views/{id} — at once on play, pause, a speed change and a seek
// (backwards, or further forward than playing explains), otherwise at most every `SEND_MS`
// (the last position always goes out); one request at a time (a reply pending: the newest
// state goes next); and every `KEEPALIVE_MS` while nothing changes, or the server closes the
// view as idle. A view the server closed (404: idle, or a restarted server) is opened again.
// Back to live (the replay closed), another session, or the page going away (`pagehide`, a
// keepalive request) closes it.

import { ApiError, type ApiClient } from './api';
import type { PageStore, ReplayView } from './state';

/** while playing, a position at most this often (ms): the replay's 3D scene moves at ≤ 10 Hz */
export const SEND_MS = 100;
/** a paused view is touched this often (the server closes a view idle for 45 s) */
export const KEEPALIVE_MS = 10_000;

export interface SceneMove {
  position: number;
  speed: number;
  playing: boolean;
}

/** What the player says to the 3D view: it plays only while its frames come (not while it
 *  waits at the live edge of a session still being recorded). */
export function moveOf(v: ReplayView): SceneMove {
  return { position: v.position, speed: v.speed, playing: v.playing && v.status === 'playing' };
}

/** Whether `next` must go out now rather than at the throttle's pace: play / pause, a speed
 *  change, a seek (backwards, or forward by more than `elapsedMs` of playing explains, plus a
 *  second of slack). */
export function urgent(prev: SceneMove | null, next: SceneMove, elapsedMs: number): boolean {
  if (!prev) return true;
  if (prev.playing !== next.playing || prev.speed !== next.speed) return true;
  const d = next.position - prev.position;
  return d < -1e-6 || d > next.speed * (elapsedMs / 1000) + 1;
}

const same = (a: SceneMove | null, b: SceneMove) => !!a && a.position === b.position && a.speed === b.speed && a.playing === b.playing;

export interface Timers {
  now(): number;
  set(fn: () => void, ms: number): unknown;
  clear(handle: unknown): void;
}

const realTimers: Timers = {
  now: () => performance.now(),
  set: (fn, ms) => setTimeout(fn, ms),
  clear: (h) => clearTimeout(h as ReturnType<typeof setTimeout>),
};

export class ReplayScene {
  /** the session the view is of (or being opened for); null: none */
  private session: string | null = null;
  private id: string | null = null;
  /** bumped by every open and close: a reply for an older view is dropped */
  private gen = 0;
  private want: SceneMove | null = null;
  private sent: SceneMove | null = null;
  private sentAt = -Infinity;
  private busy = false;
  private timer: unknown = null;
  private keepalive: unknown = null;

  constructor(
    private readonly store: PageStore,
    private readonly api: ApiClient,
    private readonly timers: Timers = realTimers,
  ) {
    store.subscribe(['replay'], (s) => this.follow(s.replay));
  }

  /** The view's id (tests, the page's unload). */
  get viewId(): string | null {
    return this.id;
  }

  private follow(v: ReplayView | null): void {
    if (!v || v.status === 'loading') {
      if (!v && this.session !== null) this.close();
      return; // opened once the session is read (its id, not `latest`)
    }
    this.want = moveOf(v);
    if (v.session !== this.session) {
      if (this.session !== null) this.close();
      void this.open(v.session);
    } else this.schedule();
  }

  private async open(session: string): Promise<void> {
    const gen = ++this.gen;
    this.session = session;
    this.id = null;
    this.sent = null;
    this.store.set({ replayScene: { session, id: null, url: null, error: null } });
    const at = this.want ?? { position: 0, speed: 1, playing: false };
    try {
      const r = await this.api.call('post', '/api/replay/views', { session, ...at });
      if (gen !== this.gen) {
        void this.api.call('delete', '/api/replay/views/{id}', undefined, { id: r.id }).catch(() => undefined);
        return;
      }
      this.id = r.id;
      this.sent = { position: r.position, speed: r.speed, playing: r.playing };
      this.sentAt = this.timers.now();
      this.store.set({ replayScene: { session, id: r.id, url: r.url, error: null } });
      this.schedule();
    } catch (e) {
      if (gen !== this.gen) return;
      const why = e instanceof ApiError ? e.message : String(e);
      this.store.set({ replayScene: { session, id: null, url: null, error: why } });
    }
  }

  /** Send the player's state now or at the throttle's next slot. */
  private schedule(): void {
    const next = this.want;
    if (!this.id || !next || this.busy) return;
    if (this.timer !== null) this.timers.clear(this.timer);
    this.timer = null;
    const elapsed = this.timers.now() - this.sentAt;
    if (same(this.sent, next)) return this.armKeepalive();
    if (urgent(this.sent, next, elapsed) || elapsed >= SEND_MS) void this.send(next);
    else this.timer = this.timers.set(() => ((this.timer = null), this.schedule()), SEND_MS - elapsed);
  }

  private armKeepalive(): void {
    if (this.keepalive !== null) this.timers.clear(this.keepalive);
    this.keepalive = this.timers.set(() => {
      this.keepalive = null;
      if (this.want) void this.send(this.want);
    }, KEEPALIVE_MS);
  }

  private async send(m: SceneMove): Promise<void> {
    const id = this.id;
    if (!id) return;
    const gen = this.gen;
    this.busy = true;
    this.sent = m;
    this.sentAt = this.timers.now();
    try {
      await this.api.call('put', '/api/replay/views/{id}', m, { id });
    } catch (e) {
      if (gen !== this.gen) return;
      if (e instanceof ApiError && e.status === 404 && this.session) {
        this.busy = false;
        return void this.open(this.session); // closed by the server (idle, restarted): again
      }
      const cur = this.store.state.replayScene;
      if (cur) this.store.set({ replayScene: { ...cur, error: e instanceof Error ? e.message : String(e) } });
    } finally {
      if (gen === this.gen) this.busy = false;
    }
    if (gen === this.gen) this.schedule();
  }

  /** Close the view (back to live, another session). */
  close(): void {
    this.gen++;
    const id = this.id;
    this.session = this.id = this.want = this.sent = null;
    this.busy = false;
    for (const t of [this.timer, this.keepalive]) if (t !== null) this.timers.clear(t);
    this.timer = this.keepalive = null;
    if (id) void this.api.call('delete', '/api/replay/views/{id}', undefined, { id }).catch(() => undefined);
    this.store.set({ replayScene: null });
  }

  /** The page goes away: close the view with a request that outlives the page. */
  unload(): void {
    if (this.id) void this.api.request('DELETE', `/api/replay/views/${encodeURIComponent(this.id)}`, undefined, { keepalive: true }).catch(() => undefined);
    this.id = null;
  }
}
