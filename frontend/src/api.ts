// REST client for docs/api.md, typed end to end by the generated OpenAPI types
// (src/api/schema.d.ts, `npm run gen:api`): each method's path, request body and reply are the
// document's. Every failure becomes an ApiError whose `message` is the server's one-line
// `message` (ErrorBody; or a plain description when the server sent none).

import type { components, paths } from './api/schema';
import { parseCapabilities, type Capabilities } from './capabilities';

type Schemas = components['schemas'];
type Method = 'get' | 'put' | 'post' | 'patch' | 'delete';
/** The 200 body of `method path` in the OpenAPI document. */
export type Reply<P extends keyof paths, M extends Method> = paths[P][M] extends {
  responses: { 200: { content: { 'application/json': infer R } } };
}
  ? R
  : never;
/** The JSON request body of `method path`, or never when it takes none. */
export type RequestBody<P extends keyof paths, M extends Method> = paths[P][M] extends {
  requestBody: { content: { 'application/json': infer B } };
}
  ? B
  : never;

export type DisturbanceBody = RequestBody<'/api/disturbances', 'post'>;
export type SetpointsBody = Schemas['SetpointsBody'];
export type GainsBody = Schemas['GainsBody'];
export type Channel = Schemas['ModeSet']['channel'];
export type Mode = Schemas['ModeBody']['mode'];
export type Setpoints = Schemas['Setpoints'];
export type Arm = Schemas['Arm'];
export type Scenario = Schemas['ScenarioInfo'];
export type Disturbance = Schemas['Disturbance'];
export type SessionState = Schemas['State'];
export type ErrorBody = Schemas['ErrorBody'];
export type Range = [number, number];
export interface SetpointsInfo {
  setpoints: Setpoints;
  ranges: Partial<Record<keyof Setpoints, Range>>;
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

type FetchLike = (input: string, init?: RequestInit) => Promise<Response>;

/** GET /api/setpoints with its ranges as [min, max]. */
export function setpointsInfo(v: Reply<'/api/setpoints', 'get'>): SetpointsInfo {
  const ranges: SetpointsInfo['ranges'] = {};
  for (const k of ['depth', 'heading_deg', 'surge'] as const) {
    const r = v.ranges[k];
    if (r) ranges[k] = [r.min, r.max];
  }
  return { setpoints: { depth: v.depth, heading_deg: v.heading_deg, surge: v.surge }, ranges };
}

function parseJson(text: string): unknown {
  if (!text) return undefined;
  try {
    return JSON.parse(text);
  } catch {
    return undefined;
  }
}

/** Every API error is an ErrorBody; anything else (a proxy's page) gets the status line. */
function errorOf(res: Response, parsed: unknown): ApiError {
  const p = (parsed ?? {}) as Partial<ErrorBody>;
  const message = typeof p.message === 'string' && p.message ? p.message : `HTTP ${res.status}${res.statusText ? ' ' + res.statusText : ''}`;
  return new ApiError(res.status, typeof p.error === 'string' ? p.error : `http_${res.status}`, message, p.detail);
}

export type AuthorityView = Reply<'/api/lease', 'get'>;

export class ApiClient {
  private readonly base: string;
  private readonly fetchImpl: FetchLike;
  private readonly auth: () => Record<string, string>;

  /** `auth`: the token and lease headers of every request (src/auth.ts). */
  constructor(base = '', fetchImpl?: FetchLike, auth: () => Record<string, string> = () => ({})) {
    this.base = base.replace(/\/$/, '');
    this.fetchImpl = fetchImpl ?? ((input, init) => fetch(input, init));
    this.auth = auth;
  }

  /** `keepalive`: the request outlives the page (a replay view closed as the page goes away). */
  async request<T = unknown>(method: string, path: string, body?: unknown, opts: { keepalive?: boolean } = {}): Promise<T> {
    const init: RequestInit = { method, headers: { Accept: 'application/json', ...this.auth() } };
    if (opts.keepalive) init.keepalive = true;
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
    const parsed = parseJson(text);
    if (!res.ok) throw errorOf(res, parsed);
    if (parsed === undefined && text) throw new ApiError(res.status, 'bad_response', `unreadable response from ${path}`);
    const obj = parsed as Record<string, unknown> | undefined;
    if (obj && obj.ok === false) {
      throw new ApiError(res.status, String(obj.error ?? 'rejected'), String(obj.message ?? 'rejected'), obj.detail);
    }
    return parsed as T;
  }

