// The recording switch in the top bar: whether the server records, the session being written
// and its size on disk (GET /api/recording, then GET /api/sessions/{id} for the size, polled),
// and a click that switches it (PUT /api/recording: needs control, so a page without the lease,
// a viewer's, shows it read-only and says why). Switching off closes the session: asked first.

import { ApiError, type ApiClient } from '../api';
import type { Run } from '../commands';
import { confirmAction } from '../dialog';
import { errorSlot, h, setText } from '../dom';
import { formatBytes, parseSession, parseStatus } from '../recordings';
import type { PageStore } from '../state';

export interface RecordingSwitch {
  el: HTMLElement;
  /** GET /api/recording (and the session's size) into the store */
  poll(): Promise<void>;
}

export function recordingSwitch(store: PageStore, api: ApiClient, run: Run, mayCommand: () => boolean): RecordingSwitch {
  const btn = h('button', { class: 'pill rec-toggle', 'data-testid': 'rec-toggle', 'aria-pressed': 'false' }, 'REC —');
  const slot = errorSlot('recording');
  slot.classList.add('rec-error');
  const el = h('div', { class: 'stat rec-switch' }, btn, slot);

  const render = () => {
    const r = store.state.recording;
    const can = mayCommand();
    btn.dataset.state = r ? (r.enabled ? 'on' : 'off') : 'unknown';
    btn.classList.toggle('on', !!r?.enabled);
    btn.setAttribute('aria-pressed', String(!!r?.enabled));
    btn.toggleAttribute('disabled', !r || !can);
    const size = r?.bytes != null ? ` · ${formatBytes(r.bytes)}` : '';
    setText(btn, !r ? 'REC —' : r.enabled ? `● REC${size}` : 'REC off'); // compact: the top bar stays two lines at 1280 px
    btn.dataset.session = r?.session ?? '';
    const why = can ? (r?.enabled ? 'click to stop recording (closes the session)' : 'click to record a new session') : 'read-only: switching recording needs control (a pilot holding the lease)';
    btn.title = `${r?.error ? `recording error: ${r.error}\n` : ''}${r?.session ? `session ${r.session}\n` : ''}${r ? `rows written ${r.rows_written} · ${r.dir}\n` : ''}${why}`;
    btn.classList.toggle('rec-failed', !!r?.error);
  };
  store.subscribe(['recording'], render);

  async function poll(): Promise<void> {
    try {
      const st = parseStatus(await api.call('get', '/api/recording'));
      let bytes: number | null = null;
      if (st.session) {
        try {
          bytes = parseSession(await api.call('get', '/api/sessions/{sid}', undefined, { sid: st.session })).bytes;
        } catch {
          bytes = store.state.recording?.session === st.session ? store.state.recording.bytes : null;
        }
      }
      store.set({ recording: { ...st, bytes } });
    } catch (e) {
      if (e instanceof ApiError && e.status === 503) store.set({ recording: null }); // no recorder on this server
    }
  }

  btn.addEventListener('click', async () => {
    const r = store.state.recording;
    if (!r || !mayCommand()) return;
    if (r.enabled && !(await confirmAction('Stop recording', `Stop recording session ${r.session ?? ''}? It is closed; switching on again starts a new session.`, 'Stop recording'))) return;
    const out = await run(slot, r.enabled ? 'stop recording' : 'start recording', () => api.call('put', '/api/recording', { enabled: !r.enabled }), btn);
    if (out) await poll();
  });
  return { el, poll };
}
