// @vitest-environment happy-dom
// The pilot's own name for the lease (issue 23.12: pilots were "dashboard-a3i2"): kept in
// localStorage, applied at the next page load, never while it would drop control.
import { beforeEach, describe, expect, it, vi } from 'vitest';
import { PILOT_NAME_KEY, pilotName, pilotNameField } from '../src/pilotname';

const store = (init: Record<string, string> = {}) => {
  const m = new Map(Object.entries(init));
  return { getItem: (k: string) => m.get(k) ?? null, setItem: (k: string, v: string) => void m.set(k, v), m };
};

beforeEach(() => {
  document.body.innerHTML = '';
});

describe('pilot name', () => {
  it('is the stored name, or dashboard-xxxx without one', () => {
    expect(pilotName(store({ [PILOT_NAME_KEY]: '  Ana  ' }))).toBe('Ana');
    expect(pilotName(store(), () => 0.123456)).toMatch(/^dashboard-[0-9a-z]{1,4}$/);
    expect(pilotName(store({ [PILOT_NAME_KEY]: 'x'.repeat(65) }))).toMatch(/^dashboard-/); // the lease refuses > 64
  });

  it('saves a new name and reloads when the page does not hold control', () => {
    const s = store();
    const reload = vi.fn();
    document.body.append(pilotNameField(s, 'dashboard-ab12', () => false, reload));
    const input = document.querySelector<HTMLInputElement>('[data-testid=pilot-name]')!;
    expect(input.value).toBe('dashboard-ab12');
    input.value = 'Ana (ROV 2)';
    document.querySelector<HTMLFormElement>('[data-testid=pilot-name-form]')!.requestSubmit();
    expect(s.m.get(PILOT_NAME_KEY)).toBe('Ana (ROV 2)');
    expect(reload).toHaveBeenCalledOnce();
  });

  it('while holding control it saves but does not reload (that would drop the lease)', () => {
    const s = store();
    const reload = vi.fn();
    document.body.append(pilotNameField(s, 'dashboard-ab12', () => true, reload));
    const input = document.querySelector<HTMLInputElement>('[data-testid=pilot-name]')!;
    input.value = 'Ana';
    document.querySelector<HTMLFormElement>('[data-testid=pilot-name-form]')!.requestSubmit();
    expect(s.m.get(PILOT_NAME_KEY)).toBe('Ana');
    expect(reload).not.toHaveBeenCalled();
    expect(document.querySelector('[data-testid=pilot-name-note]')!.textContent).toContain('from the next page load');
    input.value = '   ';
    document.querySelector<HTMLFormElement>('[data-testid=pilot-name-form]')!.requestSubmit();
    expect(s.m.get(PILOT_NAME_KEY)).toBe('Ana');
    expect(document.querySelector('[data-testid=pilot-name-note]')!.textContent).toContain('at least one character');
  });
});
