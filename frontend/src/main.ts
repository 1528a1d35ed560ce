// uvms-console operator dashboard: wiring. The page's state lives in one store (state.ts); each
// panel (panels/) renders from it and sends commands; live.ts feeds telemetry in, sync.ts the
// server's state. Talks only to the API in docs/api.md.

import './style.css';
import { AlertManager } from './alerts';
import { commander } from './commands';
import { pageAuthority } from './control';
import { TelemetryConnection, telemetryUrl } from './connection';
import { $, h } from './dom';
import { gamepadPilot } from './gamepad';
import { debugHook } from './hook';
import { Live } from './live';
import { alertsPanel } from './panels/alerts';
import { armPanel } from './panels/arm';
import type { PanelContext } from './panels/context';
import { clientsPanel } from './panels/clients';
import { controllersPanel } from './panels/controllers';
import { disturbancesPanel } from './panels/disturbances';
import { eventLogPanel } from './panels/events';
import { gainsPanel } from './panels/gains';
import { helpOverlay } from './panels/help';
import { hud } from './panels/hud';
import { plotsBar } from './panels/plotsbar';
import { sessionPanel } from './panels/session';
import { setpointsPanel } from './panels/setpoints';
import { statusBar } from './panels/status';
import { thresholdsPanel } from './panels/thresholds';
import { viewerPanel } from './panels/viewer';
import { plotDefs } from './plotdefs';
import { installShortcuts } from './shortcuts';
import { staleAge } from './stale';
import { createPageStore } from './state';
import { serverSync } from './sync';
import { mountViews } from './views';

function start(): void {
  const encoding = new URLSearchParams(location.search).get('encoding') === 'binary' ? 'binary' : 'json';
  const store = createPageStore();
  const alerts = new AlertManager();
  const { api, creds, authority, events: authEvents } = pageAuthority(alerts);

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
      if (alerts.clear('link')) {
        alerts.note('info', 'Reconnected to telemetry');
        viewer.reconnect(); // a restarted backend: a new 3D session (its URL comes with the state)
        events.reset();
      }
      void sync.loadStatic();
    },
    onFrame: (f) => live.onFrame(f),
    onState: (st) => sync.onState(st),
    onLinkChange(s) {
      if (s.state === 'reconnecting' && store.state.hello) // lost after having been connected
        alerts.raise('link', 'critical', `Connection lost — reconnecting (attempt ${s.attempt}, next in ${(s.retryInMs / 1000).toFixed(1)} s)`);
      status.renderLink(s);
    },
    ...authEvents, onServerError: (m) => alerts.note('warning', `Telemetry server: ${m}`), // + authority, status
  });
  const sync = serverSync(store, api, alerts, encoding === 'binary', (s) => conn.setSessionState(s));
  store.subscribe(['caps', 'arm'], () => live.plots?.invalidate()); // limit lines

  // panels
  const ctx: PanelContext = { store, api, alerts, run: commander(alerts, () => void sync.refresh()), marker: (t, text, c) => live.marker(t, text, c) };
  const setpoints = setpointsPanel(ctx);
  const gains = gainsPanel(ctx);
  const events = eventLogPanel(api);
  const clients = clientsPanel(api);
  const session = sessionPanel(ctx, () => {
    setpoints.forget();
    gains.restarted();
    void sync.loadSetpoints();
  });
  const controllers = controllersPanel(ctx);
  const alertsBox = alertsPanel(alerts);
  alertsBox.el.append(thresholdsPanel(api, ctx.run, (t) => alerts.setLossLimits(t)).el); // the alerts quote its limits
  const help = helpOverlay(store);
  const status = statusBar(store, alertsBox.count, help.toggle);
  const bar = plotsBar(live);
  const viewer = viewerPanel(store, undefined, () => creds.token);
  const app = $('#app');
  app.textContent = '';
  app.append(
    status.el,
    h(
      'div',
      { class: 'layout' },
      h('aside', { class: 'controls' }, authority.el, session.el, setpoints.el, controllers.el, gains.el, disturbancesPanel(ctx).el, armPanel(ctx).el),
      h(
        'main',
        { class: 'main' },
        h('div', { class: 'top-row' }, h('div', { class: 'hud-wrap' }, hud(store), alertsBox.el), viewer.el),
        bar.el,
        plotGrid,
        h('div', { class: 'bottom-row' }, events.el, clients.el),
      ),
    ),
    help.el,
  );
  const views = mountViews({ ...ctx, live, bar: status.el, plotsBar: bar.el, mayCommand: () => authority.mine });
  installShortcuts(document, {
    toggleRun: () => void session.toggleRun(),
    nudge: setpoints.nudge,
    setModes: (m) => void controllers.setModes(m),
    toggleCompare: controllers.toggleCompare, marker: () => void session.dropMarker(),
  }, () => store.state.caps?.controller_modes ?? [], () => store.state.manualControl, () => help.toggle()); // prettier-ignore
  gamepadPilot(store, api, ctx.run, setpoints.slot);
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
      const age = staleAge(conn.stats, performance.now());
      const staleMs = age === null ? null : Math.round(age / 100) * 100;
      if (staleMs !== store.state.staleMs) store.set({ staleMs });
      bar.tick();
    }
    requestAnimationFrame(frame);
  };
  conn.start();
  requestAnimationFrame(frame);
  const poll = () => [sync.refresh(), events.poll(), clients.poll(), views.poll()];
  setInterval(poll, 2000);
  poll();
  void gains.load();
}

start();
