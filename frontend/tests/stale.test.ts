import { describe, expect, it } from 'vitest';
import { ageText, depthText, staleAge, STALE_AFTER_MS } from '../src/stale';

describe('stale data', () => {
  it('is live on an open link with recent frames, stale after the threshold', () => {
    expect(staleAge({ state: 'open', lastFrameAt: 1000 }, 1000 + STALE_AFTER_MS)).toBeNull();
    expect(staleAge({ state: 'open', lastFrameAt: 1000 }, 1001 + STALE_AFTER_MS)).toBe(1 + STALE_AFTER_MS);
  });
  it('is stale at once when the link is not open, with the age of the last frame', () => {
    expect(staleAge({ state: 'reconnecting', lastFrameAt: 1000 }, 1200)).toBe(200);
    expect(staleAge({ state: 'closed', lastFrameAt: 1000 }, 13_000)).toBe(12_000);
  });
  it('has nothing to grey before the first frame', () => {
    expect(staleAge({ state: 'reconnecting', lastFrameAt: 0 }, 5000)).toBeNull();
  });
  it('says how old', () => {
    expect(ageText(2500)).toBe('data 2.5 s old');
    expect(ageText(42_000)).toBe('data 42 s old');
    expect(ageText(180_000)).toBe('data 3 min old');
  });
});

describe('depth display', () => {
  it('reads "surfaced" above the surface (NED: depth < 0)', () => {
    expect(depthText(-0.2)).toEqual({ text: 'surfaced', surfaced: true });
    expect(depthText(0)).toEqual({ text: '0.000', surfaced: false });
    expect(depthText(10.12345)).toEqual({ text: '10.123', surfaced: false });
    expect(depthText(NaN).text).toBe('—');
  });
});
