import { describe, expect, it, vi } from 'vitest';
import { ApiClient, ApiError, setpointsInfo } from '../src/api';
import caps from './capabilities.fixture.json';

type Call = { url: string; init: RequestInit };
function mockFetch(status: number, body: unknown, statusText = '') {
  const calls: Call[] = [];
  const fn = vi.fn(async (url: string, init?: RequestInit) => {
    calls.push({ url, init: init ?? {} });
    const text = typeof body === 'string' ? body : body === undefined ? '' : JSON.stringify(body);
    return new Response(text, { status, statusText, headers: { 'Content-Type': 'application/json' } });
  });
  return { fn, calls };
}
const ack = (command: string) => ({ ok: true, seq: 3, command, applied_at_sim_time: 1.5, result: {} });

describe('ApiClient requests', () => {
  const cases: [string, (a: ApiClient) => Promise<unknown>, string, string, unknown][] = [
    ['start', (a) => a.start(), 'POST', '/api/start', undefined],
    ['pause', (a) => a.pause(), 'POST', '/api/pause', undefined],
    ['reset', (a) => a.reset(), 'POST', '/api/reset', undefined],
    ['step', (a) => a.step(100), 'POST', '/api/step', { steps: 100 }],
    ['time scale', (a) => a.setTimeScale(5), 'PUT', '/api/time-scale', { scale: 5 }],
    ['time scale max', (a) => a.setTimeScale(null), 'PUT', '/api/time-scale', { scale: null }],
    ['setpoints', (a) => a.setSetpoints({ depth: 2 }), 'PUT', '/api/setpoints', { depth: 2 }],
    ['controller', (a) => a.setController('depth', 'ndo-asmc'), 'PUT', '/api/controllers/depth', { mode: 'ndo-asmc' }],
    ['gains', (a) => a.setGains('heading', { k1: 2 }), 'PUT', '/api/controllers/heading/gains', { k1: 2 }],
    ['add disturbance', (a) => a.addDisturbance({ kind: 'step', axis: 'Z', magnitude: 10 }), 'POST', '/api/disturbances', { kind: 'step', axis: 'Z', magnitude: 10 }],
    ['remove disturbance', (a) => a.removeDisturbance('jet 1/x'), 'DELETE', '/api/disturbances/jet%201%2Fx', undefined],
    ['clear disturbances', (a) => a.clearDisturbances(), 'DELETE', '/api/disturbances', undefined],
    ['arm', (a) => a.setArm([0, 10, 20, 30]), 'PUT', '/api/arm', { joints_deg: [0, 10, 20, 30] }],
    ['arm preset', (a) => a.armPreset('reach'), 'POST', '/api/arm/preset', { name: 'reach' }],
    ['scenario', (a) => a.loadScenario('sea'), 'POST', '/api/scenarios/load', { name: 'sea' }],
    ['compare', (a) => a.setCompare(true), 'PUT', '/api/compare', { enabled: true }],
  ]; // prettier-ignore
  for (const [name, call, method, path, body] of cases) {
    it(`${name}: ${method} ${path}`, async () => {
      const m = mockFetch(200, ack(name));
      const a = new ApiClient('http://h:1/', m.fn);
      const r = (await call(a)) as { ok: boolean; seq: number };
      expect(r.ok).toBe(true);
      expect(m.calls).toHaveLength(1);
      expect(m.calls[0].url).toBe(`http://h:1${path}`);
      expect(m.calls[0].init.method).toBe(method);
      if (body === undefined) expect(m.calls[0].init.body).toBeUndefined();
      else {
        expect(JSON.parse(String(m.calls[0].init.body))).toEqual(body);
        expect((m.calls[0].init.headers as Record<string, string>)['Content-Type']).toBe('application/json');
      }
    });
  }
});

