// Replay of a recorded session in the dashboard's plots (docs/recording.md "Replay"). The frames
// come from GET /api/sessions/{id}/replay (NDJSON, paced by the server at the chosen speed) and
// go into the plots in place of the live ones (Live.showOther); the live socket keeps feeding
// the live ring buffers, the readouts and the alerts, and the live session keeps running.
//
// Timeline: the session's segments laid end to end, in seconds (recordings.ts `Timeline`); the
// plots' x axis is the timeline position (= sim time for a one-segment session). The API's
// `from` applies within each segment, so playing from a position streams that segment from its
// sim time, then each following segment whole. Pause, seek and a speed change abort the stream
// and start a new one at the position; a session still being recorded is followed: at its end
// the player waits for more rows and goes on.

import type { AlertManager } from './alerts';
import { ApiError, type ApiClient } from './api';
import type { Live } from './live';
import { clamp, NdjsonReader, parseDetail, parseEvents, SPEED_MAX, SPEED_MIN, Timeline, type Place, type SessionDetail } from './recordings';
import type { PageStore, ReplayView, TimelineMark } from './state';
import { parseHello, TelemetryDecoder } from './telemetry';

const MARKER_COLOR = '#d9a400';
/** a paused seek shows the sim seconds before the position (sent at 10x: a fifth of a second) */
const PREVIEW_S = 2;
/** how often a followed live session is asked for new rows at its end (ms) */
const FOLLOW_MS = 1000;

/** The frame rate asked of the server: 50 Hz up to 2x, fewer at higher speeds (at most ~100 frames a second of wall time). */
export function replayRate(speed: number): number {
  return clamp(Math.round(100 / speed), 10, 50);
}

/** The replay request of one segment from sim time `from` (undefined: the whole segment). */
export function replayPath(sid: string, segment: number, speed: number, from?: number, to?: number): string {
  const q = new URLSearchParams({ speed: String(speed), rate: String(replayRate(speed)), segment: String(segment) });
  if (from !== undefined) q.set('from', String(from));
  if (to !== undefined) q.set('to', String(to));
  return `/api/sessions/${encodeURIComponent(sid)}/replay?${q}`;
}

/** The markers and events of a session on its timeline (markers first in the list's order). */
export function timelineMarks(timeline: Timeline, events: { segment: number; sim_time: number; kind: string; summary: string }[]): TimelineMark[] {
  return events
    .map((e) => ({ pos: timeline.toPos(e.segment, e.sim_time), kind: e.kind, summary: e.summary, segment: e.segment, simTime: e.sim_time }))
    .filter((m) => Number.isFinite(m.pos));
}

export class ReplayPlayer {
  private timeline = new Timeline([]);
  private detail: SessionDetail | null = null;
  private decoder: TelemetryDecoder | null = null;
  private abort: AbortController | null = null;
  /** bumped by every new stream: an older stream's loop sees it and stops */
  private gen = 0;
  private channelsKey = '';

  constructor(
    private readonly store: PageStore,
    private readonly api: ApiClient,
    private readonly live: Live,
    private readonly alerts: AlertManager,
    private readonly followMs = FOLLOW_MS,
  ) {}

  get view(): ReplayView | null {
    return this.store.state.replay;
  }

  private patch(p: Partial<ReplayView>): void {
    const v = this.view;
    if (v) this.store.set({ replay: { ...v, ...p } });
  }

  /** Open a session in the plots and play it from the start at 1x (or `speed`). */
  async open(sid: string, speed = 1): Promise<void> {
    this.stop();
    const gen = ++this.gen;
    this.store.set({
      replay: { session: sid, name: sid, recording: false, length: 0, position: 0, segment: 0, simTime: NaN, speed, playing: true,
        status: 'loading', error: null, marks: [], boundaries: [], frames: 0 },
    }); // prettier-ignore
    try {
      await this.load(sid);
    } catch (e) {
      if (gen === this.gen) this.fail(e);
      return;
    }
    if (gen !== this.gen) return;
    this.decoder = null;
    this.channelsKey = '';
    this.play(0);
  }

  /** Session detail and events: the timeline, its marks, whether it is still recorded. */
  private async load(sid: string): Promise<void> {
    const path = { sid };
    const [d, ev] = await Promise.all([this.api.call('get', '/api/sessions/{sid}', undefined, path), this.api.call('get', '/api/sessions/{sid}/events', undefined, path)]);
    const detail = parseDetail(d);
    this.detail = detail;
    this.timeline = new Timeline(detail.segment_list);
    const marks = timelineMarks(this.timeline, parseEvents(ev));
    this.patch({
      session: detail.id, name: detail.name || detail.id, recording: detail.status === 'recording', length: this.timeline.length,
      marks, boundaries: this.timeline.boundaries(),
    }); // prettier-ignore
  }

  /** Play from `pos` (default: where it is; from the start when at the end). */
  play(pos?: number): void {
    const v = this.view;
    if (!v) return;
    let at = pos ?? v.position;
    if (pos === undefined && !v.recording && at >= this.timeline.length - 1e-6) at = 0;
    this.start(at, v.speed, false);
  }

  pause(): void {
    this.cancel();
    this.patch({ playing: false, status: 'paused' });
  }

  toggle(): void {
    if (this.view?.playing) this.pause();
    else this.play();
  }

  /** Jump to a timeline position: playing goes on from there; paused shows the frame there. */
  seek(pos: number): void {
    const v = this.view;
    if (!v) return;
    const at = clamp(pos, 0, this.timeline.length);
    this.live.clearOther();
    this.start(at, v.speed, !v.playing);
  }

  setSpeed(speed: number): void {
    const v = this.view;
    if (!v || !(speed >= SPEED_MIN && speed <= SPEED_MAX)) return;
    this.patch({ speed });
    if (v.playing) this.start(v.position, speed, false);
  }

