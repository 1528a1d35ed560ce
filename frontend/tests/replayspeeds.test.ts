// @vitest-environment happy-dom
// The replay speeds the page offers include 4× (issue 23.12; the server takes 0.1..10).
import { describe, expect, it } from 'vitest';
import { replayBar } from '../src/panels/replaybar';
import type { ReplayPlayer } from '../src/replay';
import { createPageStore } from '../src/state';

describe('replay speeds', () => {
  it('offers 4× among the speeds', () => {
    const bar = replayBar(createPageStore(), {} as unknown as ReplayPlayer);
    const options = [...bar.el.querySelectorAll<HTMLOptionElement>('[data-testid=replay-speed] option')];
    expect(options.map((o) => o.textContent)).toEqual(['0.1×', '0.25×', '0.5×', '1×', '2×', '4×', '5×', '10×']);
  });
});
