import { describe, expect, it } from 'vitest';
import { jumpSize, needsConfirm, parseNumber } from '../src/numbers';

describe('parseNumber', () => {
  it('reads plain decimal numbers with a point', () => {
    for (const [raw, v] of [['3.5', 3.5], [' -2 ', -2], ['+0.25', 0.25], ['.5', 0.5], ['5.', 5], ['1e2', 100], ['-1.5E-1', -0.15], ['0', 0]] as const)
      expect(parseNumber(raw)).toEqual({ ok: true, value: v });
  });
  it('refuses a decimal comma instead of reading 35 or 3.5', () => {
    const r = parseNumber('3,5', 'depth');
    expect(r.ok).toBe(false);
    if (!r.ok) expect(r.message).toMatch(/depth: "3,5" uses a comma.*3\.5/);
    expect(parseNumber('1.234,5').ok).toBe(false);
    expect(parseNumber(',5').ok).toBe(false);
  });
  it("refuses what Number() would quietly accept or turn into NaN", () => {
    for (const raw of ['', '   ', 'abc', '0x10', '1e', '3.5m', '--1', 'Infinity', 'NaN', '1 2', '1e999'])
      expect(parseNumber(raw).ok, raw).toBe(false);
    const r = parseNumber('abc', 't_on');
    if (!r.ok) expect(r.message).toBe('t_on: "abc" is not a number');
    const e = parseNumber('', 'depth');
    if (!e.ok) expect(e.message).toBe('depth: enter a number');
  });
});

describe('setpoint jump confirmation', () => {
  it('asks above the threshold, not at or below it', () => {
    expect(needsConfirm('depth', 1, 3)).toBe(false); // exactly 2 m
    expect(needsConfirm('depth', 1, 3.01)).toBe(true);
    expect(needsConfirm('depth', 2, 35)).toBe(true);
    expect(needsConfirm('surge', 0, 0.3)).toBe(false);
    expect(needsConfirm('surge', 0, -0.5)).toBe(true);
  });
  it('heading wraps around 360°', () => {
    expect(jumpSize('heading_deg', 350, 10)).toBeCloseTo(20);
    expect(needsConfirm('heading_deg', 350, 10)).toBe(false);
    expect(needsConfirm('heading_deg', 0, 90)).toBe(true);
    expect(needsConfirm('heading_deg', 10, 370)).toBe(false);
  });
  it('does not ask when the current value is unknown or the key has no threshold', () => {
    expect(needsConfirm('depth', NaN, 100)).toBe(false);
    expect(needsConfirm('other', 0, 100)).toBe(false);
    expect(needsConfirm('depth', 0, 100, { depth: 200 })).toBe(false);
  });
});
