// REST client for docs/api.md. Request bodies are the generated OpenAPI types (src/api/schema.d.ts,
// `npm run gen:api`); responses the document still describes as bare objects are read in the one
// shape the server sends. Every failure becomes an ApiError whose `message` is the server's
// one-line `message` (or a plain description when the server sent none).

import type { components, paths } from './api/schema';
import { parseCapabilities, type Capabilities } from './capabilities';
import type { DisturbanceInfo, SessionState } from './telemetry';

type Schemas = components['schemas'];
export type DisturbanceBody =
  | Schemas['TimeFunctionSpec']
  | Schemas['StepSpec']
  | Schemas['PulseSpec']
  | Schemas['WaveSpec']
  | Schemas['CurrentSpec']
  | Schemas['WaterJetSpec'];
export type SetpointsBody = Schemas['SetpointsBody'];
export type GainsBody = Schemas['GainsBody'];
export type Channel = paths['/api/controllers/{channel}']['put'] extends { parameters: { path: { channel: infer C } } } ? C : never;
export type Mode = Schemas['ModeBody']['mode'];

export interface Ack<R = unknown> {
  ok: true;
  seq: number;
  command: string;
  applied_at_sim_time: number | null;
  result?: R;
  [k: string]: unknown;
}

export class ApiError extends Error {
  readonly status: number;
  readonly error: string;
  readonly detail: unknown;
  constructor(status: number, error: string, message: string, detail?: unknown) {
    super(message);
    this.name = 'ApiError';
    this.status = status;
    this.error = error;
    this.detail = detail;
  }
}

export interface Setpoints {
  depth: number;
  heading_deg: number;
  surge: number;
}
export type Range = [number, number];
export interface SetpointsInfo {
  setpoints: Setpoints;
  ranges: Partial<Record<keyof Setpoints, Range>>;
}

export interface ArmInfo {
  angles_deg: number[];
  target_deg: number[];
  torques_Nm: number[];
  lower_deg: number[];
  upper_deg: number[];
  effort_Nm: number[];
  presets: Record<string, number[]>;
}

export interface Scenario {
  name: string;
  description: string;
}

type FetchLike = (input: string, init?: RequestInit) => Promise<Response>;

const isNum = (x: unknown): x is number => typeof x === 'number' && Number.isFinite(x);
function nums(x: unknown): number[] {
  return Array.isArray(x) && x.every(isNum) ? (x as number[]) : [];
}

/** GET /api/setpoints: `{depth, heading_deg, surge, ranges: {depth: {min, max, unit}, ...}}` */
export function parseSetpoints(body: unknown): SetpointsInfo {
  const b = (body ?? {}) as Record<string, unknown>;
  const rangesIn = (b.ranges ?? {}) as Record<string, { min?: unknown; max?: unknown }>;
  const ranges: SetpointsInfo['ranges'] = {};
  for (const k of ['depth', 'heading_deg', 'surge'] as const) {
    const r = rangesIn[k];
    if (r && isNum(r.min) && isNum(r.max)) ranges[k] = [r.min, r.max];
  }
  const num = (x: unknown) => (isNum(x) ? x : NaN);
  return { setpoints: { depth: num(b.depth), heading_deg: num(b.heading_deg), surge: num(b.surge) }, ranges };
}

/** GET /api/arm: `{joints_deg, target_deg, torques_Nm, limits_deg: {lower, upper}, effort_limit_Nm, presets}` */
export function parseArm(body: unknown): ArmInfo {
  const b = (body ?? {}) as Record<string, unknown>;
  const lim = (b.limits_deg ?? {}) as Record<string, unknown>;
  const presets: Record<string, number[]> = {};
  if (b.presets && typeof b.presets === 'object')
    for (const [k, v] of Object.entries(b.presets as Record<string, unknown>)) if (nums(v).length) presets[k] = nums(v);
  return {
    angles_deg: nums(b.joints_deg),
    target_deg: nums(b.target_deg),
    torques_Nm: nums(b.torques_Nm),
    lower_deg: nums(lim.lower),
    upper_deg: nums(lim.upper),
    effort_Nm: nums(b.effort_limit_Nm),
    presets,
  };
}

export class ApiClient {
  private readonly base: string;
  private readonly fetchImpl: FetchLike;

  constructor(base = '', fetchImpl?: FetchLike) {
    this.base = base.replace(/\/$/, '');
    this.fetchImpl = fetchImpl ?? ((input, init) => fetch(input, init));
  }

