// The pure parts of recorded sessions in the page: the replay timeline (segments laid end to
// end as the server lays them), pointer and percent maths, the list's filters, the NDJSON
// reader, the replay and export requests.
import { describe, expect, it } from 'vitest';
import { exportPath, fileName } from '../src/panels/recordings';
import { clock, formatBytes, NdjsonReader, parseDetail, parseStatus, percent, posAt, sessionsQuery, Timeline, type SegmentInfo } from '../src/recordings';
import { replayPath, replayRate, timelineMarks } from '../src/replay';

const seg = (idx: number, t_first: number | null, t_last: number | null, rows = 10): SegmentInfo => ({ idx, scenario: 's', plants: ['p'], rows, t_first, t_last });

describe('Timeline', () => {
  // segment 0 from sim 4 to 10 (a session switched on at t = 4), segment 1 (a reset) 0 to 3
  const tl = new Timeline([seg(1, 0, 3), seg(0, 4, 10)]);

  it('lays the segments end to end in index order', () => {
    expect(tl.length).toBe(9);
    expect(tl.parts.map((p) => [p.segment, p.offset, p.span])).toEqual([[0, 0, 6], [1, 6, 3]]);
    expect(tl.boundaries()).toEqual([6]);
  });
  it('maps a segment and sim time to the timeline and back', () => {
    expect(tl.toPos(0, 4)).toBe(0);
    expect(tl.toPos(0, 7.5)).toBe(3.5);
    expect(tl.toPos(1, 1)).toBe(7);
    expect(tl.place(3.5)).toEqual({ segment: 0, t: 7.5 });
    expect(tl.place(7)).toEqual({ segment: 1, t: 1 });
    expect(tl.place(6)).toEqual({ segment: 1, t: 0 }); // a boundary belongs to the segment it starts
    for (const p of [0, 1.25, 5.99, 6.5, 9]) {
      const q = tl.place(p);
      expect(tl.toPos(q.segment, q.t)).toBeCloseTo(p, 9);
    }
  });
  it('clamps outside the timeline and outside a segment', () => {
    expect(tl.place(-5)).toEqual({ segment: 0, t: 4 });
    expect(tl.place(1e9)).toEqual({ segment: 1, t: 3 });
    expect(tl.toPos(0, 100)).toBe(6);
    expect(tl.toPos(0, -100)).toBe(0);
    expect(tl.toPos(7, 1)).toBeNaN(); // no such segment
  });
  it('steps to the next segment with rows; skips empty ones', () => {
    const t2 = new Timeline([seg(0, 0, 2), seg(1, null, null, 0), seg(2, 0, 1)]);
    expect(t2.length).toBe(3);
    expect(t2.next(0)).toBe(2);
    expect(t2.next(2)).toBeNull();
    expect(new Timeline([]).empty).toBe(true);
    expect(new Timeline([]).place(3)).toEqual({ segment: 0, t: 0 });
  });
  it('puts markers and events on it', () => {
    const marks = timelineMarks(tl, [
      { segment: 0, sim_time: 5, kind: 'marker', summary: 'jets on' },
      { segment: 1, sim_time: 2, kind: 'command', summary: 'setpoints' },
      { segment: 9, sim_time: 2, kind: 'command', summary: 'lost' },
    ]);
    expect(marks.map((m) => [m.pos, m.kind, m.summary])).toEqual([[1, 'marker', 'jets on'], [8, 'command', 'setpoints']]);
  });
});

describe('track maths', () => {
  it('turns a pointer into a position and a position into a percentage', () => {
    expect(posAt(50, 200, 40)).toBe(10);
    expect(posAt(-3, 200, 40)).toBe(0);
    expect(posAt(500, 200, 40)).toBe(40);
    expect(posAt(10, 0, 40)).toBe(0); // a track not laid out yet
    expect(percent(10, 40)).toBe(25);
    expect(percent(50, 40)).toBe(100);
    expect(percent(3, 0)).toBe(0);
  });
  it('formats times and sizes', () => {
    expect(clock(0)).toBe('0:00.0');
    expect(clock(75.25)).toBe('1:15.3');
    expect(clock(3725)).toBe('1:02:05');
    expect(clock(1199.98)).toBe('20:00.0'); // rounded once
    expect(clock(59.96)).toBe('1:00.0');
    expect(clock(NaN)).toBe('—');
    expect(formatBytes(512)).toBe('512 B');
    expect(formatBytes(346_000)).toBe('346 kB');
    expect(formatBytes(2_170_000_000)).toBe('2.2 GB');
  });
});

