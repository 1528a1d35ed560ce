// The 3D view panel: the server's viser view in an iframe, after probing that something listens.
// Sized with the layout (CSS), enlargeable in the page ("Enlarge": most of the window, Escape
// or the button again to go back) and reloaded when the telemetry link comes back after a loss
// (a restarted backend has a new viser session, maybe on a new port: viewerUrl follows).

import { h } from '../dom';
import type { PageStore } from '../state';

type Probe = (url: string) => Promise<unknown>;
const noCors: Probe = (url) => fetch(url, { mode: 'no-cors', cache: 'no-store' });

export interface ViewerPanel {
  el: HTMLElement;
  /** show the view again from scratch (after a link loss: the server may have restarted) */
  reconnect(): void;
}

export function viewerPanel(store: PageStore, probe: Probe = noCors): ViewerPanel {
  const body = h('div', { class: 'viewer-body', id: 'viewer-body' }, h('div', { class: 'muted' }, 'looking for the 3D view…'));
  const pop = h('a', { class: 'btn', id: 'viewer-pop', target: '_blank', rel: 'noopener', href: '#' }, 'Pop out ↗');
  const big = h('button', { class: 'btn small', id: 'viewer-enlarge', 'data-testid': 'viewer-enlarge', 'aria-pressed': 'false' }, 'Enlarge');
  const el = h('section', { class: 'panel', id: 'panel-viewer' }, h('header', {}, h('h3', {}, '3D view'), h('span', { class: 'viewer-tools' }, big, pop)), body);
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
    pop.setAttribute('href', url);
    body.append(h('div', { class: 'muted' }, `looking for the 3D view at ${url}…`));
    // An iframe cannot tell "nothing listens there"; probe first (opaque no-cors request).
    probe(url).then(
      () => {
        body.textContent = '';
        body.append(h('iframe', { src: url, title: '3D view (viser)', id: 'viewer-frame', allow: 'fullscreen' }));
      },
      () => {
        body.textContent = '';
        const retry = h('button', { class: 'btn small' }, 'retry');
        retry.addEventListener('click', () => show(url));
        body.append(h('div', { class: 'muted viewer-msg' }, `No 3D view at ${url} (the server may run without it). `, retry));
      },
    );
  };
  let shown: string | null | undefined = undefined;
  store.subscribe(['viewerUrl'], (s) => {
    if (s.viewerUrl === undefined || s.viewerUrl === shown) return;
    shown = s.viewerUrl;
    show(s.viewerUrl);
  });
  return {
    el,
    reconnect() {
      if (shown === undefined || shown === null) return;
      show(shown);
    },
  };
}
