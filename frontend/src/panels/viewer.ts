// The 3D view panel: the server's viser view in an iframe, after probing that something listens.

import { h } from '../dom';
import type { PageStore } from '../state';

type Probe = (url: string) => Promise<unknown>;
const noCors: Probe = (url) => fetch(url, { mode: 'no-cors', cache: 'no-store' });

export function viewerPanel(store: PageStore, probe: Probe = noCors): HTMLElement {
  const body = h('div', { class: 'viewer-body', id: 'viewer-body' }, h('div', { class: 'muted' }, 'looking for the 3D view…'));
  const pop = h('a', { class: 'btn', id: 'viewer-pop', target: '_blank', rel: 'noopener', href: '#' }, 'Pop out ↗');
  const el = h('section', { class: 'panel', id: 'panel-viewer' }, h('header', {}, h('h3', {}, '3D view'), pop), body);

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
  return el;
}
