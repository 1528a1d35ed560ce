// REST client for docs/api.md. Every failure becomes an ApiError whose `message` is the
// server's one-line `message` (or a plain description when the server sent none).

import type { DisturbanceInfo, SessionState } from './telemetry';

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

export type Axis = 'X' | 'Y' | 'Z' | 'K' | 'M' | 'N';
export type Vec3 = [number, number, number];

interface Common {
  id?: string;
  t_on?: number;
  t_off?: number;
}
export type DisturbanceBody = Common &
  (
    | { kind: 'time_function'; expression: string; axis?: Axis; frame?: 'body' | 'ned' }
    | { kind: 'step'; axis?: Axis; magnitude: number; frame?: 'body' | 'ned' }
    | {
        kind: 'pulse';
        axis?: Axis;
        magnitude: number;
        duration: number;
        rise_time?: number;
        period?: number;
        frame?: 'body' | 'ned';
      }
    | {
        kind: 'wave';
        axes?: Axis[];
        gain?: number;
        damping?: number;
        omega_e?: number;
        drift_std?: number;
        drift_time_constant?: number;
        frame?: 'body' | 'ned';
      }
    | { kind: 'current'; mean: Vec3; mu?: number; sigma?: number; max_speed?: number; start_stationary?: boolean }
    | {
        kind: 'water_jet';
        direction: Vec3;
        speed: number;
        duration: number;
        rise_time?: number;
        period?: number;
        jitter?: number;
      }
  );

export interface Setpoints {
  depth: number;
  heading_deg: number;
  surge: number;
}
export type Range = [number, number];
export interface SetpointsInfo {
  setpoints: Setpoints;
  ranges: Record<keyof Setpoints, Range>;
}

export const DEFAULT_RANGES: Record<keyof Setpoints, Range> = {
  depth: [0, 300],
  heading_deg: [-360, 360],
  surge: [-1, 2],
};

export interface ArmInfo {
  joints: string[];
  angles_deg: number[];
  target_deg: number[];
  torques_Nm: number[];
  lower_deg: number[];
  upper_deg: number[];
  effort_Nm: number[];
  presets: Record<string, number[]>;
}

export const DEFAULT_ARM: ArmInfo = {
  joints: ['base_yaw', 'shoulder_pitch', 'elbow_pitch', 'wrist_roll'],
  angles_deg: [0, 0, 135, 0],
  target_deg: [0, 0, 135, 0],
  torques_Nm: [0, 0, 0, 0],
  lower_deg: [-90, -90, -143.2, -180],
  upper_deg: [90, 90, 143.2, 180],
  effort_Nm: [9, 9, 9, 5],
  presets: { stow: [0, 0, 135, 0], reach: [0, -30, -20, 0], grasp: [0, -60, -30, 90] },
};

export interface Scenario {
  name: string;
  description: string;
}

type FetchLike = (input: string, init?: RequestInit) => Promise<Response>;

function num(x: unknown): number | undefined {
  return typeof x === 'number' && Number.isFinite(x) ? x : undefined;
}
function numArray(x: unknown, n?: number): number[] | undefined {
  if (!Array.isArray(x) || !x.every((v) => typeof v === 'number')) return undefined;
  if (n !== undefined && x.length !== n) return undefined;
  return x as number[];
}
/** A range written as [lo, hi], {min, max}, {lo, hi} or {ge, le}. */
export function parseRange(x: unknown): Range | undefined {
  if (Array.isArray(x) && x.length === 2 && x.every((v) => typeof v === 'number')) return [x[0], x[1]];
  if (x && typeof x === 'object') {
    const o = x as Record<string, unknown>;
    const lo = num(o.min) ?? num(o.lo) ?? num(o.ge) ?? num(o.minimum) ?? num(o.lower);
    const hi = num(o.max) ?? num(o.hi) ?? num(o.le) ?? num(o.maximum) ?? num(o.upper);
    if (lo !== undefined && hi !== undefined) return [lo, hi];
  }
  return undefined;
}

