// The pilot's name: what the lease shows every client ("Ana holds control"), chosen by the
// pilot and kept in this browser's localStorage; a page without one is `dashboard-xxxx`. The
// name is the lease's `name` argument when the page takes control (POST /api/lease, 1-64
// characters), so a change applies from the next page load: saved while this page does not
// hold control, the page reloads at once; while it does, the note says so (a reload would
// drop the lease and trip the failsafe).

import { h } from './dom';

export const PILOT_NAME_KEY = 'uvms.pilotName';
/** POST /api/lease's `name`: 1-64 characters (backend/routes/lease.py TakeBody) */
export const PILOT_NAME_MAX = 64;

/** The stored name (trimmed, 1-64 characters) or a random `dashboard-xxxx`. */
export function pilotName(storage: Pick<Storage, 'getItem'>, random: () => number = Math.random): string {
  const stored = (storage.getItem(PILOT_NAME_KEY) ?? '').trim();
  if (stored && stored.length <= PILOT_NAME_MAX) return stored;
  return `dashboard-${random().toString(36).slice(2, 6)}`;
}

/** A "Your name" field under the control panel's buttons. */
export function pilotNameField(storage: Pick<Storage, 'getItem' | 'setItem'>, current: string, holding: () => boolean, reload: () => void): HTMLElement {
  const input = h('input', { type: 'text', 'data-testid': 'pilot-name', 'aria-label': 'your name', maxlength: PILOT_NAME_MAX, autocomplete: 'nickname', value: current, placeholder: 'your name' });
  const save = h('button', { class: 'btn small', 'data-testid': 'pilot-name-save', type: 'submit' }, 'Save name');
  const note = h('div', { class: 'hint', 'data-testid': 'pilot-name-note' }); // empty until a save says something
  input.title = 'your name: shown to everyone while you hold control; kept in this browser';
  const form = h('form', { class: 'row', 'data-testid': 'pilot-name-form' }, h('label', { for: 'pilot-name' }, 'name'), input, save);
  input.id = 'pilot-name';
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    const name = input.value.trim();
    if (!name) return void (note.textContent = 'A name needs at least one character.');
    if (name.length > PILOT_NAME_MAX) return void (note.textContent = `At most ${PILOT_NAME_MAX} characters.`);
    storage.setItem(PILOT_NAME_KEY, name);
    if (name === current) return void (note.textContent = `You are ${name}.`);
    if (holding()) note.textContent = `Saved: you will be ${name} from the next page load (reloading now would drop control).`;
    else reload();
  });
  return h('div', { class: 'pilot-name' }, form, note);
}
