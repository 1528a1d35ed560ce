// GET /api/capabilities: every list and limit the page offers the operator (controller modes,
// disturbance kinds with their fields' ranges, units and defaults, thrust and joint limits,
// arm presets, setpoint ranges, scenarios). The page hard-codes none of them.

import type { Range, Setpoints } from './api';
import type { components } from './api/schema';

type Schemas = components['schemas'];
export type Capabilities = Schemas['Capabilities'];
export type CapField = Schemas['FieldCapability'];
export type DisturbanceKind = Schemas['DisturbanceKind'];
export type Joint = Schemas['JointCapability'];

class CapabilitiesError extends Error {}

function need(ok: unknown, what: string): void {
  if (!ok) throw new CapabilitiesError(`GET /api/capabilities: ${what}`);
}
const isNum = (x: unknown): x is number => typeof x === 'number' && Number.isFinite(x);
const isStrList = (x: unknown): x is string[] => Array.isArray(x) && x.every((s) => typeof s === 'string');
const isRange = (x: unknown): x is Range => Array.isArray(x) && x.length === 2 && x.every(isNum) && x[0] <= x[1];

/** Check the body's shape; a server that sends something else gets a clear error, not a half-built page. */
export function parseCapabilities(body: unknown): Capabilities {
  const b = body as Capabilities;
  need(b && typeof b === 'object', 'not an object');
  need(isStrList(b.controller_modes) && b.controller_modes.length > 0, 'controller_modes must be a non-empty list of names');
  need(isStrList(b.channels), 'channels must be a list of names');
  need(Array.isArray(b.disturbance_kinds), 'disturbance_kinds must be a list');
  for (const k of b.disturbance_kinds) {
    need(typeof k?.kind === 'string' && Array.isArray(k.fields), 'each disturbance kind needs kind and fields');
    for (const f of k.fields) need(typeof f?.name === 'string' && typeof f.type === 'string', `${k.kind}: each field needs name and type`);
  }
  need(isNum(b.thrust_limits_N?.forward) && isNum(b.thrust_limits_N?.reverse), 'thrust_limits_N needs forward and reverse');
  need(Array.isArray(b.joints) && b.joints.every((j) => typeof j?.name === 'string' && isNum(j.lower_deg) && isNum(j.upper_deg) && isNum(j.effort_Nm)), 'joints need name, lower_deg, upper_deg, effort_Nm'); // prettier-ignore
  need(isStrList(b.arm_presets), 'arm_presets must be a list of names');
  const sl = b.setpoint_limits;
  need(sl && isRange(sl.depth_m) && isRange(sl.heading_deg) && isRange(sl.surge_m_s), 'setpoint_limits needs depth_m, heading_deg, surge_m_s as [lo, hi]');
  need(isStrList(b.scenarios ?? []), 'scenarios must be a list of names');
  return {
    ...b,
    disturbance_kinds: b.disturbance_kinds.map((k) => ({
      kind: k.kind,
      description: String(k.description ?? ''),
      fields: k.fields.map((f) => ({
        name: f.name,
        type: f.type,
        unit: f.unit ?? null,
        minimum: isNum(f.minimum) ? f.minimum : null,
        maximum: isNum(f.maximum) ? f.maximum : null,
        default: f.default ?? null,
        required: Boolean(f.required),
        options: isStrList(f.options) ? f.options : null,
        description: f.description ?? null,
        length: Array.isArray(f.length) && f.length.length === 2 && f.length.every(isNum) ? [f.length[0], f.length[1]] : null,
      })),
    })),
    scenarios: b.scenarios ?? [],
  };
}

/** The setpoint ranges keyed like the setpoints (PUT /api/setpoints). */
export function setpointRanges(c: Capabilities): Record<keyof Setpoints, Range> {
  return { depth: c.setpoint_limits.depth_m, heading_deg: c.setpoint_limits.heading_deg, surge: c.setpoint_limits.surge_m_s };
}

export function kindOf(c: Capabilities | null, kind: string): DisturbanceKind | undefined {
  return c?.disturbance_kinds.find((k) => k.kind === kind);
}

/** A field entered as a comma-separated list (a vector such as a current's mean, or a list of axes). */
export function isList(f: CapField): boolean {
  return f.length !== null;
}
export function isNumeric(f: CapField): boolean {
  return f.type === 'number' || f.type === 'integer';
}

/** "0 … 500 N", "m/s", "" */
export function rangeText(f: CapField): string {
  const lo = f.minimum, hi = f.maximum; // prettier-ignore
  const r = lo !== null && hi !== null ? `${lo} … ${hi}` : lo !== null ? `≥ ${lo}` : hi !== null ? `≤ ${hi}` : '';
  return [r, f.unit ?? ''].filter(Boolean).join(' ');
}

/**
 * Problems of a disturbance body against the server's description of its kind: unknown kind or
 * field, a missing required field, a number outside its range, a choice not offered.
 */
export function checkDisturbance(body: Record<string, unknown>, c: Capabilities): string[] {
  const k = kindOf(c, String(body.kind));
  if (!k) return [`unknown disturbance kind ${JSON.stringify(body.kind)}`];
  const out: string[] = [];
  const byName = new Map(k.fields.map((f) => [f.name, f]));
  for (const name of Object.keys(body)) if (name !== 'kind' && !byName.has(name)) out.push(`${name}: not a field of ${k.kind}`);
  for (const f of k.fields) {
    const v = body[f.name];
    if (v === undefined || v === null) {
      if (f.required) out.push(`${f.name}: required`);
      continue;
    }
    if (isList(f) !== Array.isArray(v)) {
      out.push(`${f.name}: ${isList(f) ? 'a list' : 'a single value'} expected`);
      continue;
    }
    const items = Array.isArray(v) ? v : [v];
    if (f.length && (items.length < f.length[0] || items.length > f.length[1]))
      out.push(`${f.name}: ${items.length} items, ${f.length[0] === f.length[1] ? f.length[0] : `${f.length[0]} to ${f.length[1]}`} expected`);
    for (const x of items) {
      if (isNumeric(f)) {
        if (typeof x !== 'number' || !Number.isFinite(x)) out.push(`${f.name}: ${JSON.stringify(x)} is not a number`);
        else if (f.type === 'integer' && !Number.isInteger(x)) out.push(`${f.name}: ${x} is not an integer`);
        else if (f.minimum !== null && x < f.minimum) out.push(`${f.name}: ${x} is below ${f.minimum}`);
        else if (f.maximum !== null && x > f.maximum) out.push(`${f.name}: ${x} is above ${f.maximum}`);
      } else if (f.options && !f.options.includes(String(x))) out.push(`${f.name}: ${JSON.stringify(x)} is not one of ${f.options.join(', ')}`);
      else if (f.type === 'boolean' && typeof x !== 'boolean') out.push(`${f.name}: ${JSON.stringify(x)} is not true or false`);
    }
  }
  return out;
}
