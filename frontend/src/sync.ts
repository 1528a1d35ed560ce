// The server's state into the store: GET /api/state every few seconds and after each command
// (merged with the socket's state messages), and on each (re)connection the capabilities,
// scenarios, arm and setpoints.

import type { AlertManager } from './alerts';
import type { ApiClient } from './api';
import { setpointRanges } from './capabilities';
import type { PageStore } from './state';
import type { SessionState } from './telemetry';

export interface ServerSync {
  /** GET /api/state (and the pending disturbances' start times); one request at a time */
  refresh(): Promise<void>;
  loadSetpoints(): Promise<void>;
  /** everything that changes only with the server: on each hello */
  loadStatic(): Promise<void>;
  /** a state body from GET /api/state or the socket */
  onState(st: SessionState): void;
}

/** `binary`: frames carry no disturbance list or time scale, so the state's are used. */
export function serverSync(store: PageStore, api: ApiClient, alerts: AlertManager, binary: boolean, toSocket: (s: SessionState) => void): ServerSync {
  let inFlight = false;

  const onState = (st: SessionState) => {
    const s = store.state;
    const session = { ...s.session, ...st } as SessionState;
    toSocket(session);
    const patch: Parameters<PageStore['set']>[0] = { session };
    const noFrame = !Number.isFinite(s.simTime);
    if ((binary || noFrame) && Array.isArray(st.disturbances)) patch.disturbances = st.disturbances;
    if (s.timeScale === undefined || binary) patch.timeScale = st.time_scale;
    if (st.viewer_url !== undefined && s.viewerUrl === undefined) patch.viewerUrl = st.viewer_url;
    store.set(patch);
  };

  const refresh = async () => {
    if (inFlight) return;
    inFlight = true;
    try {
      const st = await api.state();
      onState(st);
      if ((st.disturbances ?? []).some((d) => !d.active)) {
        const starts: Record<string, number> = {};
        for (const d of await api.disturbances()) if (typeof d.t_on === 'number') starts[d.id] = d.t_on;
        store.set({ distStarts: starts });
      }
    } catch {
      /* shown by the link state */
    } finally {
      inFlight = false;
    }
  };

  const loadSetpoints = async () => {
    try {
      const info = await api.setpoints();
      const caps = store.state.caps;
      const session = store.state.session;
      store.set({ ranges: caps ? setpointRanges(caps) : info.ranges });
      if (session) store.set({ session: { ...session, setpoints: info.setpoints } });
    } catch {
      /* the link state shows outages */
    }
  };

  const loadStatic = async () => {
    try {
      store.set({ caps: await api.capabilities() });
    } catch (e) {
      alerts.note('warning', `The server's capabilities are missing (${(e as Error).message}): controls wait for them`);
    }
    try {
      store.set({ scenarios: await api.scenarios() });
    } catch {
      /* retried on reconnect */
    }
    try {
      store.set({ arm: await api.arm() });
    } catch {
      /* retried on reconnect */
    }
    await loadSetpoints();
    await refresh();
  };

  return { refresh, loadSetpoints, loadStatic, onState };
}
