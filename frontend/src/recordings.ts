// Recorded sessions as the page sees them (docs/recording.md, docs/api.md "Recordings"): the
// shapes of the /api/recording and /api/sessions replies (the OpenAPI document leaves them open:
// read here with checks), the replay timeline (segments laid end to end, as the server's replay
// lays them: each segment's span is t_last - t_first of its stored rows), the list's filters,
// and the NDJSON line reader of the replay stream. Pure: no DOM, no fetch.

export interface RecordingStatus {
  enabled: boolean;
  session: string | null;
  segment: number | null;
  rows_written: number;
  error: string | null;
  dir: string;
}

export interface SessionRow {
  id: string;
  name: string | null;
  notes: string | null;
  started: number;
  ended: number | null;
  status: string;
  segments: number;
  rows: number;
  duration_s: number;
  scenarios: string[];
  controllers: string[];
  markers: number;
  bytes: number;
}

export interface SegmentInfo {
  idx: number;
  scenario: string;
  plants: string[];
  rows: number;
  t_first: number | null;
  t_last: number | null;
}

export interface SessionEvent {
  segment: number;
  sim_time: number;
  kind: string;
  summary: string;
}

export interface SessionDetail extends SessionRow {
  segment_list: SegmentInfo[];
  /** the session's markers: segment, sim time (s), note */
  markers_list: SessionEvent[];
}

const num = (v: unknown, d = NaN): number => (typeof v === 'number' && Number.isFinite(v) ? v : d);
const str = (v: unknown): string | null => (typeof v === 'string' ? v : null);
const strs = (v: unknown): string[] => (Array.isArray(v) ? v.filter((x): x is string => typeof x === 'string') : []);
const obj = (v: unknown, what: string): Record<string, unknown> => {
  if (!v || typeof v !== 'object' || Array.isArray(v)) throw new Error(`${what}: not an object`);
  return v as Record<string, unknown>;
};

export function parseStatus(v: unknown): RecordingStatus {
  const o = obj(v, 'recording status');
  return {
    enabled: o.enabled === true,
    session: str(o.session),
    segment: typeof o.segment === 'number' ? o.segment : null,
    rows_written: num(o.rows_written, 0),
    error: str(o.error),
    dir: str(o.dir) ?? '',
  };
}

export function parseSession(v: unknown): SessionRow {
  const o = obj(v, 'session');
  const id = str(o.id);
  if (!id) throw new Error('session without an id');
  return {
    id,
    name: str(o.name),
    notes: str(o.notes),
    started: num(o.started, 0),
    ended: typeof o.ended === 'number' ? o.ended : null,
    status: str(o.status) ?? '?',
    segments: num(o.segments, 0),
    rows: num(o.rows, 0),
    duration_s: num(o.duration_s, 0),
    scenarios: strs(o.scenarios),
    controllers: strs(o.controllers),
    markers: num(o.markers, 0),
    bytes: num(o.bytes, 0),
  };
}

export function parseDetail(v: unknown): SessionDetail {
  const o = obj(v, 'session');
  const segs = Array.isArray(o.segment_list) ? o.segment_list : [];
  return {
    ...parseSession(o),
    segment_list: segs.map((s) => {
      const g = obj(s, 'segment');
      return {
        idx: num(g.idx, 0),
        scenario: str(g.scenario) ?? '',
        plants: strs(g.plants),
        rows: num(g.rows, 0),
        t_first: typeof g.t_first === 'number' ? g.t_first : null,
        t_last: typeof g.t_last === 'number' ? g.t_last : null,
      };
    }),
    markers_list: (Array.isArray(o.markers_list) ? o.markers_list : []).map(parseEvent),
  };
}

function parseEvent(e: unknown): SessionEvent {
  const o = obj(e, 'event');
  return { segment: num(o.segment, 0), sim_time: num(o.sim_time, 0), kind: str(o.kind) ?? '?', summary: str(o.summary) ?? '' };
}

export function parseEvents(v: unknown): SessionEvent[] {
  const list = obj(v, 'events').events;
  if (!Array.isArray(list)) throw new Error('events: no list');
  return list.map(parseEvent);
}

/** A place on the replay timeline: a segment and a sim time in it. */
export interface Place {
  segment: number;
  t: number;
}

/** The session's segments laid end to end (the server's replay timeline, docs/recording.md). */
export class Timeline {
  /** per stored segment (rows > 0): its index, first time, span and offset on the timeline */
  readonly parts: { segment: number; t0: number; span: number; offset: number }[] = [];
  readonly length: number;

  constructor(segments: readonly SegmentInfo[]) {
    let offset = 0;
    for (const s of [...segments].sort((a, b) => a.idx - b.idx)) {
      if (s.t_first === null || s.t_last === null || !s.rows) continue;
      const span = Math.max(0, s.t_last - s.t_first);
      this.parts.push({ segment: s.idx, t0: s.t_first, span, offset });
      offset += span;
    }
    this.length = offset;
  }

  get empty(): boolean {
    return this.parts.length === 0;
  }

  /** Timeline seconds of sim time t in a segment (NaN for a segment without rows). */
  toPos(segment: number, t: number): number {
    const p = this.parts.find((x) => x.segment === segment);
    return p ? p.offset + Math.min(p.span, Math.max(0, t - p.t0)) : NaN;
  }

