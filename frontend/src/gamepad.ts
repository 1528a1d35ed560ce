// Gamepad piloting through the browser's Gamepad API: the left stick's vertical axis is a depth
// rate, the right stick's horizontal axis a heading rate; they move the setpoints only while the
// deadman (button 0 "A", or the right shoulder, button 5) is held and "keyboard control" is on.
// Releasing the deadman, unplugging the pad, hiding or leaving the page stops at once: nothing
// more is sent, and the setpoints stay where the last command put them.

import type { ApiClient } from './api';
import type { Run } from './commands';
import type { PageStore } from './state';

export interface PadConfig {
  /** stick deflection below this counts as zero */
  deadzone: number;
  /** full deflection: m/s of depth setpoint, °/s of heading setpoint */
  depthRate: number;
  headingRate: number;
  /** indexes of buttons that act as the deadman */
  deadman: number[];
  /** commands per second while piloting */
  sendHz: number;
}

export const PAD_DEFAULTS: PadConfig = { deadzone: 0.15, depthRate: 0.5, headingRate: 30, deadman: [0, 5], sendHz: 5 };

export interface PadInput {
  axes: readonly number[];
  buttons: readonly { pressed: boolean; value?: number }[];
}

export interface PadCommand {
  deadman: boolean;
  /** m/s, positive: deeper (stick pulled back) */
  depthRate: number;
  /** °/s, positive: clockwise (stick right) */
  headingRate: number;
}

/** A stick axis with the deadzone removed and rescaled to −1…1 (NaN and out-of-range clamp). */
export function shape(v: number, deadzone: number): number {
  if (!Number.isFinite(v)) return 0;
  const a = Math.min(1, Math.abs(v));
  if (a <= deadzone) return 0;
  return (Math.sign(v) * (a - deadzone)) / (1 - deadzone);
}

/** The standard mapping: axes[1] left stick Y (down positive), axes[2] right stick X. */
export function padCommand(p: PadInput, cfg: PadConfig = PAD_DEFAULTS): PadCommand {
  const deadman = cfg.deadman.some((i) => !!p.buttons[i]?.pressed);
  return {
    deadman,
    depthRate: deadman ? shape(p.axes[1] ?? 0, cfg.deadzone) * cfg.depthRate : 0,
    headingRate: deadman ? shape(p.axes[2] ?? 0, cfg.deadzone) * cfg.headingRate : 0,
  };
}

export interface PilotTarget {
  depth: number;
  heading_deg: number;
}

/** The setpoints after dt seconds at the pad's rates, clamped to the server's ranges. */
export function integrate(sp: PilotTarget, cmd: PadCommand, dt: number, ranges: { depth?: [number, number]; heading_deg?: [number, number] }): PilotTarget {
  const clamp = (v: number, r?: [number, number]) => (r ? Math.min(r[1], Math.max(r[0], v)) : v);
  let heading = sp.heading_deg + cmd.headingRate * dt;
  if (heading > 180) heading -= 360;
  if (heading <= -180) heading += 360;
  return {
    depth: Math.round(clamp(sp.depth + cmd.depthRate * dt, ranges.depth) * 1000) / 1000,
    heading_deg: Math.round(clamp(heading, ranges.heading_deg) * 100) / 100,
  };
}

export type PadState = 'none' | 'connected' | 'disabled' | 'piloting';

export interface GamepadPilotDeps {
  getPads: () => readonly (PadInput & { connected?: boolean; id?: string } | null)[];
  enabled: () => boolean;
  /** the server's current setpoints (null: not known yet) */
  setpoints: () => PilotTarget | null;
  ranges: () => { depth?: [number, number]; heading_deg?: [number, number] };
  send: (sp: PilotTarget) => Promise<unknown>;
  onState: (s: PadState, detail: string) => void;
  now?: () => number;
}

/** Poll the pads every `1/sendHz` s; returns the function that stops it. */
export function startGamepadPilot(deps: GamepadPilotDeps, cfg: PadConfig = PAD_DEFAULTS, win: Window = window): { stop: () => void; tick: () => void } {
  const now = deps.now ?? (() => performance.now());
  let target: PilotTarget | null = null;
  let last = now();
  let inFlight = false;
  let hidden = win.document.visibilityState === 'hidden';
  const halt = () => {
    target = null; // the next press starts from the server's setpoints again
  };
  const tick = () => {
    const t = now();
    const dt = Math.min(0.5, (t - last) / 1000);
    last = t;
    const pad = [...deps.getPads()].find((p) => p && p.connected !== false) ?? null;
    if (!pad) {
      halt();
      deps.onState('none', 'no gamepad');
      return;
    }
    if (!deps.enabled()) {
      halt();
      deps.onState('disabled', 'gamepad: switch keyboard control on to pilot');
      return;
    }
    const cmd = padCommand(pad, cfg);
    if (!cmd.deadman || hidden) {
      halt();
      deps.onState('connected', 'gamepad ready: hold A or RB to pilot');
      return;
    }
    deps.onState('piloting', `piloting: depth ${cmd.depthRate.toFixed(2)} m/s, heading ${cmd.headingRate.toFixed(0)} °/s`);
    const base = target ?? deps.setpoints();
    if (!base) return;
    const next = integrate(base, cmd, dt, deps.ranges());
    target = next;
    if ((cmd.depthRate === 0 && cmd.headingRate === 0) || inFlight) return;
    inFlight = true;
    void deps.send(next).finally(() => (inFlight = false));
  };
  const timer = win.setInterval(tick, 1000 / cfg.sendHz);
  const onVis = () => {
    hidden = win.document.visibilityState === 'hidden';
    if (hidden) halt();
  };
  const onGone = () => halt();
  win.document.addEventListener('visibilitychange', onVis);
  win.addEventListener('pagehide', onGone);
  win.addEventListener('gamepaddisconnected', onGone);
  return {
    tick,
    stop() {
      win.clearInterval(timer);
      win.document.removeEventListener('visibilitychange', onVis);
      win.removeEventListener('pagehide', onGone);
      win.removeEventListener('gamepaddisconnected', onGone);
      halt();
    },
  };
}

/** The page's gamepad pilot: the browser's pads, the store's switch and setpoints, the API. */
export function gamepadPilot(store: PageStore, api: ApiClient, run: Run, slot: HTMLElement) {
  return startGamepadPilot({
    getPads: () => (navigator.getGamepads ? [...navigator.getGamepads()] : []),
    enabled: () => store.state.manualControl,
    setpoints: () => {
      const sp = store.state.session?.setpoints;
      return sp ? { depth: sp.depth, heading_deg: sp.heading_deg } : null;
    },
    ranges: () => ({ depth: store.state.ranges.depth, heading_deg: store.state.ranges.heading_deg }),
    send: (sp) => run(slot, 'gamepad setpoints', () => api.setSetpoints(sp)),
    onState: (state, detail) => {
      const cur = store.state.pad;
      if (cur.state !== state || cur.detail !== detail) store.set({ pad: { state, detail } });
    },
  });
}
