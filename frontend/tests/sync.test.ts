import { describe, expect, it } from 'vitest';
import { AlertManager } from '../src/alerts';
import { createPageStore } from '../src/state';
import { serverSync } from '../src/sync';
import type { SessionState } from '../src/telemetry';
import fixture from './capabilities.fixture.json';
import { fakeApi } from './helpers';

const state = (over: Record<string, unknown> = {}) =>
  ({ scenario: 'sea', running: true, sim_time: 1, time_scale: 2, compare: false, plants: ['pid'], modes: { depth: 'pid', heading: 'pid' }, setpoints: { depth: 10, heading_deg: 45, surge: 0 }, disturbances: [{ id: 'w', kind: 'wave', active: false, remaining_s: null }], viewer_url: 'http://h:8080', ...over }) as unknown as SessionState; // prettier-ignore

function setup(binary = false, routes = {}) {
  const store = createPageStore();
  const { api, calls } = fakeApi(routes);
  const alerts = new AlertManager();
  const sent: SessionState[] = [];
  return { store, calls, alerts, sent, sync: serverSync(store, api, alerts, binary, (s) => sent.push(s)) };
}

describe('server state into the store', () => {
  it("merges state messages, hands them to the socket's decoder, and takes the 3D view's address once", () => {
    const t = setup();
    t.sync.onState(state());
    t.sync.onState({ running: false } as SessionState);
    expect(t.store.state.session).toMatchObject({ scenario: 'sea', running: false, setpoints: { depth: 10 } });
    expect(t.sent).toHaveLength(2);
    expect(t.store.state.viewerUrl).toBe('http://h:8080');
    t.sync.onState(state({ viewer_url: null }));
    expect(t.store.state.viewerUrl).toBe('http://h:8080');
  });

  it('uses the disturbance list and time scale of the state only until JSON frames carry them', () => {
    const json = setup();
    json.sync.onState(state());
    expect(json.store.state.disturbances).toHaveLength(1);
    expect(json.store.state.timeScale).toBe(2);
    json.store.set({ simTime: 5, disturbances: [], timeScale: 4 }); // frames arrived
    json.sync.onState(state());
    expect(json.store.state.disturbances).toHaveLength(0);
    expect(json.store.state.timeScale).toBe(4);
    const bin = setup(true);
    bin.store.set({ simTime: 5, timeScale: 4 });
    bin.sync.onState(state());
    expect(bin.store.state.disturbances).toHaveLength(1);
    expect(bin.store.state.timeScale).toBe(2);
  });

  it('refresh records when pending disturbances start', async () => {
    const t = setup(false, {
      'GET /api/state': { body: state() },
      'GET /api/disturbances': { body: { disturbances: [{ id: 'w', kind: 'wave', active: false, remaining_s: null, t_on: 30 }] } },
    });
    await t.sync.refresh();
    expect(t.store.state.distStarts).toEqual({ w: 30 });
  });

  it("loads the capabilities and takes the setpoint ranges from them", async () => {
    const t = setup(false, {
      'GET /api/capabilities': { body: fixture },
      'GET /api/setpoints': { body: { depth: 1, heading_deg: 0, surge: 0, ranges: { depth: { min: 0, max: 50 } } } },
      'GET /api/state': { body: state() },
      'GET /api/scenarios': { body: { scenarios: [{ name: 'sea', description: 'waves' }] } },
      'GET /api/arm': { body: { effort_limit_Nm: [9, 9, 9, 5] } },
      'GET /api/disturbances': { body: { disturbances: [] } },
    });
    await t.sync.loadStatic();
    expect(t.store.state.caps?.controller_modes).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(t.store.state.ranges).toEqual({ depth: [0, 300], heading_deg: [-360, 360], surge: [-1, 2] });
    expect(t.store.state.scenarios).toEqual([{ name: 'sea', description: 'waves' }]);
    expect(t.store.state.arm?.effort_limit_Nm).toEqual([9, 9, 9, 5]);
  });

  it('says so when the server has no capabilities', async () => {
    const t = setup(false, { 'GET /api/capabilities': { status: 404, body: { ok: false, error: 'not_found', message: 'Not Found' } } });
    await t.sync.loadStatic();
    expect(t.store.state.caps).toBeNull();
    expect(t.alerts.history[0]).toMatchObject({ severity: 'warning' });
    expect(t.alerts.history[0].message).toMatch(/capabilities are missing \(Not Found\)/);
  });
});
