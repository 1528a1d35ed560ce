// The 3D view panel: the server's viser view in an iframe, after probing that something listens.
// Sized with the layout (CSS), enlargeable in the page ("Enlarge": most of the window, Escape
// or the button again to go back) and reloaded when the telemetry link comes back after a loss
// (a restarted backend has a new viser session, maybe on a new port: viewerUrl follows).
// During a replay it shows the page's own replay view of the session (store `replayScene`,
// replayscene.ts) instead, says so in its title ("REPLAY"), and goes back to the live view with
// the replay; when no replay view could be had it stays live and says why.
// Every view's websocket needs the page's token (backend/viewer_guard.py): the frame and the
// pop-out open the view with `?websocket=ws://host:port/?token=...` (viser's client takes the
// websocket's URL from that parameter), built by viewerFrameUrl.

import { h } from '../dom';
import type { PageState, PageStore } from '../state';

type Probe = (url: string) => Promise<unknown>;
const noCors: Probe = (url) => fetch(url, { mode: 'no-cors', cache: 'no-store' });

export interface ViewerPanel {
  el: HTMLElement;
  /** show the view again from scratch (after a link loss: the server may have restarted) */
  reconnect(): void;
}

/** Which view the panel shows: the replay view's URL while there is one, else the live one. */
export function viewerSource(s: Pick<PageState, 'viewerUrl' | 'replay' | 'replayScene'>): { url: string | null | undefined; mode: 'live' | 'replay'; note: string } {
  const scene = s.replay ? s.replayScene : null;
  if (scene?.url) return { url: scene.url, mode: 'replay', note: `REPLAY ${scene.session}` };
  if (!s.replay) return { url: s.viewerUrl, mode: 'live', note: '' };
  const why = scene?.error ?? (scene ? 'opening the replay view…' : 'no replay view');
  return { url: s.viewerUrl, mode: 'live', note: `live, not the replay (${why})` };
}

/** The view's page with its websocket's URL carrying `token` (none: the plain URL). */
export function viewerFrameUrl(url: string, token: string): string {
  if (!token) return url;
  const base = url.replace(/\/+$/, '');
  const ws = `${base.replace(/^http/, 'ws')}/?token=${encodeURIComponent(token)}`;
  return `${base}/?websocket=${encodeURIComponent(ws)}`;
}

export function viewerPanel(store: PageStore, probe: Probe = noCors, token: () => string = () => ''): ViewerPanel {
  const body = h('div', { class: 'viewer-body', id: 'viewer-body' }, h('div', { class: 'muted' }, 'looking for the 3D view…'));
  const pop = h('a', { class: 'btn', id: 'viewer-pop', target: '_blank', rel: 'noopener', href: '#' }, 'Pop out ↗');
  const big = h('button', { class: 'btn small', id: 'viewer-enlarge', 'data-testid': 'viewer-enlarge', 'aria-pressed': 'false' }, 'Enlarge');
  const note = h('span', { class: 'viewer-mode-note', 'data-testid': 'viewer-mode-note', hidden: true });
  // what the arrows and colours mean (GET /api/state's viewer_legend, the viewer's own legend):
  // under the frame, where the folded viser panel would hide it
  const legend = h('div', { class: 'viewer-legend hint', 'data-testid': 'viewer-legend', hidden: true });
  const el = h('section', { class: 'panel', id: 'panel-viewer', 'data-mode': 'live' }, h('header', {}, h('h3', {}, '3D view'), note, h('span', { class: 'viewer-tools' }, big, pop)), body, legend);
  const setBig = (on: boolean) => {
    el.classList.toggle('viewer-big', on);
    big.setAttribute('aria-pressed', String(on));
    big.textContent = on ? 'Shrink' : 'Enlarge';
  };
  big.addEventListener('click', () => setBig(!el.classList.contains('viewer-big')));
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape' && el.classList.contains('viewer-big')) setBig(false);
  });

  const show = (url: string | null) => {
    body.textContent = '';
    if (!url) {
      body.append(h('div', { class: 'muted' }, '3D view disabled on this server (UVMS_VIEWER_PORT=0).'));
      pop.classList.add('disabled');
      pop.removeAttribute('href');
      return;
    }
    pop.classList.remove('disabled');
    const framed = viewerFrameUrl(url, token());
    pop.setAttribute('href', framed);
    body.append(h('div', { class: 'muted' }, `looking for the 3D view at ${url}…`));
    // An iframe cannot tell "nothing listens there"; probe first (opaque no-cors request).
    probe(url).then(
      () => {
        body.textContent = '';
        body.append(h('iframe', { src: framed, title: '3D view (viser)', id: 'viewer-frame', allow: 'fullscreen' }));
      },
      () => {
        body.textContent = '';
        const retry = h('button', { class: 'btn small' }, 'retry');
        retry.addEventListener('click', () => show(url));
        body.append(h('div', { class: 'muted viewer-msg' }, `No 3D view at ${url} (the server may run without it). `, retry));
      },
    );
  };
  store.subscribe(['session'], (s) => {
    const text = s.session?.viewer_legend ?? '';
    legend.hidden = !text;
    if (legend.textContent !== text) {
      legend.textContent = text;
      legend.title = text; // one line in the panel; the whole legend on hover
    }
  });
  let shown: string | null | undefined = undefined;
  store.subscribe(['viewerUrl', 'replay', 'replayScene'], (s) => {
    const src = viewerSource(s);
    el.dataset.mode = src.mode;
    note.hidden = !src.note;
    note.classList.toggle('replay', src.mode === 'replay');
    if (note.textContent !== src.note) note.textContent = src.note;
    if (src.url === undefined || src.url === shown) return;
    shown = src.url;
    show(src.url);
  });
  return {
    el,
    reconnect() {
      if (shown === undefined || shown === null) return;
      show(shown);
    },
  };
}