  /** Back to live: the stream aborted, the live plots shown again (with their history). */
  close(): void {
    this.stop();
    this.store.set({ replay: null });
  }

  private stop(): void {
    this.cancel();
    this.live.showLive();
    this.detail = null;
  }

  /** Abort the stream; the running loop (and its follow wait) ends at its next check. */
  private cancel(): void {
    this.gen++;
    this.abort?.abort();
    this.abort = null;
  }

  private fail(e: unknown): void {
    this.cancel();
    const gone = e instanceof ApiError && e.status === 404;
    const msg = gone ? `session ${this.view?.session ?? ''} no longer exists (deleted?)` : e instanceof Error ? e.message : String(e);
    this.patch({ playing: false, status: 'error', error: msg });
    this.alerts.note('warning', `Replay: ${msg}`);
  }

  private start(pos: number, speed: number, preview: boolean): void {
    this.cancel();
    const gen = ++this.gen;
    const ac = new AbortController();
    this.abort = ac;
    const place = this.timeline.place(pos);
    this.patch({ position: pos, segment: place.segment, simTime: place.t, playing: !preview, status: preview ? 'paused' : 'playing', error: null });
    void this.run(gen, ac.signal, place, speed, preview).catch((e: unknown) => {
      if (gen !== this.gen || (e as Error)?.name === 'AbortError') return;
      this.fail(e);
    });
  }

  /** The chain of segment streams from `place` to the end (and on, while the session is recorded). */
  private async run(gen: number, signal: AbortSignal, place: Place, speed: number, preview: boolean): Promise<void> {
    const sid = this.view?.session;
    if (!sid) return;
    let seg: number | null = this.timeline.empty ? null : place.segment;
    let from: number | undefined = place.t;
    for (;;) {
      if (seg !== null) {
        // paused: the seconds up to the position, at top speed (within the segment)
        const path = preview && from !== undefined ? replayPath(sid, seg, SPEED_MAX, Math.max(this.segStart(seg), from - PREVIEW_S), from) : replayPath(sid, seg, speed, from);
        await this.stream(gen, signal, path);
        if (gen !== this.gen) return;
        if (preview) return;
        seg = this.timeline.next(seg);
        from = undefined;
        if (seg !== null) continue;
      }
      // the end of what is stored: a session being recorded has more on the way
      if (!this.view?.recording || preview) return this.patch({ playing: false, status: preview ? 'paused' : 'ended', position: preview ? this.view?.position : this.timeline.length });
      const before = this.view.position;
      this.patch({ status: 'waiting' });
      await new Promise((r) => setTimeout(r, this.followMs));
      if (gen !== this.gen) return;
      await this.load(sid);
      if (gen !== this.gen) return;
      if (this.timeline.length > before + 1e-3) {
        const p = this.timeline.place(before);
        seg = p.segment;
        from = p.t;
        this.patch({ status: 'playing' });
      } else seg = null;
    }
  }

  private segStart(seg: number): number {
    return this.timeline.parts.find((p) => p.segment === seg)?.t0 ?? 0;
  }

  /** One NDJSON stream into the plots. */
  private async stream(gen: number, signal: AbortSignal, path: string): Promise<void> {
    const res = await this.api.raw(path, signal);
    if (!res.body) throw new Error('replay: the response has no body');
    const reader = res.body.getReader();
    const nd = new NdjsonReader();
    try {
      for (;;) {
        const { done, value } = await reader.read();
        if (gen !== this.gen) return;
        const msgs = done ? nd.end() : nd.push(value);
        for (const m of msgs) this.message(m);
        if (done) break;
      }
    } finally {
      reader.releaseLock();
    }
    if (nd.errors) this.alerts.note('warning', `Replay: ${nd.errors} unreadable line(s) skipped`);
  }

  private message(m: unknown): void {
    const type = (m as { type?: unknown })?.type;
    if (type === 'hello') {
      const hl = parseHello({ ...(m as object), encoding: 'json', schema: 'replay' });
      const key = hl.channels.join();
      if (!this.live.replaying || key !== this.channelsKey) this.live.showOther(hl);
      if (key !== this.channelsKey || !this.decoder) this.decoder = new TelemetryDecoder(hl);
      this.channelsKey = key;
    } else if (type === 'telemetry' && this.decoder) {
      const segment = Number((m as { segment?: unknown }).segment ?? 0);
      const f = this.decoder.decodeJson(m);
      const pos = this.timeline.toPos(segment, f.sim_time);
      if (!Number.isFinite(pos)) return;
      this.live.pushOther(pos, f);
      const v = this.view;
      if (v) this.patch({ position: pos, segment, simTime: f.sim_time, frames: v.frames + 1 });
    } else if (type === 'event') {
      const e = m as { segment?: unknown; sim_time?: unknown; kind?: unknown; summary?: unknown };
      const pos = this.timeline.toPos(Number(e.segment ?? 0), Number(e.sim_time));
      if (!Number.isFinite(pos)) return;
      if (e.kind === 'marker') this.live.markOther(pos, String(e.summary ?? '') || 'marker', MARKER_COLOR);
      const v = this.view;
      if (v && !v.marks.some((k) => Math.abs(k.pos - pos) < 1e-6 && k.summary === e.summary))
        this.patch({ marks: [...v.marks, { pos, kind: String(e.kind), summary: String(e.summary ?? ''), segment: Number(e.segment ?? 0), simTime: Number(e.sim_time) }] });
    }
  }

  /** The session the player has open (for the recordings view: deleting it closes the replay). */
  get sessionId(): string | null {
    return this.view?.session ?? null;
  }

  get session(): SessionDetail | null {
    return this.detail;
  }
}
