// Disturbance presets and the custom form's field model (docs/api.md "Disturbance bodies").
import type { DisturbanceBody } from './api';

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
    const s = Math.hypot(...b.mean);
    if (s > 0.8) return `a ${s.toFixed(2)} m/s current`;
  }
  if (b.kind === 'wave' && (b.gain ?? 10) > 40) return `waves with gain ${b.gain}`;
  return null;
}

export type FieldType = 'number' | 'text' | 'axis' | 'axes' | 'frame' | 'vec3' | 'bool';
export interface Field {
  name: string;
  type: FieldType;
  label: string;
  value: string;
  unit?: string;
}

const common = (): Field[] => [
  { name: 'id', type: 'text', label: 'id', value: '' },
  { name: 't_on', type: 'number', label: 't_on', value: '0', unit: 's from now' },
  { name: 't_off', type: 'number', label: 't_off', value: '', unit: 's from now, empty = open' },
];

export const KINDS: Record<string, Field[]> = {
  time_function: [
    { name: 'expression', type: 'text', label: 'k(t)', value: PAPER_K },
    { name: 'axis', type: 'axis', label: 'axis', value: 'Z' },
    { name: 'frame', type: 'frame', label: 'frame', value: 'body' },
  ],
  step: [
    { name: 'axis', type: 'axis', label: 'axis', value: 'Z' },
    { name: 'magnitude', type: 'number', label: 'magnitude', value: '20', unit: 'N or N·m' },
    { name: 'frame', type: 'frame', label: 'frame', value: 'body' },
  ],
  pulse: [
    { name: 'axis', type: 'axis', label: 'axis', value: 'Z' },
    { name: 'magnitude', type: 'number', label: 'magnitude', value: '30', unit: 'N or N·m' },
    { name: 'duration', type: 'number', label: 'duration', value: '2', unit: 's' },
    { name: 'rise_time', type: 'number', label: 'rise time', value: '0.2', unit: 's' },
    { name: 'period', type: 'number', label: 'period', value: '', unit: 's, empty = once' },
    { name: 'frame', type: 'frame', label: 'frame', value: 'body' },
  ],
  wave: [
    { name: 'axes', type: 'axes', label: 'axes', value: 'X,Y,Z' },
    { name: 'gain', type: 'number', label: 'gain', value: '10' },
    { name: 'damping', type: 'number', label: 'damping', value: '0.1' },
    { name: 'omega_e', type: 'number', label: 'ω_e', value: '0.8', unit: 'rad/s' },
    { name: 'drift_std', type: 'number', label: 'drift std', value: '0' },
    { name: 'drift_time_constant', type: 'number', label: 'drift τ', value: '60', unit: 's' },
    { name: 'frame', type: 'frame', label: 'frame', value: 'ned' },
  ],
  current: [
    { name: 'mean', type: 'vec3', label: 'mean n,e,d', value: '0.3, 0, 0', unit: 'm/s' },
    { name: 'mu', type: 'number', label: 'μ', value: '0.05', unit: '1/s' },
    { name: 'sigma', type: 'number', label: 'σ', value: '0.02' },
    { name: 'max_speed', type: 'number', label: 'max speed', value: '1.5', unit: 'm/s' },
    { name: 'start_stationary', type: 'bool', label: 'start stationary', value: 'false' },
  ],
  water_jet: [
    { name: 'direction', type: 'vec3', label: 'direction n,e,d', value: '1, 0, 0' },
    { name: 'speed', type: 'number', label: 'speed', value: '0.6', unit: 'm/s (0..5)' },
    { name: 'duration', type: 'number', label: 'duration', value: '5', unit: 's' },
    { name: 'rise_time', type: 'number', label: 'rise time', value: '0.2', unit: 's' },
    { name: 'period', type: 'number', label: 'period', value: '', unit: 's, empty = once' },
    { name: 'jitter', type: 'number', label: 'jitter', value: '0' },
  ],
};

export function fieldsFor(kind: string): Field[] {
  return [...(KINDS[kind] ?? []).map((f) => ({ ...f })), ...common()];
}

/**
 * Body from the form's raw strings. Empty fields are left out (server defaults). Values are
 * not range-checked here: the server validates and its message is shown.
 */
export function bodyFromForm(kind: string, values: Record<string, string>): DisturbanceBody {
  const body: Record<string, unknown> = { kind };
  for (const f of fieldsFor(kind)) {
    const raw = (values[f.name] ?? '').trim();
    if (raw === '') continue;
    switch (f.type) {
      case 'number':
        body[f.name] = Number(raw);
        break;
      case 'vec3':
        body[f.name] = raw.split(/[\s,;]+/).filter(Boolean).map(Number);
        break;
      case 'axes':
        body[f.name] = raw.split(/[\s,;]+/).filter(Boolean).map((s) => s.toUpperCase());
        break;
      case 'bool':
        body[f.name] = raw === 'true' || raw === 'on' || raw === '1';
        break;
      default:
        body[f.name] = raw;
    }
  }
  return body as unknown as DisturbanceBody;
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
      return `waves on ${(b.axes ?? ['X', 'Y', 'Z']).join('')}`;
    case 'current':
      return `current [${b.mean.join(', ')}] m/s`;
    case 'water_jet':
      return `water jet ${b.speed} m/s for ${b.duration} s`;
  }
}
