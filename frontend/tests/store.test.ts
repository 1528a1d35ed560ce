import { describe, expect, it, vi } from 'vitest';
import { Store } from '../src/store';

describe('Store', () => {
  it('batches changes: subscribers run on flush, once, and only for their keys', () => {
    const s = new Store({ a: 1, b: 'x', c: [1] });
    const onA = vi.fn();
    const onAB = vi.fn();
    const onC = vi.fn();
    s.subscribe(['a'], onA);
    s.subscribe(['a', 'b'], onAB);
    s.subscribe(['c'], onC);
    // each subscriber renders the current state once when it subscribes
    expect([onA, onAB, onC].map((f) => f.mock.calls.length)).toEqual([1, 1, 1]);
    [onA, onAB, onC].forEach((f) => f.mockClear());
    s.set({ a: 2 });
    s.set({ b: 'y' });
    expect(onA).not.toHaveBeenCalled();
    expect(s.state).toEqual({ a: 2, b: 'y', c: [1] });
    expect(s.pending).toBe(true);
    s.flush();
    expect(onA).toHaveBeenCalledTimes(1);
    expect(onAB).toHaveBeenCalledTimes(1);
    expect(onAB.mock.calls[0][0]).toEqual({ a: 2, b: 'y', c: [1] });
    expect(onC).not.toHaveBeenCalled();
    s.flush();
    expect(onA).toHaveBeenCalledTimes(1);
    expect(s.pending).toBe(false);
  });

  it('marks a key changed even when the same (mutated) object is set again', () => {
    const arr = [1];
    const s = new Store({ c: arr });
    const onC = vi.fn();
    s.subscribe(['c'], onC);
    onC.mockClear();
    arr.push(2);
    s.set({ c: arr });
    s.flush();
    expect(onC).toHaveBeenCalledTimes(1);
  });

  it('unsubscribes', () => {
    const s = new Store({ a: 1 });
    const fn = vi.fn();
    const off = s.subscribe(['a'], fn);
    fn.mockClear();
    off();
    s.set({ a: 2 });
    s.flush();
    expect(fn).not.toHaveBeenCalled();
  });
});
