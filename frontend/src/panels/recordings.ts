// Recordings view: the recorded sessions (GET /api/sessions, filtered by date, scenario and
// controller) with their disk use; one opened shows its segments and markers, renames it, sets
// its notes, downloads an export (csv / parquet / mcap / mat, optionally a sim-time range; the
// file is fetched with the page's token and saved from a blob, since a plain link would not
// carry the bearer header), replays it in the dashboard's plots, and deletes it (admin only,
// after a confirmation: the server's two steps). An overlay like the Campaigns view, opened from
// the top bar; it polls only while open.

import { ApiError, type ApiClient } from '../api';
import type { Run } from '../commands';
import { showError } from '../commands';
import { confirmAction } from '../dialog';
import { errorSlot, fmt, h, setText } from '../dom';
import { KeyedList } from '../keyed';
import { parseNumber } from '../numbers';
import { overlay, type OverlayView } from '../overlay';
import { clock, formatBytes, parseDetail, parseSession, sessionsQuery, type SessionDetail, type SessionRow } from '../recordings';
import type { ReplayPlayer } from '../replay';
import type { PageStore } from '../state';
import './recordings.css';

export const FORMATS = ['csv', 'events', 'parquet', 'mcap', 'mat'] as const;
export type Format = (typeof FORMATS)[number];

export type RecordingsView = OverlayView;

/** The export's query for a format and an optional range (sim s within each segment). */
export function exportPath(sid: string, format: Format, from: number | null, to: number | null): string {
  const q = new URLSearchParams({ format });
  if (from !== null) q.set('from', String(from));
  if (to !== null) q.set('to', String(to));
  return `/api/sessions/${encodeURIComponent(sid)}/export?${q}`;
}

/** The file name of a Content-Disposition header, else `fallback`. */
export function fileName(disposition: string | null, fallback: string): string {
  const m = disposition ? /filename\*?=(?:UTF-8'')?"?([^";]+)"?/i.exec(disposition) : null;
  const name = m ? decodeURIComponent(m[1]).replace(/[/\\]/g, '_') : '';
  return name || fallback;
}

const when = (unix: number) => (unix ? new Date(unix * 1000).toLocaleString() : '—');

/** What the opened session's detail shows of a list row: when it changes, the detail is fetched again (and updated in place). */
const detailKey = (r: SessionRow) => `${r.status}/${r.rows}/${r.markers}/${r.name}/${r.notes}`;

