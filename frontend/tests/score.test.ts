// @vitest-environment happy-dom
import { beforeEach, describe, expect, it } from 'vitest';
import { scorePanel } from '../src/panels/score';
import { createPageStore, type PageStore } from '../src/state';
import type { SessionState } from '../src/telemetry';

const score = (d: number, h: number) => ({ samples: 100, depth_rms_m: d, depth_peak_m: 2 * d, heading_rms_deg: h, heading_peak_deg: 2 * h });
const win = (t0: number, disturbance: string | null) => ({
  t0_s: t0,
  duration_s: 4,
  disturbance,
  plants: { pid: score(0.2, 1.5), asmc: score(0.1, 2.5), 'ndo-asmc': score(0.05, 3.5) },
  best: { depth: 'ndo-asmc', heading: 'pid' },
});

describe('compare score', () => {
  let store: PageStore;
  beforeEach(() => {
    document.body.textContent = '';
    store = createPageStore();
    document.body.append(scorePanel(store));
  });

  it('is hidden with one plant and names the best controller per channel in each window', () => {
    store.set({ session: { comparison: null } as unknown as SessionState });
    store.flush();
    expect(document.querySelector<HTMLElement>('#compare-score')!.hidden).toBe(true);
    store.set({ session: { comparison: { since_compare: win(10, null), since_disturbance: win(12, 'kick') } } as unknown as SessionState });
    store.flush();
    const el = document.querySelector<HTMLElement>('#compare-score')!;
    expect(el.hidden).toBe(false);
    expect(el.querySelector('[data-testid=score-dist-head]')!.textContent).toBe('since disturbance kick (sim 12.0 s, 4.0 s): best depth NDO-ASMC · best heading PID');
    const row = el.querySelector('#score-since-dist tr[data-plant=ndo-asmc]')!;
    expect([...row.querySelectorAll('td')].map((c) => c.textContent)).toEqual(['0.050 ★', '0.100', '3.50', '7.00']);
    expect(el.querySelector('#score-since-compare tr[data-plant=pid] td.best')!.textContent).toBe('1.50 ★');
  });

  it('says when no disturbance has acted since compare began', () => {
    store.set({ session: { comparison: { since_compare: win(10, null), since_disturbance: null } } as unknown as SessionState });
    store.flush();
    expect(document.querySelector('[data-testid=score-dist-head]')!.textContent).toBe('since the last disturbance: none has acted since compare began');
    expect(document.querySelector('#score-since-dist')).toBeNull();
  });
});