describe('ApiClient errors', () => {
  it('surfaces the server message of a 422', async () => {
    const m = mockFetch(422, {
      ok: false, error: 'validation_error',
      message: 'depth: Input should be less than or equal to 300 (got 1000.0)',
      detail: [{ loc: ['body', 'depth'], msg: '...', type: 'less_than_equal' }],
    }); // prettier-ignore
    const e = await new ApiClient('', m.fn).setSetpoints({ depth: 1000 }).catch((x) => x);
    expect(e).toBeInstanceOf(ApiError);
    expect(e.status).toBe(422);
    expect(e.error).toBe('validation_error');
    expect(e.message).toBe('depth: Input should be less than or equal to 300 (got 1000.0)');
    expect(Array.isArray(e.detail)).toBe(true);
  });

  it('handles 404 / 409 / 400 bodies', async () => {
    for (const [status, error] of [[404, 'not_found'], [409, 'conflict'], [400, 'malformed_json']] as const) {
      const m = mockFetch(status, { ok: false, error, message: `${error} happened` });
      const e = await new ApiClient('', m.fn).step(1).catch((x) => x);
      expect(e).toMatchObject({ status, error, message: `${error} happened` });
    }
  });

  it('falls back to the status line for a body that is not the API error body', async () => {
    const a = await new ApiClient('', mockFetch(404, { detail: 'Not Found' }).fn).state().catch((x) => x);
    expect(a.message).toBe('HTTP 404');
    const b = await new ApiClient('', mockFetch(502, '<html>bad gateway</html>', 'Bad Gateway').fn).state().catch((x) => x);
    expect(b).toMatchObject({ status: 502, message: 'HTTP 502 Bad Gateway' });
  });

  it('turns network failures into ApiError(0)', async () => {
    const fn = vi.fn(async () => {
      throw new TypeError('Failed to fetch');
    });
    const e = await new ApiClient('', fn).pause().catch((x) => x);
    expect(e).toBeInstanceOf(ApiError);
    expect(e.status).toBe(0);
    expect(e.message).toMatch(/Failed to fetch/);
  });

  it('treats an ok:false body as a rejection even with 200', async () => {
    const e = await new ApiClient('', mockFetch(200, { ok: false, error: 'x', message: 'nope' }).fn).start().catch((x) => x);
    expect(e.message).toBe('nope');
  });
});

describe('response shapes', () => {
  it('reads GET /api/setpoints ranges as [min, max]', async () => {
    const body = {
      depth: 1, heading_deg: 10, surge: 0.5,
      ranges: { depth: { min: 0, max: 300, unit: 'm' }, heading_deg: { min: -360, max: 360, unit: 'deg' }, surge: { min: -1, max: 2, unit: 'm/s' } },
    }; // prettier-ignore
    const a = await new ApiClient('', mockFetch(200, body).fn).setpoints();
    expect(a.setpoints).toEqual({ depth: 1, heading_deg: 10, surge: 0.5 });
    expect(a.ranges).toEqual({ depth: [0, 300], heading_deg: [-360, 360], surge: [-1, 2] });
    expect(setpointsInfo({ ...body, ranges: {} }).ranges).toEqual({});
  });

  it('puts path parameters into the path, escaped', async () => {
    const m = mockFetch(200, ack('x'));
    await new ApiClient('', m.fn).setController('heading', 'pid');
    await new ApiClient('', m.fn).removeDisturbance('a/b c');
    expect(m.calls.map((c) => c.url)).toEqual(['/api/controllers/heading', '/api/disturbances/a%2Fb%20c']);
  });

  it('lists disturbances', async () => {
    const list = [{ id: 'a', kind: 'step', remaining_s: null, active: true }];
    expect(await new ApiClient('', mockFetch(200, { disturbances: list }).fn).disturbances()).toEqual(list);
  });

  it('lists scenarios', async () => {
    const m = mockFetch(200, { current: 'pool-depth', scenarios: [{ name: 'sea', description: 'waves' }] });
    expect(await new ApiClient('', m.fn).scenarios()).toEqual([{ name: 'sea', description: 'waves' }]);
  });

  it('reads GET /api/capabilities and refuses a malformed one with a clear message', async () => {
    const m = mockFetch(200, caps);
    const c = await new ApiClient('', m.fn).capabilities();
    expect(m.calls[0].url).toBe('/api/capabilities');
    expect(c.controller_modes).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect(c.thrust_limits_N).toEqual({ forward: 36, reverse: 29 });
    const bad = await new ApiClient('', mockFetch(200, { ...caps, joints: [{ name: 'q1' }] }).fn).capabilities().catch((x) => x);
    expect(bad).toBeInstanceOf(ApiError);
    expect(bad.message).toMatch(/capabilities: joints need/);
  });
});