/** GET /api/setpoints: the document says "current setpoints and the allowed ranges". */
export function parseSetpoints(body: unknown): SetpointsInfo {
  const b = (body ?? {}) as Record<string, unknown>;
  const sp = (b.setpoints ?? b) as Record<string, unknown>;
  const rangesIn = (b.ranges ?? b.limits ?? b.bounds ?? {}) as Record<string, unknown>;
  const ranges = { ...DEFAULT_RANGES };
  for (const k of Object.keys(ranges) as (keyof Setpoints)[]) {
    const r = parseRange(rangesIn[k]);
    if (r) ranges[k] = r;
  }
  return {
    setpoints: {
      depth: num(sp.depth) ?? 0,
      heading_deg: num(sp.heading_deg) ?? 0,
      surge: num(sp.surge) ?? 0,
    },
    ranges,
  };
}

const RAD = 180 / Math.PI;

/** GET /api/arm: "joint angles, targets, torques, limits, presets"; tolerant of field names. */
export function parseArm(body: unknown): ArmInfo {
  const b = (body ?? {}) as Record<string, unknown>;
  const out: ArmInfo = structuredClone(DEFAULT_ARM);
  const joints = b.joints ?? b.joint_names ?? b.names;
  if (Array.isArray(joints) && joints.every((j) => typeof j === 'string')) out.joints = joints as string[];
  const ang = numArray(b.joints_deg) ?? numArray(b.angles_deg) ?? numArray(b.q_deg) ?? numArray(b.position_deg);
  if (ang) out.angles_deg = ang;
  const tgt = numArray(b.target_deg) ?? numArray(b.targets_deg) ?? numArray(b.joint_targets_deg);
  if (tgt) out.target_deg = tgt;
  const tor = numArray(b.torques_Nm) ?? numArray(b.torque_Nm) ?? numArray(b.joint_torques_Nm) ?? numArray(b.torques_nm);
  if (tor) out.torques_Nm = tor;
  const lim = (b.limits_deg ?? b.limits ?? {}) as Record<string, unknown>;
  const limIsDeg = b.limits_deg !== undefined;
  const lower =
    numArray(b.lower_deg) ?? numArray(lim.lower_deg) ?? numArray(b.min_deg) ?? numArray(lim.min_deg);
  const upper =
    numArray(b.upper_deg) ?? numArray(lim.upper_deg) ?? numArray(b.max_deg) ?? numArray(lim.max_deg);
  // `limits_deg: {lower, upper}` is in degrees; a bare `limits: {lower, upper}` is read as radians (URDF)
  const lowerBare = numArray(lim.lower) ?? numArray(b.lower);
  const upperBare = numArray(lim.upper) ?? numArray(b.upper);
  const k = limIsDeg ? 1 : RAD;
  if (lower) out.lower_deg = lower;
  else if (lowerBare) out.lower_deg = lowerBare.map((v) => v * k);
  if (upper) out.upper_deg = upper;
  else if (upperBare) out.upper_deg = upperBare.map((v) => v * k);
  const pos = lim.position_deg ?? b.position_limits_deg ?? b.limits_deg ?? lim.joints_deg;
  if (Array.isArray(pos) && pos.every((r) => parseRange(r))) {
    const rs = pos.map((r) => parseRange(r)!);
    out.lower_deg = rs.map((r) => r[0]);
    out.upper_deg = rs.map((r) => r[1]);
  }
  const eff =
    numArray(b.effort_Nm) ?? numArray(lim.effort_Nm) ?? numArray(b.effort_limit_Nm) ??
    numArray(lim.effort) ?? numArray(b.effort_limit) ?? numArray(b.effort_limits_Nm) ?? numArray(lim.effort_limit_Nm);
  if (eff) out.effort_Nm = eff;
  if (b.presets && typeof b.presets === 'object') {
    const presets: Record<string, number[]> = {};
    for (const [k, v] of Object.entries(b.presets as Record<string, unknown>)) {
      const a = numArray(v) ?? numArray((v as Record<string, unknown>)?.joints_deg);
      if (a) presets[k] = a;
    }
    if (Object.keys(presets).length) out.presets = presets;
  }
  return out;
}

