// Reading numbers the operator typed, and deciding when a setpoint change needs a second look.
// Locale-proof: only a point is a decimal separator. "3,5" is refused (never read as 35 or 3.5),
// and so is anything else `Number()` would quietly turn into a value ("", "0x10", "1e", " ").

export type Parsed = { ok: true; value: number } | { ok: false; message: string };

const NUMBER = /^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/;

/** Parse one decimal number; `what` names the field in the message. */
export function parseNumber(raw: string, what = 'value'): Parsed {
  const s = raw.trim();
  if (s === '') return { ok: false, message: `${what}: enter a number` };
  if (/^[+-]?\d*,\d+$/.test(s) || /^[+-]?\d{1,3}(\.\d{3})*,\d+$/.test(s))
    return { ok: false, message: `${what}: "${s}" uses a comma; write the decimal point as "." (e.g. ${s.replace(/\./g, '').replace(',', '.')})` };
  if (!NUMBER.test(s)) return { ok: false, message: `${what}: "${s}" is not a number` };
  const v = Number(s);
  if (!Number.isFinite(v)) return { ok: false, message: `${what}: "${s}" is out of range` };
  return { ok: true, value: v };
}

/**
 * The step beyond which a setpoint change asks for confirmation, per setpoint, in its unit.
 * Presentation choices (the steppers' steps stay well below them): 2 m of depth, 45° of heading,
 * 0.3 m/s of surge.
 */
export const JUMP_THRESHOLDS: Readonly<Record<string, number>> = { depth: 2, heading_deg: 45, surge: 0.3 };

/** The size of the change from `from` to `to`; heading wraps (350° → 10° is 20°). */
export function jumpSize(key: string, from: number, to: number): number {
  if (!Number.isFinite(from)) return 0;
  const d = Math.abs(to - from);
  return key === 'heading_deg' ? Math.min(d % 360, 360 - (d % 360)) : d;
}

/** True when changing `key` from `from` to `to` needs the operator's confirmation. */
export function needsConfirm(key: string, from: number, to: number, thresholds = JUMP_THRESHOLDS): boolean {
  const t = thresholds[key];
  return t !== undefined && jumpSize(key, from, to) > t;
}
