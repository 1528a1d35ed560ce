// @vitest-environment happy-dom
import { beforeEach, describe, expect, it } from 'vitest';
import { hud, plantCaption } from '../src/panels/hud';
import { createPageStore, type PageStore } from '../src/state';
import type { SessionState } from '../src/telemetry';
import { frameValues } from './helpers';

const CH = ['depth_m', 'depth_setpoint_m', 'heading_deg', 'heading_setpoint_deg', 'pitch_deg', 'roll_deg'];
const channels = new Map(CH.map((c, i) => [c, i]));
const text = (sel: string) => document.querySelector(sel)!.textContent;

function single(store: PageStore, depth: string, heading: string, values: Record<string, number>) {
  store.set({ channels, plants: [{ label: depth, modes: { depth, heading } }], latest: [frameValues(CH, values)], compare: false });
  store.flush();
}
function compare(store: PageStore) {
  const plants = ['pid', 'asmc', 'ndo-asmc'].map((m) => ({ label: m, modes: { depth: m, heading: m } }));
  const latest = [1.1, 1.2, 1.3].map((d, i) => frameValues(CH, { depth_m: d, depth_setpoint_m: 1.5, heading_deg: 10 * (i + 1), pitch_deg: i, roll_deg: -i }));
  store.set({ channels, plants, latest, compare: true });
  store.flush();
}

describe('HUD', () => {
  let store: PageStore;
  beforeEach(() => {
    document.body.innerHTML = '';
    store = createPageStore();
    document.body.append(hud(store));
  });

  it('shows one plant, named by its controllers', () => {
    single(store, 'ndo-asmc', 'ndo-asmc', { depth_m: 1.23456, depth_setpoint_m: 1.5, heading_deg: 44.96, pitch_deg: 0.5, roll_deg: -0.25 });
    expect(text('#hud-depth')).toBe('1.235');
    expect(text('#hud-depth-sp')).toBe('setpoint 1.500');
    expect(text('#hud-heading')).toBe('45.0');
    expect(text('#hud-pitch-sp')).toBe('setpoint 0 (passive)');
    expect(text('#hud-plant')).toBe('NDO-ASMC');
    expect(text('#hud-depth-plants')).toBe('');
    expect(document.querySelectorAll('#hud-picker .seg-btn')).toHaveLength(0);
    single(store, 'pid', 'asmc', { depth_m: 1 });
    expect(text('#hud-plant')).toBe('depth PID · heading ASMC');
  });

  it("falls back to the session's setpoint when the frame has none", () => {
    store.set({ session: { setpoints: { depth: 2, heading_deg: 30, surge: 0 } } as SessionState });
    single(store, 'pid', 'pid', { depth_m: 1 });
    expect(text('#hud-depth-sp')).toBe('setpoint 2.000');
    expect(text('#hud-heading-sp')).toBe('setpoint 30.0');
  });

  it('in compare mode says which plant the readouts show, lists every plant, and lets the operator pick', () => {
    compare(store);
    expect(text('#hud-plant')).toBe('PID (plant 1 of 3)');
    expect(text('#hud-depth')).toBe('1.100');
    expect(text('#hud-depth-plants')).toBe('PID 1.100   ASMC 1.200   NDO-ASMC 1.300');
    const buttons = [...document.querySelectorAll<HTMLButtonElement>('#hud-picker .seg-btn')];
    expect(buttons.map((b) => b.textContent)).toEqual(['PID', 'ASMC', 'NDO-ASMC']);
    expect(buttons[0].classList.contains('active')).toBe(true);
    buttons[2].click();
    expect(store.state.hudPlant).toBe(2);
    store.flush();
    expect(text('#hud-plant')).toBe('NDO-ASMC (plant 3 of 3)');
    expect(text('#hud-depth')).toBe('1.300');
    expect(text('#hud-heading')).toBe('30.0');
    expect(document.querySelector('#hud')!.getAttribute('data-plant')).toBe('ndo-asmc');
    expect(buttons[2].classList.contains('active')).toBe(true);
    expect(buttons[0].classList.contains('active')).toBe(false);
  });

  it('goes back to the one plant when compare mode ends', () => {
    compare(store);
    store.set({ hudPlant: 2 });
    single(store, 'asmc', 'asmc', { depth_m: 0.5 });
    expect(text('#hud-plant')).toBe('ASMC');
    expect(text('#hud-depth')).toBe('0.500');
    expect(document.querySelectorAll('#hud-picker .seg-btn')).toHaveLength(0);
    expect(plantCaption(store.state)).toBe('ASMC');
  });

  it('greys out with the age of the data when stale, and back when live', () => {
    single(store, 'pid', 'pid', { depth_m: 1 });
    store.set({ staleMs: 12_300 });
    store.flush();
    expect(document.querySelector('#hud-box')!.classList.contains('stale')).toBe(true);
    expect(text('#hud-stale')).toBe('data 12 s old · link lost, not live');
    store.set({ staleMs: null });
    store.flush();
    expect(document.querySelector('#hud-box')!.classList.contains('stale')).toBe(false);
    expect(text('#hud-stale')).toBe('');
  });

  it('shows a depth below zero as surfaced', () => {
    single(store, 'pid', 'pid', { depth_m: -0.3 });
    expect(text('#hud-depth')).toBe('surfaced');
    expect(document.querySelector('#hud-depth')!.classList.contains('surfaced')).toBe(true);
  });

  it('shows dashes before telemetry and for missing channels', () => {
    expect(text('#hud-depth')).toBe('—');
    store.set({ channels: new Map([['depth_m', 0]]), plants: [{ label: 'pid', modes: { depth: 'pid', heading: 'pid' } }], latest: [Float64Array.of(3)] });
    store.flush();
    expect(text('#hud-depth')).toBe('3.000');
    expect(text('#hud-roll')).toBe('—');
  });
});
