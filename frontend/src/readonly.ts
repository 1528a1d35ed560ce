// A viewer's page is read-only and says so: with a viewer token, every command control (the
// Take control button, Set, mode buttons, forms, keyboard control) is hidden or disabled,
// also in panels drawn later (a MutationObserver applies it to what is added). The role is
// the one GET /api/lease reports for this page's token.

/** The controls a viewer may still use in `root`: the token row (to enter a pilot's token). */
const KEEP = '[data-testid=token-input], [data-testid=btn-token], .view-ok';

function lock(root: ParentNode): void {
  root.querySelectorAll<HTMLElement>('button, input, select, textarea').forEach((c) => {
    if (c.matches(KEEP) || c.dataset.readOnly === 'locked') return;
    c.dataset.readOnly = 'locked';
    if (c instanceof HTMLButtonElement) c.hidden = true;
    else (c as HTMLInputElement).disabled = true;
  });
}

/** Lock the command controls under `panels` (and whatever is added to them: hidden buttons,
 *  disabled fields) and the switches `toggles` (disabled: they still show their state). */
export function readOnlyPage(doc: Document, panels: HTMLElement[], toggles: HTMLElement[]): void {
  doc.documentElement.dataset.role = 'viewer';
  for (const root of panels) {
    lock(root);
    new MutationObserver(() => lock(root)).observe(root, { childList: true, subtree: true });
  }
  for (const t of toggles) {
    (t as HTMLButtonElement).disabled = true;
    t.title = 'read-only: a viewer’s page';
  }
}
