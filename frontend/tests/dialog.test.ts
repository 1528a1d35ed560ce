// @vitest-environment happy-dom
import { beforeEach, describe, expect, it } from 'vitest';
import { confirmAction } from '../src/dialog';

const click = (id: string) => document.querySelector<HTMLElement>(`[data-testid="${id}"]`)!.click();

describe('confirmation dialog', () => {
  beforeEach(() => (document.body.innerHTML = ''));
  it('resolves with the choice and goes away', async () => {
    const yes = confirmAction('Reset', 'Sure?', 'Reset');
    expect(document.querySelector('[role="alertdialog"] h2')!.textContent).toBe('Reset');
    click('confirm-ok');
    expect(await yes).toBe(true);
    expect(document.querySelector('.dialog-backdrop')).toBeNull();
    const no = confirmAction('Reset', 'Sure?');
    click('confirm-cancel');
    expect(await no).toBe(false);
  });
  it('answers Escape and Enter, and refuses a second dialog while one is open', async () => {
    const first = confirmAction('A', 'a');
    expect(await confirmAction('B', 'b')).toBe(false);
    expect(document.querySelectorAll('.dialog-backdrop')).toHaveLength(1);
    document.dispatchEvent(new KeyboardEvent('keydown', { key: 'Escape' }));
    expect(await first).toBe(false);
    const second = confirmAction('C', 'c');
    document.dispatchEvent(new KeyboardEvent('keydown', { key: 'Enter' }));
    expect(await second).toBe(true);
  });
});
