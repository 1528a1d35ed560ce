// Keyboard shortcuts: one table from key to action, ignored while typing in a field, with a
// modifier held or with a dialog open, and off altogether until the operator switches
// "keyboard control" on (`enabled`). `?` (the help overlay) is not a control and always works.

import type { Setpoints } from './api';
import { modeName } from './modes';

export interface ShortcutActions {
  toggleRun(): void;
  /** one step of the setpoint's stepper: -1 or +1 */
  nudge(key: keyof Setpoints, dir: -1 | 1): void;
  /** the same controller on every channel */
  setModes(mode: string): void;
  toggleCompare(): void;
}

export type Shortcut =
  | { do: 'toggleRun' }
  | { do: 'nudge'; key: keyof Setpoints; dir: -1 | 1 }
  | { do: 'setModes'; mode: string }
  | { do: 'toggleCompare' };

const NUDGES: Record<string, [keyof Setpoints, -1 | 1]> = {
  w: ['depth', -1], arrowup: ['depth', -1], s: ['depth', 1], arrowdown: ['depth', 1],
  a: ['heading_deg', -1], arrowleft: ['heading_deg', -1], d: ['heading_deg', 1], arrowright: ['heading_deg', 1],
  q: ['surge', -1], e: ['surge', 1],
}; // prettier-ignore

/** The action for a key press, or null; `modes` are the server's controller modes (keys 1, 2, 3...). */
export function shortcutFor(key: string, modes: readonly string[]): Shortcut | null {
  const k = key.toLowerCase();
  if (key === ' ') return { do: 'toggleRun' };
  if (k in NUDGES) return { do: 'nudge', key: NUDGES[k][0], dir: NUDGES[k][1] };
  if (/^[1-9]$/.test(key) && Number(key) <= modes.length) return { do: 'setModes', mode: modes[Number(key) - 1] };
  if (k === 'c') return { do: 'toggleCompare' };
  return null;
}

export function shortcutHint(modes: readonly string[]): string {
  const m = modes.length ? ` · ${modes.map((_, i) => i + 1).join('/')} ${modes.map(modeName).join('/')}` : '';
  return `keys: W/S or ↑/↓ depth ∓0.1 m · A/D or ←/→ heading ∓5° · Q/E surge ∓0.05 · Space pause${m} · C compare`;
}

function typing(t: EventTarget | null): boolean {
  const el = t as HTMLElement | null;
  return !!el && (el.tagName === 'INPUT' || el.tagName === 'SELECT' || el.tagName === 'TEXTAREA' || el.isContentEditable);
}

/** Listen on `doc`; returns the function that stops listening. */
export function installShortcuts(
  doc: Document,
  actions: ShortcutActions,
  modes: () => readonly string[],
  enabled: () => boolean = () => true,
  help?: () => void,
): () => void {
  const onKey = (e: KeyboardEvent) => {
    if (e.ctrlKey || e.metaKey || e.altKey || typing(e.target) || doc.querySelector('.dialog-backdrop')) return;
    if (e.key === '?' && help) {
      e.preventDefault();
      help();
      return;
    }
    if (!enabled()) return;
    const s = shortcutFor(e.key, modes());
    if (!s) return;
    e.preventDefault();
    if (s.do === 'nudge') actions.nudge(s.key, s.dir);
    else if (s.do === 'setModes') actions.setModes(s.mode);
    else actions[s.do]();
  };
  doc.addEventListener('keydown', onKey);
  return () => doc.removeEventListener('keydown', onKey);
}
