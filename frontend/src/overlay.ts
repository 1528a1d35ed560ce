// The life of an overlay view opened from a top-bar button (Campaigns, Recordings): shown just
// under the bar, closed by its Close button or Esc (not while a dialog of its own is open), its
// `refresh` polled every `pollMs` while it is open and never while it is closed.

import { h } from './dom';

export interface Overlay {
  open(): Promise<void>;
  close(): void;
  /** put the button in the top bar and the view in the page */
  mount(bar: HTMLElement, root?: HTMLElement): void;
}

/** What an overlay view offers the page: the `Overlay`, its button and element, and its list
 * (and the opened item, when it changed) refreshed from the server. */
export interface OverlayView extends Overlay {
  /** the top bar's button that opens the view */
  button: HTMLElement;
  /** the overlay */
  el: HTMLElement;
  refresh(): Promise<void>;
  select(id: string): Promise<void>;
}

export function overlay(o: {
  button: HTMLElement;
  el: HTMLElement;
  closeButton: HTMLElement;
  refresh: () => Promise<void>;
  pollMs: number;
  /** what opening loads besides `refresh` (run before it) */
  onOpen?: () => Promise<unknown>;
}): Overlay {
  const { button, el } = o;
  let bar: HTMLElement | null = null;
  let timer: ReturnType<typeof setInterval> | 0 = 0;
  const onKey = (e: KeyboardEvent) => {
    if (e.key === 'Escape' && !el.hidden && !document.querySelector('.dialog-backdrop')) close();
  };
  async function open(): Promise<void> {
    el.hidden = false;
    el.style.top = `${Math.round(bar?.getBoundingClientRect().bottom ?? 0)}px`; // under the top bar
    button.classList.add('on');
    document.addEventListener('keydown', onKey);
    if (!timer) timer = setInterval(() => void o.refresh(), o.pollMs);
    await o.onOpen?.();
    await o.refresh();
  }
  function close(): void {
    el.hidden = true;
    button.classList.remove('on');
    document.removeEventListener('keydown', onKey);
    if (timer) clearInterval(timer);
    timer = 0;
  }
  button.addEventListener('click', () => (el.hidden ? void open() : close()));
  o.closeButton.addEventListener('click', close);
  return {
    open,
    close,
    mount(b, root = document.body) {
      bar = b;
      b.append(h('div', { class: 'stat' }, button));
      root.append(el);
    },
  };
}