  async request<T = unknown>(method: string, path: string, body?: unknown): Promise<T> {
    const init: RequestInit = { method, headers: { Accept: 'application/json' } };
    if (body !== undefined) {
      init.body = JSON.stringify(body);
      (init.headers as Record<string, string>)['Content-Type'] = 'application/json';
    }
    let res: Response;
    try {
      res = await this.fetchImpl(this.base + path, init);
    } catch (e) {
      throw new ApiError(0, 'network', `network error: ${(e as Error)?.message ?? String(e)}`);
    }
    const text = await res.text();
    let parsed: unknown = undefined;
    if (text) {
      try {
        parsed = JSON.parse(text);
      } catch {
        parsed = undefined;
      }
    }
    if (!res.ok) {
      const p = (parsed ?? {}) as Record<string, unknown>;
      let message = typeof p.message === 'string' && p.message ? p.message : '';
      if (!message && typeof p.detail === 'string') message = p.detail;
      if (!message) message = `HTTP ${res.status}${res.statusText ? ' ' + res.statusText : ''}`;
      throw new ApiError(res.status, typeof p.error === 'string' ? p.error : `http_${res.status}`, message, p.detail);
    }
    if (parsed === undefined && text) throw new ApiError(res.status, 'bad_response', `unreadable response from ${path}`);
    const obj = parsed as Record<string, unknown> | undefined;
    if (obj && obj.ok === false) {
      throw new ApiError(res.status, String(obj.error ?? 'rejected'), String(obj.message ?? 'rejected'), obj.detail);
    }
    return parsed as T;
  }

  async capabilities(): Promise<Capabilities> {
    const body = await this.request('GET', '/api/capabilities');
    try {
      return parseCapabilities(body);
    } catch (e) {
      throw new ApiError(200, 'bad_response', (e as Error).message);
    }
  }
  state(): Promise<SessionState> {
    return this.request('GET', '/api/state');
  }
  start(): Promise<Ack> {
    return this.request('POST', '/api/start');
  }
  pause(): Promise<Ack> {
    return this.request('POST', '/api/pause');
  }
  reset(): Promise<Ack> {
    return this.request('POST', '/api/reset');
  }
  step(steps: Schemas['StepBody']['steps']): Promise<Ack> {
    return this.request('POST', '/api/step', { steps } satisfies Schemas['StepBody']);
  }
  setTimeScale(scale: Schemas['TimeScaleBody']['scale']): Promise<Ack> {
    return this.request('PUT', '/api/time-scale', { scale } satisfies Schemas['TimeScaleBody']);
  }
  async setpoints(): Promise<SetpointsInfo> {
    return parseSetpoints(await this.request('GET', '/api/setpoints'));
  }
  setSetpoints(sp: SetpointsBody): Promise<Ack> {
    return this.request('PUT', '/api/setpoints', sp);
  }
  setController(channel: Channel, mode: string): Promise<Ack> {
    return this.request('PUT', `/api/controllers/${channel}`, { mode: mode as Mode } satisfies Schemas['ModeBody']);
  }
  setGains(channel: Channel, gains: GainsBody): Promise<Ack> {
    return this.request('PUT', `/api/controllers/${channel}/gains`, gains);
  }
  /** GET /api/disturbances: `{disturbances: [...]}` */
  async disturbances(): Promise<DisturbanceInfo[]> {
    const b = await this.request<{ disturbances?: unknown }>('GET', '/api/disturbances');
    return Array.isArray(b?.disturbances) ? (b.disturbances as DisturbanceInfo[]) : [];
  }
  addDisturbance(body: DisturbanceBody): Promise<Ack<{ id: string }>> {
    return this.request('POST', '/api/disturbances', body);
  }
  removeDisturbance(id: string): Promise<Ack> {
    return this.request('DELETE', `/api/disturbances/${encodeURIComponent(id)}`);
  }
  clearDisturbances(): Promise<Ack> {
    return this.request('DELETE', '/api/disturbances');
  }
  async arm(): Promise<ArmInfo> {
    return parseArm(await this.request('GET', '/api/arm'));
  }
  setArm(joints_deg: number[]): Promise<Ack> {
    return this.request('PUT', '/api/arm', { joints_deg } as Schemas['ArmTargetBody']);
  }
  armPreset(name: string): Promise<Ack> {
    return this.request('POST', '/api/arm/preset', { name } satisfies Schemas['ArmPresetBody']);
  }
  /** GET /api/scenarios: `{current, scenarios: [{name, description}]}` */
  async scenarios(): Promise<Scenario[]> {
    const b = await this.request<{ scenarios?: unknown }>('GET', '/api/scenarios');
    const list = Array.isArray(b?.scenarios) ? (b.scenarios as Partial<Scenario>[]) : [];
    return list.map((s) => ({ name: String(s.name), description: String(s.description ?? '') }));
  }
  loadScenario(name: string): Promise<Ack> {
    return this.request('POST', '/api/scenarios/load', { name } satisfies Schemas['ScenarioLoadBody']);
  }
  setCompare(enabled: boolean): Promise<Ack> {
    return this.request('PUT', '/api/compare', { enabled } satisfies Schemas['CompareBody']);
  }
}