  /** A GET whose body is not one JSON document (a download, the replay's NDJSON stream): the
   *  2xx Response with the page's headers (a plain link would not carry the bearer token);
   *  failures as `request`'s. `signal` aborts it (a seek restarts the replay). */
  async raw(path: string, signal?: AbortSignal): Promise<Response> {
    let res: Response;
    try {
      res = await this.fetchImpl(this.base + path, { method: 'GET', headers: { ...this.auth() }, signal });
    } catch (e) {
      if ((e as Error)?.name === 'AbortError') throw e;
      throw new ApiError(0, 'network', `network error: ${(e as Error)?.message ?? String(e)}`);
    }
    if (!res.ok) throw errorOf(res, parseJson(await res.text().catch(() => '')));
    return res;
  }

  /** `method path` typed by the OpenAPI document; `{name}` segments of the path come from `params`. */
  call<P extends keyof paths, M extends Method>(
    method: M,
    path: P,
    ...[body, params]: RequestBody<P, M> extends never ? [undefined?, Record<string, string>?] : [RequestBody<P, M>, Record<string, string>?]
  ): Promise<Reply<P, M>> {
    const url = String(path).replace(/\{(\w+)\}/g, (_, k: string) => encodeURIComponent(params?.[k] ?? ''));
    return this.request(method.toUpperCase(), url, body);
  }

  async capabilities(): Promise<Capabilities> {
    const body = await this.call('get', '/api/capabilities');
    try {
      return parseCapabilities(body);
    } catch (e) {
      throw new ApiError(200, 'bad_response', (e as Error).message);
    }
  }
  state() {
    return this.call('get', '/api/state');
  }
  start() {
    return this.call('post', '/api/start');
  }
  pause() {
    return this.call('post', '/api/pause');
  }
  reset() {
    return this.call('post', '/api/reset');
  }
  step(steps: number) {
    return this.call('post', '/api/step', { steps });
  }
  setTimeScale(scale: number | null) {
    return this.call('put', '/api/time-scale', { scale });
  }
  async setpoints(): Promise<SetpointsInfo> {
    return setpointsInfo(await this.call('get', '/api/setpoints'));
  }
  setSetpoints(sp: SetpointsBody) {
    return this.call('put', '/api/setpoints', sp);
  }
  setController(channel: Channel, mode: string) {
    return this.call('put', '/api/controllers/{channel}', { mode: mode as Mode }, { channel });
  }
  setGains(channel: Channel, gains: GainsBody) {
    return this.call('put', '/api/controllers/{channel}/gains', gains, { channel });
  }
  async disturbances(): Promise<Disturbance[]> {
    return (await this.call('get', '/api/disturbances')).disturbances;
  }
  addDisturbance(body: DisturbanceBody) {
    return this.call('post', '/api/disturbances', body);
  }
  removeDisturbance(id: string) {
    return this.call('delete', '/api/disturbances/{id}', undefined, { id });
  }
  clearDisturbances() {
    return this.call('delete', '/api/disturbances');
  }
  arm(): Promise<Arm> {
    return this.call('get', '/api/arm');
  }
  setArm(joints_deg: number[]) {
    return this.call('put', '/api/arm', { joints_deg: joints_deg as RequestBody<'/api/arm', 'put'>['joints_deg'] });
  }
  armPreset(name: string) {
    return this.call('post', '/api/arm/preset', { name });
  }
  async scenarios(): Promise<Scenario[]> {
    return (await this.call('get', '/api/scenarios')).scenarios;
  }
  loadScenario(name: string) {
    return this.call('post', '/api/scenarios/load', { name });
  }
  setCompare(enabled: boolean) {
    return this.call('put', '/api/compare', { enabled });
  }
  /** compare's fourth plant (docs/api.md "A policy in compare"): `source` module:callable or a model file name */
  loadPolicy(body: RequestBody<'/api/policy', 'put'>) {
    return this.call('put', '/api/policy', body);
  }
  unloadPolicy() {
    return this.call('delete', '/api/policy');
  }
  // command authority (docs/api.md): who holds control, take it, renew it, give it back
  lease(): Promise<AuthorityView> {
    return this.call('get', '/api/lease');
  }
  takeLease(name: string, force = false) {
    return this.call('post', '/api/lease', { name, force });
  }
  heartbeat() {
    return this.call('post', '/api/lease/heartbeat');
  }
  releaseLease() {
    return this.call('delete', '/api/lease');
  }
}
