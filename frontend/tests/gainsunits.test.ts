// @vitest-environment happy-dom
// The gains panel labels every gain with the schema's title and unit (ChannelSection's
// Field(title, json_schema_extra=unit(...)), per channel where depth's and heading's differ),
// the one mechanism the thresholds panel uses too; the raw API key stays in the tooltip.
import { afterEach, beforeEach, describe, expect, it, vi } from 'vitest';
import openapi from '../../docs/openapi.json';
import { fieldLabel, gainRanges, gainsPanel, schemaRanges } from '../src/panels/gains';
import { context, settle } from './helpers';

const gains = { m1: 2.1, m2: 2.1, a: 0.6, b: 1.2, lambda: 0.1, eta_plus_gamma: 0.3, Delta: 0.2, Delta_sigma: 0.2, k1: 1.5, f1: 1, f2: 1, tau_max: 55, ramp_rate: 0.3, prefilter_omega: 1.5, pid_omega: null, pid_zeta: 1 };
const routes = { 'GET /api/controllers': { body: { compare: false, plants: {}, channels: { depth: { mode: 'pid', gains }, heading: { mode: 'pid', gains: { ...gains, tau_max: 5, ramp_rate: 20 } } } } } };

beforeEach(() => {
  document.body.innerHTML = '';
  vi.stubGlobal('fetch', vi.fn(async () => new Response(JSON.stringify(openapi), { status: 200 })));
});
afterEach(() => vi.unstubAllGlobals());

const labels = () => Object.fromEntries([...document.querySelectorAll<HTMLElement>('#gains-grid .gain-name')].map((l) => [l.dataset.key, l.textContent]));

/** The gains panel in the page, its first load done. */
async function mounted(): Promise<ReturnType<typeof gainsPanel>> {
  const { ctx } = context(undefined, routes);
  const p = gainsPanel(ctx);
  document.body.append(p.el);
  await p.load();
  await settle();
  return p;
}

describe('gains panel units', () => {
  it('shows each gain with its title and unit, per channel', async () => {
    await mounted();
    const depth = labels();
    expect(depth.k1).toBe('surface slope k₁ (1/s)');
    expect(depth.lambda).toBe('adaptation gain λ (1/s²)');
    expect(depth.eta_plus_gamma).toBe('switching gain η+γ (m/s²)');
    expect(depth.Delta).toBe('boundary layer Δ (m/s)');
    expect(depth.tau_max).toBe('actuator share τ_max (N)');
    expect(depth.pid_omega).toBe('PID ω (rad/s)');
    expect(depth.a).toBe('reaching exponent a'); // dimensionless: no unit
    const sel = document.querySelector<HTMLSelectElement>('[data-testid="gains-channel"]')!;
    sel.value = 'heading';
    sel.dispatchEvent(new Event('change'));
    const heading = labels();
    expect(heading.eta_plus_gamma).toBe('switching gain η+γ (rad/s²)');
    expect(heading.tau_max).toBe('actuator share τ_max (N·m)');
    expect(heading.ramp_rate).toBe('reference rate limit (°/s)');
    expect(heading.m1).toBe('reaching gain m₁ (rad/s² per (rad/s)^a)');
    expect(document.querySelector<HTMLElement>('[data-key="k1"]')!.title).toMatch(/^k1: /);
  });

  it('every gain and threshold of the schema has a title and, unless dimensionless, a unit', () => {
    for (const [name, r] of [...Object.entries(gainRanges(openapi)), ...Object.entries(schemaRanges(openapi, 'AlertsBody'))]) {
      expect(r.unit, name).toBeDefined();
      expect(fieldLabel(name, r, 'depth'), name).not.toContain(name === 'a' || name === 'b' ? '_' : name);
    }
  });
});

describe('gains panel reloads', () => {
  it('a reload keeps the fields: a field being typed into keeps its node, focus and text', async () => {
    const p = await mounted();
    const k1 = () => document.querySelector<HTMLInputElement>('[data-testid="gain-k1"]')!;
    const field = k1();
    const tau = document.querySelector<HTMLInputElement>('[data-testid="gain-tau_max"]')!;
    field.focus();
    field.select(); // a select-all, the typed text not there yet: no input event so far
    await p.load(); // the server's gains arrive meanwhile (the answer to an earlier request)
    await settle();
    expect(k1()).toBe(field); // the same node, still focused, its selection intact
    expect(document.activeElement).toBe(field);
    expect([field.selectionStart, field.selectionEnd]).toEqual([0, field.value.length]);
    expect(document.querySelector('[data-testid="gain-tau_max"]')).toBe(tau);
    field.value = '2';
    field.dispatchEvent(new Event('input'));
    await p.load();
    await settle();
    expect(k1().value).toBe('2'); // typed, not yet applied: kept
    // a field not being edited shows the server's value on a reload; another channel's too
    tau.value = '9';
    field.blur();
    await p.load();
    await settle();
    expect(tau.value).toBe('55');
    const sel = document.querySelector<HTMLSelectElement>('[data-testid="gains-channel"]')!;
    sel.value = 'heading';
    sel.dispatchEvent(new Event('change'));
    expect(tau.value).toBe('5');
    expect(k1().value).toBe('1.5'); // the channel change drops what was typed
  });
});
