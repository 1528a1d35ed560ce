// Lists that update in place (recordings, campaigns, the event log, disturbances): each poll
// renders the rows afresh, and the list keeps the node it already shows for every key, patching
// only what differs. An unchanged row keeps its DOM nodes, so a button under the pointer stays
// where it is between polls (a list rebuilt every poll moves its buttons away under the click).

/** Patches `old` to look like `fresh` (attributes, text, children), reusing `old`'s nodes where
 *  the tag matches. Listeners stay those of `old`: a row's handlers must depend on its key only
 *  (they come from the row's first render). */
export function patch(old: Node, fresh: Node): Node {
  if (old.nodeType !== fresh.nodeType || old.nodeName !== fresh.nodeName) {
    old.parentNode?.replaceChild(fresh, old);
    return fresh;
  }
  if (old.nodeType !== Node.ELEMENT_NODE) {
    if (old.nodeValue !== fresh.nodeValue) old.nodeValue = fresh.nodeValue;
    return old;
  }
  const o = old as Element;
  const f = fresh as Element;
  for (const a of [...o.attributes]) if (!f.hasAttribute(a.name)) o.removeAttribute(a.name);
  for (const a of [...f.attributes]) if (o.getAttribute(a.name) !== a.value) o.setAttribute(a.name, a.value);
  const fk = [...f.childNodes];
  let ok = [...o.childNodes];
  for (let i = 0; i < fk.length; i++) {
    if (i < ok.length) patch(ok[i], fk[i]);
    else o.append(fk[i]);
  }
  ok = [...o.childNodes];
  for (let i = fk.length; i < ok.length; i++) ok[i].remove();
  return o;
}

export interface KeyedListOptions<T> {
  /** the row's identity (a session's id, an event's sequence number) */
  key: (item: T) => string;
  /** the row as it should look now (a fresh element; the list keeps it only for a new key) */
  render: (item: T) => HTMLElement;
  /** what the list shows when it has no rows */
  empty?: () => HTMLElement;
}

/** A list in `container` whose rows are keyed: `update(items)` adds, patches, moves and removes
 *  rows so the container shows `items` in order, leaving unchanged rows untouched. */
export class KeyedList<T> {
  private readonly rows = new Map<string, HTMLElement>();
  private readonly emptyEl: HTMLElement | null;

  constructor(
    readonly container: HTMLElement,
    private readonly opts: KeyedListOptions<T>,
  ) {
    this.emptyEl = opts.empty ? opts.empty() : null;
  }

  /** The node shown for `key` (undefined when the list has no such row). */
  node(key: string): HTMLElement | undefined {
    return this.rows.get(key);
  }

  update(items: readonly T[]): void {
    const order: HTMLElement[] = [];
    const seen = new Set<string>();
    for (const item of items) {
      const k = this.opts.key(item);
      if (seen.has(k)) continue; // a duplicate key would show one node twice
      seen.add(k);
      const fresh = this.opts.render(item);
      const old = this.rows.get(k);
      const el = old ? (patch(old, fresh) as HTMLElement) : fresh;
      this.rows.set(k, el);
      order.push(el);
    }
    for (const [k, el] of this.rows)
      if (!seen.has(k)) {
        el.remove();
        this.rows.delete(k);
      }
    if (this.emptyEl && order.length) this.emptyEl.remove();
    let prev: Element | null = null; // move a node only when it is out of place
    for (const el of order) {
      const here: Element | null = prev ? prev.nextElementSibling : this.container.firstElementChild;
      if (here !== el) {
        if (prev) prev.after(el);
        else this.container.prepend(el);
      }
      prev = el;
    }
    if (this.emptyEl && !order.length && !this.emptyEl.isConnected) this.container.append(this.emptyEl);
  }
}
