// Sending a command: a rejection shows the server's one-line message in the error slot next to
// the control that sent it and in the alert history; every command ends with a state refresh.

import type { AlertManager } from './alerts';
import { ApiError } from './api';

export type Run = <T>(slot: HTMLElement, what: string, fn: () => Promise<T>, button?: HTMLElement) => Promise<T | undefined>;

export function showError(slot: HTMLElement, msg: string): void {
  slot.textContent = msg;
  slot.classList.toggle('visible', !!msg);
}

export function commander(alerts: AlertManager, refresh: () => void): Run {
  return async (slot, what, fn, button) => {
    showError(slot, '');
    button?.setAttribute('aria-busy', 'true');
    try {
      return await fn();
    } catch (e) {
      const msg = e instanceof ApiError ? e.message : String(e);
      showError(slot, msg);
      alerts.note('info', `${what} rejected: ${msg}`);
      return undefined;
    } finally {
      button?.removeAttribute('aria-busy');
      refresh();
    }
  };
}
