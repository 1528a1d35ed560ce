// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true, "disableJavaScriptFileLoading": true, "disableCSSFileLoading": true}}
// The alerts, 3D view and plot-toolbar panels.
import { beforeEach, describe, expect, it } from 'vitest';
import { AlertManager } from '../src/alerts';
import type { Live } from '../src/live';
import { alertsPanel } from '../src/panels/alerts';
import { plotsBar } from '../src/panels/plotsbar';
import { viewerFrameUrl, viewerPanel } from '../src/panels/viewer';
import { createPageStore } from '../src/state';
import { settle } from './helpers';

const $ = <T extends HTMLElement = HTMLElement>(sel: string) => document.querySelector<T>(sel)!;

beforeEach(() => {
  document.body.innerHTML = '';
});

describe('alerts panel', () => {
  it('lists active alerts by severity, counts them in the top bar, and keeps a history', () => {
    const alerts = new AlertManager();
    const p = alertsPanel(alerts);
    document.body.append(p.el, p.count);
    expect($('#alerts-active').textContent).toBe('no active alerts');
    alerts.raise('link', 'critical', 'Connection lost');
    alerts.raise('resyncs', 'warning', 'Engine fell more than 1 s behind and re-anchored its clock (1×)');
    p.render();
    expect([...document.querySelectorAll('#alerts-active li')].map((li) => li.getAttribute('data-alert'))).toEqual(['link', 'resyncs']);
    expect(p.count.textContent).toBe('2 alerts');
    expect(p.count.className).toBe('pill link-bad');
    expect(document.querySelectorAll('#alerts-history li')).toHaveLength(2);
    // only counters are acknowledged by hand; a lost link clears itself
    expect($('[data-alert="link"] button')).toBeNull();
    $('[data-alert="resyncs"] button').click();
    expect([...document.querySelectorAll('#alerts-active li')].map((li) => li.getAttribute('data-alert'))).toEqual(['link']);
    alerts.clear('link');
    p.render();
    expect(p.count.textContent).toBe('0 alerts');
    expect(p.count.className).toBe('pill ');
  });
});

describe('3D view panel', () => {
  it('says when the server runs without it', () => {
    const store = createPageStore();
    document.body.append(viewerPanel(store, () => Promise.resolve()).el);
    expect($('#viewer-body').textContent).toMatch(/looking for/);
    store.set({ viewerUrl: null });
    store.flush();
    expect($('#viewer-body').textContent).toMatch(/disabled on this server/);
    expect($('#viewer-pop').hasAttribute('href')).toBe(false);
  });

  it('shows the view when something answers there, and offers a retry when not', async () => {
    const store = createPageStore();
    let up = false;
    const probed: string[] = [];
    document.body.append(viewerPanel(store, (url) => (probed.push(url), up ? Promise.resolve() : Promise.reject(new Error('refused')))).el);
    store.set({ viewerUrl: 'http://127.0.0.1:9' });
    store.flush();
    await settle();
    expect($('#viewer-body').textContent).toMatch(/No 3D view at http:\/\/127.0.0.1:9/);
    expect($('#viewer-pop').getAttribute('href')).toBe('http://127.0.0.1:9');
    up = true;
    $('#viewer-body button').click();
    await settle();
    expect($<HTMLIFrameElement>('#viewer-frame').getAttribute('src')).toBe('http://127.0.0.1:9');
    expect(probed).toEqual(['http://127.0.0.1:9', 'http://127.0.0.1:9']);
  });

  it("opens the view with the page's token in its websocket URL (the 3D views refuse a websocket without one)", async () => {
    const store = createPageStore();
    const probed: string[] = [];
    document.body.append(viewerPanel(store, (url) => (probed.push(url), Promise.resolve()), () => 'tok&en').el);
    store.set({ viewerUrl: 'http://127.0.0.1:9/' });
    store.flush();
    await settle();
    const src = $<HTMLIFrameElement>('#viewer-frame').getAttribute('src')!;
    expect(src).toBe('http://127.0.0.1:9/?websocket=' + encodeURIComponent('ws://127.0.0.1:9/?token=tok%26en'));
    expect(new URL(new URL(src).searchParams.get('websocket')!).searchParams.get('token')).toBe('tok&en');
    expect($('#viewer-pop').getAttribute('href')).toBe(src);
    expect(probed).toEqual(['http://127.0.0.1:9/']); // the probe needs no token: the page holds nothing
    expect(viewerFrameUrl('https://h:1', 't')).toBe('https://h:1/?websocket=' + encodeURIComponent('wss://h:1/?token=t'));
    expect(viewerFrameUrl('http://h:1', '')).toBe('http://h:1');
  });

  it('enlarges in the page and reloads the view after a link loss', async () => {
    const store = createPageStore();
    const probed: string[] = [];
    const v = viewerPanel(store, (url) => (probed.push(url), Promise.resolve()));
    document.body.append(v.el);
    store.set({ viewerUrl: 'http://127.0.0.1:9' });
    store.flush();
    await settle();
    const first = $('#viewer-frame');
    $('#viewer-enlarge').click();
    expect(v.el.classList.contains('viewer-big')).toBe(true);
    document.dispatchEvent(new KeyboardEvent('keydown', { key: 'Escape' }));
    expect(v.el.classList.contains('viewer-big')).toBe(false);
    v.reconnect();
    await settle();
    expect(probed).toHaveLength(2);
    expect($('#viewer-frame')).not.toBe(first); // a fresh iframe: a fresh viser session
  });
});

describe('plot toolbar', () => {
  const fakeLive = () => {
    let invalidated = 0;
    const plots = { view: { windowS: 30, follow: true, endT: 50 }, history: (): [number, number] => [0, 100], invalidate: () => invalidated++ };
    return { live: { windowS: 30, plots, defs: [], custom: [], channelNames: () => [], setCustom: () => {} } as unknown as Live, plots, invalidations: () => invalidated };
  };

  it('sets the window, freezes and goes live again', () => {
    const f = fakeLive();
    const bar = plotsBar(f.live);
    document.body.append(bar.el);
    const win = $<HTMLSelectElement>('#plot-window');
    win.value = '60';
    win.dispatchEvent(new Event('change'));
    expect(f.plots.view.windowS).toBe(60);
    expect(f.live.windowS).toBe(60); // and for plots built on the next hello
    $('#plot-freeze').click();
    expect(f.plots.view.follow).toBe(false);
    expect($('#plot-freeze').textContent).toBe('Live');
    expect($('#plot-scroll-label').textContent).toBe('t ≤ 50.0 s');
    $('#plot-freeze').click();
    expect(f.plots.view.follow).toBe(true);
    expect($('#plot-scroll-label').textContent).toBe('live');
    expect(f.invalidations()).toBe(3);
  });

  it('scrolls back through the history and follows again at the end', () => {
    const f = fakeLive();
    document.body.append(plotsBar(f.live).el);
    const scroll = $<HTMLInputElement>('#plot-scroll');
    scroll.value = '500';
    scroll.dispatchEvent(new Event('input'));
    expect(f.plots.view).toMatchObject({ follow: false, endT: 50 });
    scroll.value = '100';
    scroll.dispatchEvent(new Event('input'));
    expect(f.plots.view.endT).toBe(30); // never before one window into the history
    scroll.value = '1000';
    scroll.dispatchEvent(new Event('input'));
    expect(f.plots.view.follow).toBe(true);
  });
});