describe('the replay request', () => {
  it('asks fewer frames at high speed (about 100 a second of wall time at most)', () => {
    expect(replayRate(0.1)).toBe(50);
    expect(replayRate(1)).toBe(50);
    expect(replayRate(2)).toBe(50);
    expect(replayRate(5)).toBe(20);
    expect(replayRate(10)).toBe(10);
  });
  it('names the segment and the sim time, escaping the id', () => {
    expect(replayPath('a b/c', 2, 10, 3.5)).toBe('/api/sessions/a%20b%2Fc/replay?speed=10&rate=10&segment=2&from=3.5');
    expect(replayPath('s', 0, 1)).toBe('/api/sessions/s/replay?speed=1&rate=50&segment=0');
    expect(replayPath('s', 0, 1, 2, 2.1)).toContain('from=2&to=2.1');
  });
  it('exports with the range, and names the file from the server', () => {
    expect(exportPath('s', 'csv', null, null)).toBe('/api/sessions/s/export?format=csv');
    expect(exportPath('s', 'mat', 1, 2.5)).toBe('/api/sessions/s/export?format=mat&from=1&to=2.5');
    expect(fileName('attachment; filename="20261215-abc.csv"', 'x.csv')).toBe('20261215-abc.csv');
    expect(fileName("attachment; filename*=UTF-8''dive%203.parquet", 'x')).toBe('dive 3.parquet');
    expect(fileName('attachment; filename="../../etc/passwd"', 'x')).toBe('.._.._etc_passwd');
    expect(fileName(null, 'x.mcap')).toBe('x.mcap');
  });
});

describe('session list filters', () => {
  const none = { since: '', until: '', scenario: '', controller: '' };
  it('sends nothing without filters', () => {
    expect(sessionsQuery(none)).toEqual({ query: '', error: null });
  });
  it('sends local days as Unix seconds; the last day is included', () => {
    const q = sessionsQuery({ ...none, since: '2026-12-14', until: '2026-12-15', scenario: 'pool-depth', controller: 'ndo-asmc' });
    expect(q.error).toBeNull();
    const p = new URLSearchParams(q.query.slice(1));
    expect(Number(p.get('since'))).toBe(new Date(2026, 11, 14).getTime() / 1000);
    expect(Number(p.get('until'))).toBe(new Date(2026, 11, 16).getTime() / 1000);
    expect(p.get('scenario')).toBe('pool-depth');
    expect(p.get('controller')).toBe('ndo-asmc');
  });
  it('refuses dates that are not dates and ranges that end before they start', () => {
    expect(sessionsQuery({ ...none, since: '2026-02-30' }).error).toMatch(/not a date/);
    expect(sessionsQuery({ ...none, until: '15.12.2026' }).error).toMatch(/not a date/);
    expect(sessionsQuery({ ...none, since: '2026-12-15', until: '2026-12-14' }).error).toMatch(/before/);
    expect(sessionsQuery({ ...none, since: '2026-12-15', until: '2026-12-15' }).error).toBeNull(); // one day
  });
  it('escapes names', () => {
    expect(sessionsQuery({ ...none, scenario: 'a&b=c' }).query).toBe('?scenario=a%26b%3Dc');
  });
});

describe('NdjsonReader', () => {
  it('splits lines across chunks, keeps a partial line for the next chunk', () => {
    const r = new NdjsonReader();
    const enc = new TextEncoder();
    expect(r.push(enc.encode('{"type":"hello"}\n{"type":"tele'))).toEqual([{ type: 'hello' }]);
    expect(r.push(enc.encode('metry","seq":1}\n\n'))).toEqual([{ type: 'telemetry', seq: 1 }]);
    expect(r.push('{"type":"end"}')).toEqual([]);
    expect(r.end()).toEqual([{ type: 'end' }]);
  });
  it('decodes a multi-byte character split between chunks', () => {
    const r = new NdjsonReader();
    const bytes = new TextEncoder().encode('{"summary":"jets ° on"}\n');
    const cut = bytes.indexOf(0xb0); // the second byte of "°"
    expect(r.push(bytes.slice(0, cut))).toEqual([]);
    expect(r.push(bytes.slice(cut))).toEqual([{ summary: 'jets ° on' }]);
  });
  it('skips and counts an unreadable line', () => {
    const r = new NdjsonReader();
    expect(r.push('{"a":1}\nnot json\n{"b":2}\n')).toEqual([{ a: 1 }, { b: 2 }]);
    expect(r.errors).toBe(1);
  });
});

describe('replies read with checks', () => {
  it('reads the recording status and a session with its segments', () => {
    expect(parseStatus({ enabled: true, session: 's1', segment: 0, rows_written: 5, error: null, dir: '/r' })).toEqual({ enabled: true, session: 's1', segment: 0, rows_written: 5, error: null, dir: '/r' });
    expect(parseStatus({}).enabled).toBe(false);
    const d = parseDetail({ id: 's1', started: 1, status: 'closed', segment_list: [{ idx: 0, t_first: 0, t_last: 2, rows: 3, plants: ['p'], scenario: 'x' }] });
    expect(d.segment_list[0]).toEqual({ idx: 0, scenario: 'x', plants: ['p'], rows: 3, t_first: 0, t_last: 2 });
    expect(d.markers_list).toEqual([]);
    const m = parseDetail({ id: 's1', started: 1, status: 'closed', segment_list: [], markers_list: [{ id: 3, segment: 0, sim_time: 4.25, wall_time: 1, kind: 'marker', summary: 'jet on', data: {} }] });
    expect(m.markers_list).toEqual([{ segment: 0, sim_time: 4.25, kind: 'marker', summary: 'jet on' }]);
    expect(() => parseDetail({ name: 'no id' })).toThrow(/id/);
    expect(() => parseStatus(null)).toThrow();
  });
});
