// uvms-console operator dashboard: wiring. The page's state lives in one store (state.ts); each
// panel (panels/) renders from it and sends commands; live.ts feeds telemetry in, sync.ts the
// server's state. Talks only to the API in docs/api.md.

import './style.css';
import { AlertManager } from './alerts';
import { ApiClient } from './api';
import { authHeaders, readToken, type Credentials } from './auth';
import { commander } from './commands';
import { TelemetryConnection, telemetryUrl } from './connection';
import { $, h } from './dom';
import { debugHook } from './hook';
import { Live } from './live';
import { alertsPanel } from './panels/alerts';
import { armPanel } from './panels/arm';
import { authorityPanel, type AuthorityMessage } from './panels/authority';
import { campaignsView } from './panels/campaigns';
import type { PanelContext } from './panels/context';
import { controllersPanel } from './panels/controllers';
import { disturbancesPanel } from './panels/disturbances';
import { hud } from './panels/hud';
import { plotsBar } from './panels/plotsbar';
import { sessionPanel } from './panels/session';
import { setpointsPanel } from './panels/setpoints';
import { statusBar } from './panels/status';
import { viewerPanel } from './panels/viewer';
import { plotDefs } from './plots';
import { installShortcuts } from './shortcuts';
import { createPageStore } from './state';
import { serverSync } from './sync';

function start(): void {
  const encoding = new URLSearchParams(location.search).get('encoding') === 'binary' ? 'binary' : 'json';
  const store = createPageStore();
  const creds: Credentials = { token: readToken(location, sessionStorage, (u) => history.replaceState(null, '', u)), lease: null };
  const api = new ApiClient('', undefined, () => authHeaders(creds));
  const alerts = new AlertManager();
  const authority = authorityPanel(api, creds, alerts, `dashboard-${Math.random().toString(36).slice(2, 6)}`, () => location.reload());
  Object.defineProperty(window, '__uvmsRequest', { value: (m: string, p: string, b?: unknown) => api.request(m, p, b) }); // browser tests

  // the plots take their limits from the server (joint efforts, thrust limits)
  const defs = plotDefs(
    () => store.state.caps?.joints.map((j) => j.effort_Nm) ?? store.state.arm?.effort_limit_Nm ?? [],
    () => {
      const t = store.state.caps?.thrust_limits_N;
      return t ? [t.forward, t.reverse] : null;
    },
  );
  const plotGrid = h('div', { class: 'plot-grid', id: 'plots' });
  const live = new Live(store, alerts, plotGrid, defs);
  const conn = new TelemetryConnection(() => telemetryUrl(location, encoding, undefined, creds.token), {
    onHello(hl) {
      live.onHello(hl);
      alerts.resetCounters();
      if (alerts.clear('link')) alerts.note('info', 'Reconnected to telemetry');
      void sync.loadStatic();
    },
    onFrame: (f) => live.onFrame(f),
    onState: (st) => sync.onState(st),
    onLinkChange(s) {
      if (s.state === 'reconnecting' && store.state.hello) // lost after having been connected
        alerts.raise('link', 'critical', `Connection lost — reconnecting (attempt ${s.attempt}, next in ${(s.retryInMs / 1000).toFixed(1)} s)`);
      status.renderLink(s);
    },
    onServerError: (m) => alerts.note('warning', `Telemetry server: ${m}`),
    onAuthority: (m) => authority.update(m as unknown as AuthorityMessage),
    onStatus(m) {
      if (m.physics === 'ok') {
        if (alerts.clear('physics')) alerts.note('info', `Physics process back (restarts: ${m.restarts})`);
      } else alerts.raise('physics', 'critical', `Physics process ${m.physics}: ${m.reason ?? ''}`);
    },
  });
  const sync = serverSync(store, api, alerts, encoding === 'binary', (s) => conn.setSessionState(s));
  store.subscribe(['caps', 'arm'], () => live.plots?.invalidate()); // limit lines

  // panels
  const ctx: PanelContext = { store, api, alerts, run: commander(alerts, () => void sync.refresh()), marker: (t, text, c) => live.marker(t, text, c) };
  const setpoints = setpointsPanel(ctx);
  const session = sessionPanel(ctx, () => {
    setpoints.forget();
    void sync.loadSetpoints();
  });
  const controllers = controllersPanel(ctx);
  const alertsBox = alertsPanel(alerts);
  const status = statusBar(store, alertsBox.count);
  const bar = plotsBar(live);
  const app = $('#app');
  app.textContent = '';
  app.append(
    status.el,
    h(
      'div',
      { class: 'layout' },
      h('aside', { class: 'controls' }, authority.el, session.el, setpoints.el, controllers.el, disturbancesPanel(ctx).el, armPanel(ctx).el),
      h(
        'main',
        { class: 'main' },
        h('div', { class: 'top-row' }, h('div', { class: 'hud-wrap' }, hud(store), alertsBox.el), viewerPanel(store)),
        bar.el,
        plotGrid,
      ),
    ),
  );
  campaignsView(ctx).mount(status.el); // an overlay: the layout above is untouched
  installShortcuts(document, {
    toggleRun: () => void session.toggleRun(),
    nudge: setpoints.nudge,
    setModes: (m) => void controllers.setModes(m),
    toggleCompare: controllers.toggleCompare,
  }, () => store.state.caps?.controller_modes ?? []); // prettier-ignore
  Object.defineProperty(window, '__uvms', { value: debugHook(store, live, conn, alerts), writable: false, configurable: false });

  // one render per animation frame; link statistics and the frozen-plot label a few times a second
  let lastSlow = 0;
  const frame = (now: number) => {
    live.render();
    store.flush();
    alertsBox.render();
    if (now - lastSlow > 200) {
      lastSlow = now;
      conn.measureRate();
      status.renderLink(conn.stats);
      bar.tick();
    }
    requestAnimationFrame(frame);
  };
  conn.start();
  void authority.start();
  requestAnimationFrame(frame);
  setInterval(() => void sync.refresh(), 2000);
  void sync.refresh();
}

start();