export function recordingsView(store: PageStore, api: ApiClient, run: Run, player: ReplayPlayer, pollMs = 3000): RecordingsView {
  const button = h('button', { class: 'btn small', id: 'btn-recordings', 'data-testid': 'open-recordings', title: 'recorded sessions: replay, download, notes' }, 'Recordings');
  const list = h('tbody', { 'data-testid': 'session-list' });
  const dirLabel = h('div', { class: 'hint', 'data-testid': 'recordings-dir' });
  const total = h('span', { class: 'rec-total', 'data-testid': 'recordings-bytes' }, '');
  const fSince = h('input', { type: 'date', 'data-testid': 'filter-since', 'aria-label': 'started from (day)' });
  const fUntil = h('input', { type: 'date', 'data-testid': 'filter-until', 'aria-label': 'started until (day, included)' });
  const fScenario = h('select', { 'data-testid': 'filter-scenario', 'aria-label': 'scenario' });
  const fController = h('select', { 'data-testid': 'filter-controller', 'aria-label': 'controller' });
  const btnClear = h('button', { class: 'btn small', type: 'button' }, 'Clear');
  const slot = errorSlot('recordings');
  const detail = h('div', { class: 'camp-detail rec-detail', 'data-testid': 'session-detail' }, h('p', { class: 'muted' }, 'Open a session to replay it, download it, rename it or write its notes.'));
  const btnClose = h('button', { class: 'btn', 'data-testid': 'close-recordings', title: 'Esc' }, 'Close');
  const el = h(
    'section',
    { class: 'campaigns-view recordings-view', id: 'recordings-view', role: 'dialog', 'aria-label': 'Recordings', hidden: true },
    h('header', { class: 'camp-head' }, h('h2', {}, 'Recordings'), dirLabel, total, btnClose),
    h(
      'form',
      { class: 'row rec-filters', 'data-testid': 'session-filters' },
      h('label', {}, 'from ', fSince),
      h('label', {}, 'to ', fUntil),
      h('label', {}, 'scenario ', fScenario),
      h('label', {}, 'controller ', fController),
      btnClear,
    ),
    slot,
    h(
      'div',
      { class: 'camp-body' },
      h('div', { class: 'rec-list-wrap' }, h('table', { class: 'camp-table camp-list rec-list' },
        h('thead', {}, h('tr', {}, h('th', {}, 'session'), h('th', {}, 'started'), h('th', {}, 'length'), h('th', {}, 'scenarios · controllers'), h('th', {}, 'markers'), h('th', {}, 'size'), h('th', {}, ''))),
        list)), // prettier-ignore
      detail,
    ),
  );
  // the view's own state: the opened session, the poll timer, whether delete was refused
  const view = { selected: '', shownKey: '', rows: [] as SessionRow[], noDelete: '', role: '' };

  const filterOptions = () => {
    const fill = (sel: HTMLSelectElement, names: readonly string[], all: string) => {
      const keep = sel.value;
      sel.textContent = '';
      sel.append(h('option', { value: '' }, all), ...names.map((n) => h('option', { value: n }, n)));
      sel.value = names.includes(keep) ? keep : '';
    };
    const seen = (k: 'scenarios' | 'controllers') => view.rows.flatMap((r) => r[k]);
    fill(fScenario, [...new Set([...store.state.scenarios.map((s) => s.name), ...seen('scenarios')])].sort(), 'any');
    fill(fController, [...new Set([...(store.state.caps?.controller_modes ?? []), ...seen('controllers')])].sort(), 'any');
  };

  const rowsList = new KeyedList<SessionRow>(list, {
    key: (r) => r.id,
    empty: () => h('tr', {}, h('td', { colspan: 7, class: 'muted' }, 'No recorded session matches.')),
    render: (r) => {
      const open = h('button', { class: 'btn small camp-open', 'data-id': r.id, title: r.notes ?? '' }, r.name || r.id);
      open.addEventListener('click', () => void select(r.id));
      const replay = h('button', { class: 'btn small primary', 'data-testid': `replay-${r.id}`, title: 'replay in the dashboard’s plots' }, 'Replay');
      replay.addEventListener('click', () => startReplay(r.id));
      const rec = r.status === 'recording' ? h('span', { class: 'pill rec-live' }, '● recording') : r.status === 'cut_short' ? h('span', { class: 'pill', title: 'the server stopped without closing it' }, 'cut short') : '';
      return h('tr', { 'data-session': r.id, 'data-status': r.status, class: `${r.id === view.selected ? 'selected' : ''}${r.id === player.sessionId ? ' replaying' : ''}` },
          h('td', {}, open, ' ', h('span', { class: 'muted' }, r.name && r.name !== r.id ? r.id : ''), ' ', rec),
          h('td', { class: 'num' }, when(r.started)),
          h('td', { class: 'num' }, clock(r.duration_s), r.segments > 1 ? h('span', { class: 'muted' }, ` · ${r.segments} segments`) : ''),
          h('td', {}, r.scenarios.join(', ') || '—', h('span', { class: 'muted' }, ` · ${r.controllers.join(', ') || '—'}`)),
          h('td', { class: 'num' }, String(r.markers)),
          h('td', { class: 'num', 'data-testid': 'session-bytes' }, formatBytes(r.bytes)),
          h('td', {}, replay)); // prettier-ignore
    },
  });

  function renderList(rows: SessionRow[], bytes: number): void {
    view.rows = rows;
    setText(total, `${rows.length} session${rows.length === 1 ? '' : 's'} shown · ${formatBytes(bytes)} on disk in all`);
    rowsList.update(rows); // in place: a Replay button stays under the pointer between polls
  }

  function startReplay(id: string): void {
    void player.open(id);
    ov.close(); // the plots are underneath
  }

  /** The opened session's detail: built once per session, then updated in place on every
   *  poll (a session being recorded changes every 3 s), so its buttons stay under the pointer
   *  and an edit in progress is kept. */
  let shown: { id: string; update: (d: SessionDetail) => void } | null = null;

  function renderDetail(first: SessionDetail): void {
    if (shown && shown.id === first.id && detail.dataset.id === first.id) return shown.update(first);
    let d = first; // the newest detail: the buttons act on it
    detail.textContent = '';
    detail.dataset.id = d.id;
    const dslot = errorSlot('session');
    const inName = h('input', { type: 'text', value: d.name ?? '', maxlength: 120, 'data-testid': 'session-name', 'aria-label': 'name', placeholder: d.id });
    const btnName = h('button', { class: 'btn', type: 'button', 'data-testid': 'session-rename' }, 'Rename');
    const inNotes = h('textarea', { rows: 4, maxlength: 10000, 'data-testid': 'session-notes', 'aria-label': 'notes', placeholder: 'notes (what was tried, what happened)' });
    inNotes.value = d.notes ?? '';
    const btnNotes = h('button', { class: 'btn', type: 'button', 'data-testid': 'session-save-notes' }, 'Save notes');
    const inFrom = h('input', { type: 'text', inputmode: 'decimal', placeholder: 'start', 'data-testid': 'export-from', 'aria-label': 'from (sim s)', style: 'width: 6em' });
    const inTo = h('input', { type: 'text', inputmode: 'decimal', placeholder: 'end', 'data-testid': 'export-to', 'aria-label': 'to (sim s)', style: 'width: 6em' });
    const progress = h('span', { class: 'hint', 'data-testid': 'export-progress' });
    const dls = FORMATS.map((f) => {
      const b = h('button', { class: 'btn small', type: 'button', 'data-testid': `download-${f}`, title: `download as ${f}` }, f.toUpperCase());
      b.addEventListener('click', () => void download(d.id, f, inFrom.value, inTo.value, b, dslot, progress));
      return b;
    });
    const btnReplay = h('button', { class: 'btn primary', type: 'button', 'data-testid': 'session-replay' }, 'Replay in the plots');
    btnReplay.addEventListener('click', () => startReplay(d.id));
    const btnDel = h('button', { class: 'btn danger', type: 'button', 'data-testid': 'session-delete' }, 'Delete…');
    const delWhyEl = h('span', { class: 'hint', 'data-testid': 'delete-why' });
    btnDel.addEventListener('click', () => void remove(d, btnDel, dslot));
    btnName.addEventListener('click', () => void patch(d.id, { name: inName.value.trim() }, btnName, dslot));
    btnNotes.addEventListener('click', () => void patch(d.id, { notes: inNotes.value }, btnNotes, dslot));
    const title = h('h3', {});
    const summary = h('div', { class: 'hint', 'data-testid': 'session-summary' });
    const markersHead = h('h4', {});
    const markersBox = h('div', {});
    const segs = h('tbody');
    detail.append(
      h('header', { class: 'row spread' }, title, btnReplay),
      summary,
      h('div', { class: 'row' }, h('label', {}, 'name '), inName, btnName),
      h('div', { class: 'row rec-notes' }, inNotes),
      h('div', { class: 'row' }, btnNotes),
      h('h4', {}, 'Download'),
      h('div', { class: 'row' }, h('label', {}, 'sim time from '), inFrom, h('label', {}, ' to '), inTo, h('span', { class: 'hint' }, ' s, within each segment (empty: all)')),
      h('div', { class: 'row' }, ...dls, progress),
      markersHead,
      markersBox,
      h('h4', {}, 'Segments'),
      h('table', { class: 'camp-table' }, h('thead', {}, h('tr', {}, h('th', {}, '#'), h('th', {}, 'scenario'), h('th', {}, 'plants'), h('th', {}, 'sim time'), h('th', {}, 'rows'))), segs),
      h('div', { class: 'row rec-danger' }, btnDel, delWhyEl),
      dslot,
    );
    const update = (x: SessionDetail) => {
      const was = d;
      d = x;
      title.replaceChildren(x.name || x.id, h('span', { class: 'muted' }, ` ${x.id} · ${x.status}`));
      setText(summary, `started ${when(x.started)}${x.ended ? ` · ended ${when(x.ended)}` : ''} · ${clock(x.duration_s)} · ${formatBytes(x.bytes)} · ${x.markers} marker(s)`);
      // a field the operator is editing keeps what they typed; one they are not follows the server
      if (document.activeElement !== inName && (x.name ?? '') !== (was.name ?? '')) inName.value = x.name ?? '';
      if (document.activeElement !== inNotes && (x.notes ?? '') !== (was.notes ?? '')) inNotes.value = x.notes ?? '';
      setText(markersHead, `Markers (${x.markers_list.length})`);
      markersBox.replaceChildren(
        x.markers_list.length
          ? h('table', { class: 'camp-table', 'data-testid': 'session-markers' }, h('thead', {}, h('tr', {}, h('th', {}, 'segment'), h('th', {}, 'sim time'), h('th', {}, 'note'))),
              h('tbody', {}, ...x.markers_list.map((m) => h('tr', {}, h('td', { class: 'num' }, String(m.segment)), h('td', { class: 'num' }, `${fmt(m.sim_time, 2)} s`), h('td', {}, m.summary || '—')))))
          : h('p', { class: 'muted', 'data-testid': 'session-markers' }, 'No markers (drop one with the Marker button or key M while recording).'),
      ); // prettier-ignore
      segs.replaceChildren(...x.segment_list.map((s) => h('tr', {}, h('td', { class: 'num' }, String(s.idx)), h('td', {}, s.scenario), h('td', {}, s.plants.join(', ')), h('td', { class: 'num' }, `${fmt(s.t_first, 2)}–${fmt(s.t_last, 2)} s`), h('td', { class: 'num' }, String(s.rows)))));
      const delWhy = x.status === 'recording' ? 'being recorded: stop recording first' : view.noDelete;
      btnDel.toggleAttribute('disabled', !!delWhy);
      btnDel.title = delWhy || 'delete its files (admin only; asks first)';
      setText(delWhyEl, delWhy);
    };
    update(first);
    shown = { id: first.id, update };
  }

  async function patch(id: string, body: { name?: string; notes?: string }, btn: HTMLElement, dslot: HTMLElement): Promise<void> {
    if (body.name === '') return showError(dslot, 'name: enter a name');
    const r = await run(dslot, `edit session ${id}`, () => api.call('patch', '/api/sessions/{sid}', body, { sid: id }), btn);
    if (r) {
      view.shownKey = '';
      await refresh();
    }
  }

  async function download(id: string, f: Format, fromRaw: string, toRaw: string, btn: HTMLElement, dslot: HTMLElement, progress: HTMLElement): Promise<void> {
    const range: (number | null)[] = [];
    for (const [raw, what] of [[fromRaw, 'from'], [toRaw, 'to']] as const) {
      if (!raw.trim()) {
        range.push(null);
        continue;
      }
      const p = parseNumber(raw, what);
      if (!p.ok) return showError(dslot, p.message);
      range.push(p.value);
    }
    const [from, to] = range;
    if (from !== null && to !== null && to < from) return showError(dslot, 'to: before from');
    const blob = await run(dslot, `download ${f}`, async () => {
      const res = await api.raw(exportPath(id, f, from, to));
      const name = fileName(res.headers.get('Content-Disposition'), `${id}.${f}`);
      const parts: Uint8Array[] = [];
      let n = 0;
      const reader = res.body?.getReader();
      if (reader)
        for (;;) {
          const { done, value } = await reader.read();
          if (done) break;
          parts.push(value);
          n += value.length;
          setText(progress, `${f}: ${formatBytes(n)}…`);
        }
      return { name, blob: new Blob(parts as BlobPart[], { type: res.headers.get('Content-Type') ?? 'application/octet-stream' }), n };
    }, btn); // prettier-ignore
    if (!blob) return setText(progress, '');
    setText(progress, `${blob.name}: ${formatBytes(blob.n)}`);
    const url = URL.createObjectURL(blob.blob);
    const a = h('a', { href: url, download: blob.name, hidden: true });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60_000);
  }

  async function remove(d: SessionDetail, btn: HTMLElement, dslot: HTMLElement): Promise<void> {
    // step 1: the server checks the role and gives a one-time token (nothing is deleted yet)
    showError(dslot, '');
    let step: { confirm?: unknown };
    try {
      step = (await api.call('delete', '/api/sessions/{sid}', undefined, { sid: d.id })) as { confirm?: unknown };
    } catch (e) {
      const msg = e instanceof ApiError ? e.message : String(e);
      if (e instanceof ApiError && (e.status === 401 || e.status === 403)) {
        view.noDelete = `not allowed: ${msg}`;
        btn.setAttribute('disabled', '');
        btn.title = view.noDelete;
        const why = detail.querySelector('[data-testid="delete-why"]');
        if (why) why.textContent = view.noDelete;
      }
      return showError(dslot, msg);
    }
    const replayed = player.sessionId === d.id;
    const ok = await confirmAction(
      'Delete the recording',
      `Delete “${d.name || d.id}” (${clock(d.duration_s)}, ${formatBytes(d.bytes)})? Its files are removed for good.${replayed ? ' It is being replayed: the replay stops.' : ''}`,
      'Delete',
    );
    if (!ok) return;
    const token = String(step.confirm ?? '');
    const r = await run(dslot, `delete ${d.id}`, () => api.request('DELETE', `/api/sessions/${encodeURIComponent(d.id)}?confirm=${encodeURIComponent(token)}`), btn);
    if (!r) return;
    if (player.sessionId === d.id) player.close();
    view.selected = '';
    shown = null;
    detail.textContent = '';
    detail.append(h('p', { class: 'muted' }, `Deleted ${d.id}.`));
    await refresh();
  }

  async function loadDetail(id: string): Promise<void> {
    const d = await run(slot, `session ${id}`, () => api.call('get', '/api/sessions/{sid}', undefined, { sid: id }));
    if (!d || view.selected !== id) return;
    const detailOk = parseDetail(d);
    renderDetail(detailOk);
    view.shownKey = detailKey(detailOk);
  }

  async function select(id: string): Promise<void> {
    view.selected = id;
    view.shownKey = '';
    for (const tr of list.querySelectorAll('tr')) tr.classList.toggle('selected', tr.getAttribute('data-session') === id);
    await loadDetail(id);
  }

  async function refresh(): Promise<void> {
    const q = sessionsQuery({ since: fSince.value, until: fUntil.value, scenario: fScenario.value, controller: fController.value });
    if (q.error) return showError(slot, q.error);
    const l = await run(slot, 'sessions', () => api.request<{ sessions?: unknown; bytes?: unknown; dir?: unknown }>('GET', `/api/sessions${q.query}`));
    if (!l) return;
    const rows = Array.isArray(l.sessions) ? l.sessions.map(parseSession) : [];
    setText(dirLabel, typeof l.dir === 'string' ? l.dir : '');
    renderList(rows, typeof l.bytes === 'number' ? l.bytes : NaN);
    filterOptions();
    const r = rows.find((x) => x.id === view.selected);
    // the opened session again when it changed (rows recorded, renamed, closed), in place: a
    // field being edited keeps what the operator typed (renderDetail)
    if (r && view.shownKey !== detailKey(r)) await loadDetail(r.id);
  }

  for (const f of [fSince, fUntil, fScenario, fController]) f.addEventListener('change', () => void refresh());
  btnClear.addEventListener('click', () => {
    for (const f of [fSince, fUntil, fScenario, fController]) f.value = '';
    void refresh();
  });
  (el.querySelector('form') as HTMLFormElement).addEventListener('submit', (e) => e.preventDefault());

  /** What this page's token may do: deleting needs an admin's (GET /api/lease tells the role). */
  async function loadRole(): Promise<void> {
    if (view.role) return;
    try {
      view.role = (await api.lease()).role ?? '';
    } catch {
      return; // not known: the server's answer to a delete will say
    }
    if (view.role && view.role !== 'admin') view.noDelete = `not allowed: deleting a recording needs the admin token (this page’s is a ${view.role}’s)`;
  }

  const ov = overlay({
    button, el, closeButton: btnClose, refresh, pollMs,
    onOpen: async () => {
      filterOptions();
      await loadRole();
    },
  }); // prettier-ignore

  return { button, el, open: ov.open, close: ov.close, refresh, select, mount: ov.mount };
}
