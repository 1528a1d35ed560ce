// Command authority panel: who holds control (every client sees it), this page's lease and
// its 1 Hz heartbeat (in a Web Worker: src/heartbeat.ts), "Take control" (a take-over from
// another pilot only after confirmation), "Release", the failsafe's action and state, and a
// token field when the page has none.
// The page takes control by itself once, at load, if nobody holds it; after a take-over or a
// failsafe it never takes it back on its own (docs/api.md "Command authority").

import type { AlertManager } from '../alerts';
import { ApiError, type ApiClient } from '../api';
import { authHeaders, storeToken, type Credentials } from '../auth';
import { confirmAction } from '../dialog';
import { h, panel, setText } from '../dom';
import { createHeartbeat, type BeatReport, type Heartbeat } from '../heartbeat';

export interface AuthorityMessage {
  holder: { name: string; role: string; since: number; watchdog: boolean } | null;
  timeout_s: number;
  action: string;
  last_event: string | null;
  failsafe: { state?: string; action?: string | null; reason?: string | null };
}

/** How often the page tries to take control at load when a try fails for a transient reason,
 *  and the wait before the n-th retry (n × this). */
export const START_TRIES = 5;
export const START_RETRY_MS = 1_000;

/** A failure worth another try: the network, rate limiting, the server's own trouble. */
const transient = (e: unknown) => !(e instanceof ApiError) || e.status === 0 || e.status === 429 || e.status >= 500;
const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

export interface AuthorityPanel {
  el: HTMLElement;
  /** an `authority` message (telemetry) or GET /api/lease */
  update(msg: AuthorityMessage): void;
  /** load: read who holds control; take it if nobody does */
  start(): Promise<void>;
  readonly mine: boolean;
}

