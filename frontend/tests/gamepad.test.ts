// @vitest-environment happy-dom
import { afterEach, describe, expect, it, vi } from 'vitest';
import { integrate, padCommand, PAD_DEFAULTS, shape, startGamepadPilot, type PadInput } from '../src/gamepad';

const pad = (axes: number[], pressed: number[] = []): PadInput & { connected: boolean } => ({
  axes,
  buttons: Array.from({ length: 8 }, (_, i) => ({ pressed: pressed.includes(i) })),
  connected: true,
});

describe('gamepad mapping', () => {
  it('removes the deadzone and rescales', () => {
    expect(shape(0.1, 0.15)).toBe(0);
    expect(shape(-0.15, 0.15)).toBe(0);
    expect(shape(1, 0.15)).toBe(1);
    expect(shape(-1.4, 0.15)).toBe(-1);
    expect(shape(0.575, 0.15)).toBeCloseTo(0.5);
    expect(shape(NaN, 0.15)).toBe(0);
  });
  it('gives rates only while a deadman button is held', () => {
    expect(padCommand(pad([0, 1, 1, 0]))).toEqual({ deadman: false, depthRate: 0, headingRate: 0 });
    expect(padCommand(pad([0, 1, -1, 0], [0]))).toEqual({ deadman: true, depthRate: PAD_DEFAULTS.depthRate, headingRate: -PAD_DEFAULTS.headingRate });
    expect(padCommand(pad([0, -1, 0, 0], [5])).depthRate).toBe(-PAD_DEFAULTS.depthRate); // stick up: shallower
    expect(padCommand({ axes: [], buttons: [] })).toEqual({ deadman: false, depthRate: 0, headingRate: 0 });
  });
  it('integrates into setpoints within the ranges, heading wrapped', () => {
    const cmd = { deadman: true, depthRate: 0.5, headingRate: 30 };
    expect(integrate({ depth: 1, heading_deg: 0 }, cmd, 0.2, {})).toEqual({ depth: 1.1, heading_deg: 6 });
    expect(integrate({ depth: 299.99, heading_deg: 178 }, cmd, 0.2, { depth: [0, 300] })).toEqual({ depth: 300, heading_deg: -176 });
    expect(integrate({ depth: 0.05, heading_deg: 0 }, { ...cmd, depthRate: -0.5 }, 0.2, { depth: [0, 300] }).depth).toBe(0);
  });
});

describe('gamepad pilot', () => {
  let stop = () => {};
  afterEach(() => stop());
  const setup = (pads: () => (PadInput | null)[], enabled = () => true) => {
    let t = 0;
    const sent: { depth: number; heading_deg: number }[] = [];
    const states: string[] = [];
    const p = startGamepadPilot({
      getPads: pads,
      enabled,
      setpoints: () => ({ depth: 2, heading_deg: 10 }),
      ranges: () => ({ depth: [0, 300] }),
      send: async (sp) => void sent.push(sp),
      onState: (s) => states.push(s),
      now: () => (t += 200),
    });
    stop = p.stop;
    return { p, sent, states };
  };

  it('sends only with control on, a pad present and the deadman held', async () => {
    let current: PadInput | null = pad([0, 1, 0, 0]);
    let on = false;
    const { p, sent, states } = setup(() => [current], () => on);
    p.tick();
    expect(states.at(-1)).toBe('disabled');
    on = true;
    p.tick();
    expect(states.at(-1)).toBe('connected');
    expect(sent).toEqual([]);
    current = pad([0, 1, 0, 0], [0]);
    p.tick();
    await Promise.resolve();
    expect(states.at(-1)).toBe('piloting');
    expect(sent).toEqual([{ depth: 2.1, heading_deg: 10 }]);
    p.tick();
    await Promise.resolve();
    expect(sent.at(-1)).toEqual({ depth: 2.2, heading_deg: 10 });
    current = null; // unplugged while held
    p.tick();
    expect(states.at(-1)).toBe('none');
    const n = sent.length;
    current = pad([0, 1, 0, 0], [0]);
    on = false; // control switched off while held
    p.tick();
    expect(sent.length).toBe(n);
  });

  it('stops the instant the page is hidden', async () => {
    const { p, sent } = setup(() => [pad([0, 1, 0, 0], [0])]);
    p.tick();
    await Promise.resolve();
    expect(sent).toHaveLength(1);
    Object.defineProperty(document, 'visibilityState', { value: 'hidden', configurable: true });
    document.dispatchEvent(new Event('visibilitychange'));
    p.tick();
    await Promise.resolve();
    expect(sent).toHaveLength(1);
    Object.defineProperty(document, 'visibilityState', { value: 'visible', configurable: true });
    document.dispatchEvent(new Event('visibilitychange'));
    vi.restoreAllMocks();
  });
});