export function viewerUrlFrom(body: unknown): string | null | undefined {
  if (!body || typeof body !== 'object') return undefined;
  const b = body as Record<string, unknown>;
  for (const k of ['viewer_url', 'url', 'viewer']) {
    const v = b[k];
    if (typeof v === 'string') return v;
    if (v === null) return null;
    if (v && typeof v === 'object') {
      const inner = viewerUrlFrom(v);
      if (inner !== undefined) return inner;
    }
  }
  if (b.enabled === false) return null;
  return undefined;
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

  state(): Promise<SessionState> {
    return this.request('GET', '/api/state');
  }
  health(): Promise<{ status: string; sim_time: number; running: boolean }> {
    return this.request('GET', '/healthz');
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
  step(steps: number): Promise<Ack> {
    return this.request('POST', '/api/step', { steps });
  }
  setTimeScale(scale: number | null): Promise<Ack> {
    return this.request('PUT', '/api/time-scale', { scale });
  }
  async setpoints(): Promise<SetpointsInfo> {
    return parseSetpoints(await this.request('GET', '/api/setpoints'));
  }
  setSetpoints(sp: Partial<Setpoints>): Promise<Ack> {
    return this.request('PUT', '/api/setpoints', sp);
  }
  controllers(): Promise<Record<string, unknown>> {
    return this.request('GET', '/api/controllers');
  }
  setController(channel: 'depth' | 'heading', mode: string): Promise<Ack> {
    return this.request('PUT', `/api/controllers/${channel}`, { mode });
  }
  setGains(channel: 'depth' | 'heading', gains: Record<string, number>): Promise<Ack> {
    return this.request('PUT', `/api/controllers/${channel}/gains`, gains);
  }
  async disturbances(): Promise<DisturbanceInfo[]> {
    const b = await this.request<unknown>('GET', '/api/disturbances');
    if (Array.isArray(b)) return b as DisturbanceInfo[];
    const o = (b ?? {}) as Record<string, unknown>;
    const list = o.disturbances ?? o.active ?? o.items;
    return Array.isArray(list) ? (list as DisturbanceInfo[]) : [];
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
    return this.request('PUT', '/api/arm', { joints_deg });
  }
  armPreset(name: string): Promise<Ack> {
    return this.request('POST', '/api/arm/preset', { name });
  }
  async scenarios(): Promise<Scenario[]> {
    const b = await this.request<unknown>('GET', '/api/scenarios');
    const list = Array.isArray(b) ? b : ((b as Record<string, unknown>)?.scenarios as unknown[]) ?? [];
    return list.map((s) =>
      typeof s === 'string'
        ? { name: s, description: '' }
        : { name: String((s as Scenario).name), description: String((s as Scenario).description ?? '') },
    );
  }
  loadScenario(name: string): Promise<Ack> {
    return this.request('POST', '/api/scenarios/load', { name });
  }
  setCompare(enabled: boolean): Promise<Ack> {
    return this.request('PUT', '/api/compare', { enabled });
  }
  events(since?: number): Promise<unknown> {
    return this.request('GET', since === undefined ? '/api/events' : `/api/events?since=${since}`);
  }
  /** GET /api/viewer when the backend has it; undefined when it does not (404). */
  async viewer(): Promise<string | null | undefined> {
    try {
      return viewerUrlFrom(await this.request('GET', '/api/viewer'));
    } catch (e) {
      if (e instanceof ApiError && (e.status === 404 || e.status === 405)) return undefined;
      throw e;
    }
  }
}