/** `beats`: the page's heartbeat, made with the report it must call (src/heartbeat.ts). */
export function authorityPanel(
  api: ApiClient,
  creds: Credentials,
  alerts: AlertManager,
  name: string,
  reload: () => void,
  beats: (report: (r: BeatReport) => void) => Heartbeat = (report) => createHeartbeat(location.origin, report),
  onViewer: () => void = () => undefined,
): AuthorityPanel {
  const holderEl = h('div', { class: 'authority-holder', 'data-testid': 'authority-holder' }, '—');
  const failsafeEl = h('div', { class: 'hint', 'data-testid': 'authority-failsafe' }, '');
  const eventEl = h('div', { class: 'hint', 'data-testid': 'authority-event' }, '');
  const readOnlyEl = h('div', { class: 'read-only-note', 'data-testid': 'read-only', hidden: true }, 'Read-only: this page’s token is a viewer’s. It shows the session and cannot command it; enter a pilot’s token below to command.');
  let viewer = false;
  const btnTake = h('button', { class: 'btn primary', 'data-testid': 'btn-take-control' }, 'Take control');
  const btnRelease = h('button', { class: 'btn', 'data-testid': 'btn-release-control' }, 'Release');
  const tokenInput = h('input', { type: 'password', placeholder: 'token', 'data-testid': 'token-input', autocomplete: 'off' });
  const btnToken = h('button', { class: 'btn', 'data-testid': 'btn-token' }, 'Use token');
  const tokenRow = h('div', { class: 'row' }, tokenInput, btnToken);
  const el = panel('Control', 'panel-authority', holderEl, readOnlyEl, h('div', { class: 'row' }, btnTake, btnRelease), failsafeEl, eventEl, tokenRow);
  let last: AuthorityMessage | null = null;
  let failing = false;
  const beat = beats((r) => {
    if (r.kind === 'lost') lost(r.message);
    else if (!failing) {
      failing = true; // one note per run of failures; the server's timeout decides
      alerts.note('warning', `Heartbeat: ${r.message}`);
    }
  });

  const render = () => {
    const hd = last?.holder ?? null;
    const mine = creds.lease !== null;
    setText(holderEl, hd ? `${mine ? 'You' : hd.name} (${hd.role}) hold${mine ? '' : 's'} control` : 'Nobody holds control');
    holderEl.dataset.mine = String(mine);
    btnTake.hidden = mine || !creds.token || viewer;
    btnRelease.hidden = !mine;
    tokenRow.hidden = Boolean(creds.token) && !viewer;
    readOnlyEl.hidden = !viewer;
    const fs = last?.failsafe ?? {};
    setText(failsafeEl, last ? `Failsafe: ${last.action} after ${last.timeout_s} s without heartbeat — ${fs.state ?? 'off'}` : '');
    failsafeEl.dataset.state = fs.state ?? 'off';
    setText(eventEl, last?.last_event ?? '');
  };

  const lost = (why: string) => {
    if (creds.lease === null) return;
    creds.lease = null;
    beat.stop();
    alerts.raise('authority', 'critical', `Control lost: ${why}`);
    render();
  };

  /** Take the lease; what came of it: `taken`, `refused` (403, 409: a viewer's token, or
   *  someone holds it) or `transient` (network, 429, 5xx: worth another try). */
  const take = async (force: boolean): Promise<'taken' | 'refused' | 'transient'> => {
    try {
      const r = await api.takeLease(name, force);
      creds.lease = r.lease;
      alerts.clear('authority');
      failing = false;
      beat.start(authHeaders(creds), r.heartbeat_s * 1000);
      // one beat from this thread at once as well: the worker's first beat waits for its
      // script to load, which a cold, loaded page has taken seconds to do (a failure here
      // is the worker's to report at its own first beat)
      void api.heartbeat().catch(() => undefined);
      render();
      return 'taken';
    } catch (e) {
      if (e instanceof ApiError && e.status === 403) alerts.note('info', 'This token may watch, not command (viewer)');
      else alerts.note('warning', `Take control: ${(e as Error).message}`);
      return transient(e) ? 'transient' : 'refused';
    }
  };

  btnTake.addEventListener('click', async () => {
    const hd = last?.holder;
    if (hd && !(await confirmAction('Take over control?', `${hd.name} holds control. Taking over stops their commands at once.`, 'Take over'))) return;
    await take(Boolean(hd));
  });
  btnRelease.addEventListener('click', async () => {
    beat.stop();
    try {
      await api.releaseLease();
    } catch {
      /* lost already */
    }
    creds.lease = null;
    render();
  });
  btnToken.addEventListener('click', () => {
    if (!tokenInput.value) return;
    storeToken(sessionStorage, tokenInput.value.trim());
    reload();
  });

  render();
  return {
    el,
    update(msg) {
      last = msg;
      if (creds.lease !== null && msg.holder === null) lost(msg.last_event ?? 'released');
      else if (creds.lease !== null && msg.holder && msg.holder.name !== name) lost(msg.last_event ?? `${msg.holder.name} took over`);
      if (msg.failsafe?.state === 'engaged' && msg.last_event) alerts.raise('failsafe', 'critical', msg.last_event);
      else if (msg.holder) alerts.clear('failsafe');
      render();
    },
    async start() {
      if (!creds.token) {
        alerts.raise('authority', 'warning', 'No token: open the pilot URL `make run` prints, or enter a token in the Control panel');
        render();
        return;
      }
      // at load, nobody holding control: take it; a try that failed for a transient reason
      // (the server busy starting, a loaded host) is tried again, a few times, while nobody
      // holds it (a clean-clone CI run's page never held control after one such failure)
      for (let attempt = 1; ; attempt++) {
        let again = false;
        try {
          const v = (await api.lease()) as unknown as AuthorityMessage & { role?: string | null };
          last = v;
          viewer = v.role === 'viewer';
          if (viewer) onViewer();
          else if (!v.holder) again = (await take(false)) === 'transient';
        } catch (e) {
          alerts.raise('authority', 'warning', `Control: ${(e as Error).message}`);
          again = transient(e);
        }
        if (!again || attempt >= START_TRIES) break;
        await sleep(START_RETRY_MS * attempt);
      }
      render();
    },
    get mine() {
      return creds.lease !== null;
    },
  };
}
