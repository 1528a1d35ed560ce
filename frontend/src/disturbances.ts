// Disturbance presets (page content: named, ready-made bodies) and the custom form's model,
// built from the kinds, fields, ranges, units and defaults of GET /api/capabilities.
import type { DisturbanceBody } from './api';
import { parseNumber } from './numbers';
import { checkDisturbance, isList, isNumeric, type CapField, type Capabilities, type DisturbanceKind } from './capabilities';

export const PAPER_K = '5*sin(0.1*t) + 6*cos(0.3*t)';

export interface Preset {
  id: string;
  label: string;
  hint: string;
  body: DisturbanceBody;
}

export const PRESETS: Preset[] = [
  {
    id: 'paper-z',
    label: 'Paper k(t) on Z, 20 s',
    hint: `heave force ${PAPER_K} N (body Z) for 20 s`,
    body: { kind: 'time_function', expression: PAPER_K, axis: 'Z', frame: 'body', t_off: 20 },
  },
  {
    id: 'paper-m',
    label: 'Paper k(t) on M, 20 s',
    hint: `pitch moment ${PAPER_K} N·m (body M) for 20 s, as in the paper`,
    body: { kind: 'time_function', expression: PAPER_K, axis: 'M', frame: 'body', t_off: 20 },
  },
  {
    id: 'jet',
    label: 'Water cannon burst',
    hint: 'horizontal water jet, 0.6 m/s along the bow, 8 s burst',
    body: { kind: 'water_jet', direction: [1, 0.3, 0], speed: 0.6, duration: 8, rise_time: 0.5 },
  },
  {
    id: 'jet-down',
    label: 'Vertical jet burst',
    hint: 'downward water jet, 0.5 m/s, 5 s burst',
    body: { kind: 'water_jet', direction: [0, 0, 1], speed: 0.5, duration: 5, rise_time: 0.5 },
  },
  {
    id: 'current',
    label: 'Current 0.3 m/s',
    hint: 'Gauss–Markov current, mean 0.3 m/s north, 0.1 m/s east',
    body: { kind: 'current', mean: [0.3, 0.1, 0] },
  },
  {
    id: 'waves',
    label: 'Waves',
    hint: 'wave forces on X, Y, Z (gain 10, ω_e 0.8 rad/s)',
    body: { kind: 'wave', axes: ['X', 'Y', 'Z'], gain: 10, damping: 0.1, omega_e: 0.8 },
  },
  {
    id: 'kick',
    label: 'Heave kick 120 N',
    hint: '120 N downward pulse for 2 s (large: asks first)',
    body: { kind: 'pulse', axis: 'Z', magnitude: 120, duration: 2, rise_time: 0.2, frame: 'body' },
  },
];

/** Disturbances that get a confirmation dialog first. */
export function isLarge(b: DisturbanceBody): string | null {
  const x = b as unknown as Record<string, unknown>;
  const mag = typeof x.magnitude === 'number' ? Math.abs(x.magnitude) : 0;
  if ((b.kind === 'step' || b.kind === 'pulse') && mag > 50) return `a ${b.kind} of ${mag} N (or N·m)`;
  if (b.kind === 'water_jet' && b.speed > 1.5) return `a ${b.speed} m/s water jet`;
  if (b.kind === 'current') {
    const s = Math.hypot(...(b.mean ?? [0, 0, 0]));
    if (s > 0.8) return `a ${s.toFixed(2)} m/s current`;
  }
  if (b.kind === 'wave' && (b.gain ?? 10) > 40) return `waves with gain ${b.gain}`;
  return null;
}

/** One input of the custom form: the server's description of the field and its starting text. */
export interface FormField {
  field: CapField;
  value: string;
}

/**
 * Starting text for required fields the server gives no default for (page content, like the
 * presets); clamped into the field's range and left out when the field has no such name.
 */
const SUGGESTED: Record<string, unknown> = {
  expression: PAPER_K,
  axis: 'Z',
  magnitude: 20,
  duration: 5,
  speed: 0.6,
  direction: [1, 0, 0],
};
/** Fields every kind shares go last in the form, after the kind's own. */
const COMMON = ['id', 't_on', 't_off'];

function text(v: unknown): string {
  if (v === null || v === undefined) return '';
  if (Array.isArray(v)) return v.join(', ');
  return String(v);
}

export function formFields(kind: DisturbanceKind): FormField[] {
  const own = kind.fields.filter((f) => f.name !== 'kind' && !COMMON.includes(f.name));
  const common = COMMON.map((n) => kind.fields.find((f) => f.name === n)).filter((f): f is CapField => !!f);
  return [...own, ...common].map((field) => {
    let v = field.default;
    if ((v === null || v === undefined) && field.required && field.name in SUGGESTED) v = SUGGESTED[field.name];
    if (typeof v === 'number') {
      if (field.minimum !== null) v = Math.max(field.minimum, v as number);
      if (field.maximum !== null) v = Math.min(field.maximum, v as number);
    }
    if (field.type === 'boolean' && (v === null || v === undefined)) v = false;
    return { field, value: text(v) };
  });
}

/**
 * Body from the form's raw strings. Empty fields are left out (server defaults). A number field
 * that does not read as a number (parseNumber: "abc", "3,5") throws a FormError naming the field;
 * ranges are not checked here: the server validates and its message is shown.
 */
export class FormError extends Error {}

function num(raw: string, field: string): number {
  const r = parseNumber(raw, field);
  if (!r.ok) throw new FormError(r.message);
  return r.value;
}

export function bodyFromForm(kind: DisturbanceKind, values: Record<string, string>): DisturbanceBody {
  const body: Record<string, unknown> = { kind: kind.kind };
  for (const f of kind.fields) {
    if (f.name === 'kind') continue;
    const raw = (values[f.name] ?? '').trim();
    if (raw === '') continue;
    if (isList(f)) {
      const items = raw.split(/[\s,;]+/).filter(Boolean);
      body[f.name] = f.options ? items.map((x) => x.toUpperCase()) : items.map((x) => num(x, f.name));
    } else if (isNumeric(f)) body[f.name] = num(raw, f.name);
    else if (f.type === 'boolean') body[f.name] = raw === 'true' || raw === 'on' || raw === '1';
    else body[f.name] = raw;
  }
  return body as unknown as DisturbanceBody;
}

/** Why a preset cannot be sent to this server (its values against the capability ranges); empty: fine. */
export function presetProblems(p: Preset, caps: Capabilities): string[] {
  return checkDisturbance(p.body as unknown as Record<string, unknown>, caps);
}

export function describeBody(b: DisturbanceBody): string {
  switch (b.kind) {
    case 'time_function':
      return `${b.expression} on ${b.axis ?? 'M'}`;
    case 'step':
      return `step ${b.magnitude} on ${b.axis ?? '?'}`;
    case 'pulse':
      return `pulse ${b.magnitude} on ${b.axis ?? '?'} for ${b.duration} s`;
    case 'wave':
      return b.axes ? `waves on ${b.axes.join('')}` : 'waves';
    case 'current':
      return `current [${(b.mean ?? [0, 0, 0]).join(', ')}] m/s`;
    case 'water_jet':
      return `water jet ${b.speed} m/s for ${b.duration} s`;
  }
}