  /** The segment and sim time at a timeline position (clamped to the timeline). */
  place(pos: number): Place {
    if (this.empty) return { segment: 0, t: 0 };
    const x = clamp(pos, 0, this.length);
    let p = this.parts[0];
    for (const q of this.parts) if (q.offset <= x) p = q; // the last part starting at or before x
    return { segment: p.segment, t: p.t0 + (x - p.offset) };
  }

  /** The segment after `segment` that has rows, or null at the end. */
  next(segment: number): number | null {
    const i = this.parts.findIndex((x) => x.segment === segment);
    return i >= 0 && i + 1 < this.parts.length ? this.parts[i + 1].segment : null;
  }

  /** Segment boundaries (timeline s) between the first and the last, for the timeline's ticks. */
  boundaries(): number[] {
    return this.parts.slice(1).map((p) => p.offset);
  }
}

export function clamp(v: number, lo: number, hi: number): number {
  return Math.min(hi, Math.max(lo, v));
}

/** Timeline seconds under a pointer at `x` px of a track `width` px wide, for `length` s. */
export function posAt(x: number, width: number, length: number): number {
  return width > 0 ? clamp(x / width, 0, 1) * length : 0;
}

/** 0..100 (%) of the track for a timeline position. */
export function percent(pos: number, length: number): number {
  return length > 0 ? clamp((pos / length) * 100, 0, 100) : 0;
}

/** The replay speeds offered (the API takes 0.1 to 10). */
export const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4, 5, 10] as const;
export const SPEED_MIN = 0.1;
export const SPEED_MAX = 10;

/** "m:ss.s" (or "h:mm:ss") of timeline seconds. */
export function clock(s: number): string {
  if (!Number.isFinite(s)) return '—';
  const neg = s < 0 ? '-' : '';
  const tenths = Math.round(Math.abs(s) * 10); // rounded once: 59.98 s is 1:00.0, not 0:60.0
  const hh = Math.floor(tenths / 36000);
  const mm = Math.floor((tenths % 36000) / 600);
  const ss = (tenths % 600) / 10;
  if (hh) return `${neg}${hh}:${String(mm).padStart(2, '0')}:${String(Math.floor(ss)).padStart(2, '0')}`;
  return `${neg}${mm}:${ss.toFixed(1).padStart(4, '0')}`;
}

export function formatBytes(n: number): string {
  if (!Number.isFinite(n) || n < 0) return '—';
  const units = ['B', 'kB', 'MB', 'GB', 'TB'];
  let i = 0;
  let v = n;
  while (v >= 1000 && i < units.length - 1) {
    v /= 1000;
    i++;
  }
  return `${i ? v.toFixed(v < 10 ? 1 : 0) : v} ${units[i]}`;
}

/** The list's filters as typed in the form: dates as `YYYY-MM-DD` (local), names as text. */
export interface Filters {
  since: string;
  until: string;
  scenario: string;
  controller: string;
}

/** The `GET /api/sessions` query for the filters ("" when none); `until` includes its day. */
export function sessionsQuery(f: Filters): { query: string; error: string | null } {
  const q = new URLSearchParams();
  const day = (s: string, what: string, plusDay: boolean): number | string | null => {
    if (!s.trim()) return null;
    const m = /^(\d{4})-(\d{2})-(\d{2})$/.exec(s.trim());
    const [y, mo, dd] = m ? [Number(m[1]), Number(m[2]) - 1, Number(m[3])] : [0, 0, 0];
    const d = new Date(y, mo, dd);
    if (!m || d.getFullYear() !== y || d.getMonth() !== mo || d.getDate() !== dd) return `${what}: "${s.trim()}" is not a date (YYYY-MM-DD)`;
    if (plusDay) d.setDate(d.getDate() + 1);
    return d.getTime() / 1000;
  };
  const since = day(f.since, 'from', false);
  const until = day(f.until, 'to', true);
  for (const v of [since, until]) if (typeof v === 'string') return { query: '', error: v };
  if (typeof since === 'number' && typeof until === 'number' && until <= since) return { query: '', error: 'to: the last day is before the first' };
  if (typeof since === 'number') q.set('since', String(since));
  if (typeof until === 'number') q.set('until', String(until));
  if (f.scenario.trim()) q.set('scenario', f.scenario.trim());
  if (f.controller.trim()) q.set('controller', f.controller.trim());
  const s = q.toString();
  return { query: s ? `?${s}` : '', error: null };
}

/** Splits a byte stream of newline-delimited JSON into messages; a bad line is reported, not fatal. */
export class NdjsonReader {
  private buf = '';
  private readonly decoder = new TextDecoder();
  errors = 0;

  /** The complete lines' messages in `chunk` (bytes or text); a partial last line waits. */
  push(chunk: Uint8Array | string, last = false): unknown[] {
    this.buf += typeof chunk === 'string' ? chunk : this.decoder.decode(chunk, { stream: !last });
    const lines = this.buf.split('\n');
    this.buf = last ? '' : (lines.pop() ?? '');
    const out: unknown[] = [];
    for (const line of lines) {
      const s = line.trim();
      if (!s) continue;
      try {
        out.push(JSON.parse(s));
      } catch {
        this.errors++;
      }
    }
    return out;
  }

  /** The end of the stream: the last line even without its newline. */
  end(): unknown[] {
    return this.push(new Uint8Array(0), true);
  }
}
