// @vitest-environment happy-dom
import { describe, expect, it } from 'vitest';
import { loadPlotPrefs, PLOT_PREFS_KEY, savePlotPrefs, toCsv } from '../src/plotprefs';

const IDS = ['depth', 'heading', 'error', 'sigma'];
function mem(init: Record<string, string> = {}) {
  const m = new Map(Object.entries(init));
  return { getItem: (k: string) => m.get(k) ?? null, setItem: (k: string, v: string) => void m.set(k, v), m };
}

describe('plot chooser persistence', () => {
  it('round-trips the hidden panels through storage', () => {
    const s = mem();
    expect(loadPlotPrefs(IDS, s)).toEqual({ hidden: [] });
    savePlotPrefs({ hidden: ['sigma', 'error', 'sigma'] }, s);
    expect(JSON.parse(s.m.get(PLOT_PREFS_KEY)!)).toEqual({ hidden: ['sigma', 'error'] });
    expect(loadPlotPrefs(IDS, s)).toEqual({ hidden: ['sigma', 'error'] });
  });
  it('drops unknown panels, broken JSON and a choice that hides everything', () => {
    expect(loadPlotPrefs(IDS, mem({ [PLOT_PREFS_KEY]: '{"hidden":["gone","sigma",3]}' }))).toEqual({ hidden: ['sigma'] });
    expect(loadPlotPrefs(IDS, mem({ [PLOT_PREFS_KEY]: 'not json' }))).toEqual({ hidden: [] });
    expect(loadPlotPrefs(IDS, mem({ [PLOT_PREFS_KEY]: JSON.stringify({ hidden: IDS }) }))).toEqual({ hidden: [] });
    expect(loadPlotPrefs(IDS, null)).toEqual({ hidden: [] });
  });
  it('survives a storage that throws', () => {
    const bad = { getItem: () => { throw new Error('denied'); }, setItem: () => { throw new Error('full'); } }; // prettier-ignore
    expect(loadPlotPrefs(IDS, bad)).toEqual({ hidden: [] });
    expect(() => savePlotPrefs({ hidden: ['sigma'] }, bad)).not.toThrow();
  });
});

describe('CSV of the visible range', () => {
  it('writes a header, one row per sample, empty cells for NaN and quotes labels with commas', () => {
    const csv = toCsv(['t_s', 'depth_m[pid]', 'a,b'], [Float64Array.of(1, 2), Float64Array.of(0.5, NaN), [3, 4]]);
    expect(csv).toBe('t_s,depth_m[pid],"a,b"\n1,0.5,3\n2,,4\n');
  });
});

describe('custom panel channels', () => {
  it('are kept next to the hidden panels, deduplicated, bounded, names only', async () => {
    const { loadCustomChannels, saveCustomChannels, MAX_CUSTOM, channelUnit } = await import('../src/plotprefs');
    const s = mem();
    savePlotPrefs({ hidden: ['sigma'] }, s);
    saveCustomChannels(['dist_Z_N', 'dist_Z_N', 'coupling_Z_N'], s);
    expect(loadCustomChannels(s)).toEqual(['dist_Z_N', 'coupling_Z_N']);
    expect(loadPlotPrefs(IDS, s).hidden).toEqual(['sigma']); // one does not erase the other
    savePlotPrefs({ hidden: [] }, s);
    expect(loadCustomChannels(s)).toEqual(['dist_Z_N', 'coupling_Z_N']);
    saveCustomChannels(Array.from({ length: 10 }, (_, i) => `c${i}_m`), s);
    expect(loadCustomChannels(s)).toHaveLength(MAX_CUSTOM);
    expect(loadCustomChannels(mem({ [PLOT_PREFS_KEY]: '{"custom":["ok_m","<script>",7]}' }))).toEqual(['ok_m']);
    expect([channelUnit('dist_Z_N'), channelUnit('tau_k_Nm'), channelUnit('u_mps'), channelUnit('r_dps'), channelUnit('sat_1'), channelUnit('sigma_heading')]).toEqual(['N', 'N·m', 'm/s', '°/s', '', 'rad/s']);
  });
});
