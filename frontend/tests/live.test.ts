// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true}}
// Telemetry into the store: newest values copied, plants and modes, a controller switch noted.
import { beforeAll, describe, expect, it } from 'vitest';
import { AlertManager } from '../src/alerts';
import { Live } from '../src/live';
import { plotDefs } from '../src/plotdefs';
import { createPageStore } from '../src/state';
import type { Frame, Hello } from '../src/telemetry';

beforeAll(() => {
  // the plots observe their size and visibility; happy-dom has neither observer
  const Noop = class {
    observe() {}
    unobserve() {}
    disconnect() {}
  };
  globalThis.ResizeObserver ??= Noop as unknown as typeof ResizeObserver;
  globalThis.IntersectionObserver ??= Noop as unknown as typeof IntersectionObserver;
  // nor a 2D canvas: uPlot draws into a context that does nothing
  const ctx: object = new Proxy({}, { get: (_, k) => (k === 'measureText' ? () => ({ width: 0 }) : k === 'canvas' ? undefined : () => undefined), set: () => true });
  HTMLCanvasElement.prototype.getContext = (() => ctx) as unknown as HTMLCanvasElement['getContext'];
});

const CH = ['depth_m', 'heading_deg'];
const hello: Hello = { type: 'hello', schema: 'uvms-telemetry/1', channels: CH, rate_hz: 50, encoding: 'json' };
const frame = (t: number, plants: [string, string, string, number][]): Frame => ({
  seq: t * 50, sim_time: t, wall_time: 0, running: true, compare: plants.length > 1, time_scale: 1, health: { real_time_factor: 1 },
  plants: plants.map(([label, depth, heading, d]) => ({ label, modes: { depth, heading }, values: Float64Array.of(d, 0) })),
  disturbances: [],
}); // prettier-ignore

function setup() {
  const store = createPageStore();
  const alerts = new AlertManager();
  const grid = document.createElement('div');
  document.body.append(grid);
  const live = new Live(store, alerts, grid, plotDefs(() => [], () => null));
  live.onHello(hello);
  return { store, alerts, live };
}

describe('Live', () => {
  it('keeps a copy of the newest values (the decoder reuses its arrays) and the plants', () => {
    const { store, live } = setup();
    expect(store.state.channels.get('heading_deg')).toBe(1);
    const f = frame(1, [['ndo-asmc', 'ndo-asmc', 'ndo-asmc', 1.5]]);
    live.onFrame(f);
    f.plants[0].values[0] = 99; // the decoder's next frame
    expect(store.state.latest[0][0]).toBe(1.5);
    expect(store.state).toMatchObject({ simTime: 1, running: true, compare: false, timeScale: 1, rtf: 1, plants: [{ label: 'ndo-asmc' }] });
    expect(live.telemetry!.length).toBe(1);
  });

  it('notes a controller switch once, and not when compare mode starts', () => {
    const { store, alerts, live } = setup();
    live.onFrame(frame(1, [['a', 'ndo-asmc', 'ndo-asmc', 1]]));
    live.onFrame(frame(2, [['a', 'pid', 'ndo-asmc', 1]]));
    live.onFrame(frame(3, [['a', 'pid', 'ndo-asmc', 1]]));
    expect(alerts.history.map((a) => a.message)).toEqual(['Controllers: depth PID, heading NDO-ASMC']);
    expect(store.state.plants[0].modes.depth).toBe('pid');
    live.onFrame(frame(0, [['pid', 'pid', 'pid', 1], ['asmc', 'asmc', 'asmc', 2], ['ndo-asmc', 'ndo-asmc', 'ndo-asmc', 3]]));
    expect(store.state.plants.map((p) => p.label)).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(store.state.latest.map((v) => v[0])).toEqual([1, 2, 3]);
    expect(alerts.history).toHaveLength(1);
  });
});
