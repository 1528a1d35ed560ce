// A small observable store: one typed state object, changed by `set(patch)`, read by
// subscribers of the keys they care about. Notifications are batched: `set` only records which
// keys changed, `flush()` (once per animation frame in the page, by hand in tests) calls each
// subscriber whose keys changed, once, with the whole state. Telemetry at 50 Hz therefore costs
// one render per displayed frame, not one per message.

export type Listener<S> = (state: Readonly<S>) => void;

interface Sub<S> {
  keys: ReadonlySet<keyof S>;
  fn: Listener<S>;
}

export class Store<S extends object> {
  private current: S;
  private dirty = new Set<keyof S>();
  private subs: Sub<S>[] = [];

  constructor(initial: S) {
    this.current = initial;
  }

  get state(): Readonly<S> {
    return this.current;
  }

  /** Replace the given keys; a key passed is marked changed even when its value is the same object. */
  set(patch: Partial<S>): void {
    this.current = { ...this.current, ...patch };
    for (const k of Object.keys(patch) as (keyof S)[]) this.dirty.add(k);
  }

  /** Call `fn` now and on each flush after one of `keys` changed; returns the unsubscribe function. */
  subscribe(keys: readonly (keyof S)[], fn: Listener<S>): () => void {
    const sub: Sub<S> = { keys: new Set(keys), fn };
    this.subs.push(sub);
    fn(this.current);
    return () => {
      this.subs = this.subs.filter((s) => s !== sub);
    };
  }

  get pending(): boolean {
    return this.dirty.size > 0;
  }

  /** Notify the subscribers of the keys changed since the last flush. */
  flush(): void {
    if (!this.dirty.size) return;
    const changed = this.dirty;
    this.dirty = new Set();
    for (const s of this.subs) {
      for (const k of changed)
        if (s.keys.has(k)) {
          s.fn(this.current);
          break;
        }
    }
  }
}
