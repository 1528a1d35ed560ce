// @vitest-environment happy-dom
import { afterEach, describe, expect, it, vi } from 'vitest';
import { installShortcuts, shortcutFor, shortcutHint } from '../src/shortcuts';

const MODES = ['pid', 'asmc', 'ndo-asmc'];

describe('shortcut table', () => {
  it('maps keys to actions', () => {
    expect(shortcutFor(' ', MODES)).toEqual({ do: 'toggleRun' });
    expect(shortcutFor('w', MODES)).toEqual({ do: 'nudge', key: 'depth', dir: -1 });
    expect(shortcutFor('S', MODES)).toEqual({ do: 'nudge', key: 'depth', dir: 1 });
    expect(shortcutFor('ArrowUp', MODES)).toEqual({ do: 'nudge', key: 'depth', dir: -1 });
    expect(shortcutFor('ArrowLeft', MODES)).toEqual({ do: 'nudge', key: 'heading_deg', dir: -1 });
    expect(shortcutFor('d', MODES)).toEqual({ do: 'nudge', key: 'heading_deg', dir: 1 });
    expect(shortcutFor('q', MODES)).toEqual({ do: 'nudge', key: 'surge', dir: -1 });
    expect(shortcutFor('E', MODES)).toEqual({ do: 'nudge', key: 'surge', dir: 1 });
    expect(shortcutFor('c', MODES)).toEqual({ do: 'toggleCompare' });
    expect(shortcutFor('x', MODES)).toBeNull();
  });
  it("numbers pick the server's modes in its order, and only those there are", () => {
    expect(shortcutFor('1', MODES)).toEqual({ do: 'setModes', mode: 'pid' });
    expect(shortcutFor('3', MODES)).toEqual({ do: 'setModes', mode: 'ndo-asmc' });
    expect(shortcutFor('4', MODES)).toBeNull();
    expect(shortcutFor('1', [])).toBeNull();
    expect(shortcutHint(MODES)).toContain('1/2/3 PID/ASMC/NDO-ASMC');
    expect(shortcutHint([])).not.toMatch(/1\//);
  });
});

describe('installShortcuts', () => {
  let off = () => {};
  afterEach(() => {
    off();
    document.body.innerHTML = '';
  });
  const setup = () => {
    const actions = { toggleRun: vi.fn(), nudge: vi.fn(), setModes: vi.fn(), toggleCompare: vi.fn() };
    off = installShortcuts(document, actions, () => MODES);
    return actions;
  };
  const press = (key: string, target: EventTarget = document.body, init: KeyboardEventInit = {}) => {
    const e = new KeyboardEvent('keydown', { key, bubbles: true, cancelable: true, ...init });
    target.dispatchEvent(e);
    return e;
  };

  it('runs the action and keeps the key from scrolling the page', () => {
    const a = setup();
    expect(press(' ').defaultPrevented).toBe(true);
    expect(a.toggleRun).toHaveBeenCalledTimes(1);
    press('s');
    expect(a.nudge).toHaveBeenCalledWith('depth', 1);
    press('2');
    expect(a.setModes).toHaveBeenCalledWith('asmc');
    press('C');
    expect(a.toggleCompare).toHaveBeenCalledTimes(1);
    expect(press('z').defaultPrevented).toBe(false);
  });
  it('does nothing while typing, with a modifier, or with a dialog open', () => {
    const a = setup();
    const input = document.createElement('input');
    document.body.append(input);
    press('w', input);
    press('w', document.body, { ctrlKey: true });
    const backdrop = document.createElement('div');
    backdrop.className = 'dialog-backdrop';
    document.body.append(backdrop);
    press('w');
    expect(a.nudge).not.toHaveBeenCalled();
    backdrop.remove();
    press('w');
    expect(a.nudge).toHaveBeenCalledWith('depth', -1);
  });
  it('acts only while keyboard control is on; ? opens the help either way', () => {
    const actions = { toggleRun: vi.fn(), nudge: vi.fn(), setModes: vi.fn(), toggleCompare: vi.fn() };
    let on = false;
    const help = vi.fn();
    off = installShortcuts(document, actions, () => MODES, () => on, help);
    expect(press('3').defaultPrevented).toBe(false);
    press(' ');
    press('w');
    expect(actions.setModes).not.toHaveBeenCalled();
    expect(actions.toggleRun).not.toHaveBeenCalled();
    expect(actions.nudge).not.toHaveBeenCalled();
    press('?');
    expect(help).toHaveBeenCalledTimes(1);
    on = true;
    press('3');
    expect(actions.setModes).toHaveBeenCalledWith('ndo-asmc');
  });
  it('stops listening', () => {
    const a = setup();
    off();
    press(' ');
    expect(a.toggleRun).not.toHaveBeenCalled();
  });
});
