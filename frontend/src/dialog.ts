// In-page confirmation dialog (not window.confirm, so browser tests can click it).
import { h } from './dom';

/** Ask in the page; resolves false at once while another dialog is open (one at a time). */
export function confirmAction(title: string, body: string, confirmLabel = 'Confirm', danger = true): Promise<boolean> {
  if (document.querySelector('.dialog-backdrop')) return Promise.resolve(false);
  return new Promise<boolean>((resolve) => {
    const ok = h('button', { class: danger ? 'btn danger' : 'btn primary', 'data-testid': 'confirm-ok' }, confirmLabel);
    const cancel = h('button', { class: 'btn', 'data-testid': 'confirm-cancel' }, 'Cancel');
    const box = h(
      'div',
      { class: 'dialog', role: 'alertdialog', 'aria-modal': 'true', 'aria-labelledby': 'dlg-title' },
      h('h2', { id: 'dlg-title' }, title),
      h('p', {}, body),
      h('div', { class: 'dialog-buttons' }, cancel, ok),
    );
    const backdrop = h('div', { class: 'dialog-backdrop', 'data-testid': 'confirm-dialog' }, box);
    const done = (v: boolean) => {
      document.removeEventListener('keydown', onKey, true);
      backdrop.remove();
      resolve(v);
    };
    const onKey = (e: KeyboardEvent) => {
      if (e.key === 'Escape') {
        e.preventDefault();
        e.stopPropagation();
        done(false);
      } else if (e.key === 'Enter') {
        e.preventDefault();
        e.stopPropagation();
        done(true);
      }
    };
    ok.addEventListener('click', () => done(true));
    cancel.addEventListener('click', () => done(false));
    backdrop.addEventListener('click', (e) => {
      if (e.target === backdrop) done(false);
    });
    document.addEventListener('keydown', onKey, true);
    document.body.append(backdrop);
    cancel.focus();
  });
}
