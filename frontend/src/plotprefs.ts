// What the operator chose about the plots, kept in the browser (localStorage): which panels are
// shown, in the order of the definitions. Unknown or broken stored values fall back to all.

export const PLOT_PREFS_KEY = 'uvms.plots.v1';

export interface PlotPrefs {
  /** ids of the panels the operator hid */
  hidden: string[];
}

type StorageLike = Pick<Storage, 'getItem' | 'setItem'>;

export function loadPlotPrefs(ids: readonly string[], storage: StorageLike | null = globalThis.localStorage ?? null): PlotPrefs {
  try {
    const raw = storage?.getItem(PLOT_PREFS_KEY);
    if (!raw) return { hidden: [] };
    const v = JSON.parse(raw) as { hidden?: unknown };
    const hidden = Array.isArray(v.hidden) ? v.hidden.filter((x): x is string => typeof x === 'string' && ids.includes(x)) : [];
    return { hidden: hidden.length >= ids.length ? [] : hidden }; // never hide everything
  } catch {
    return { hidden: [] };
  }
}

export function savePlotPrefs(p: PlotPrefs, storage: StorageLike | null = globalThis.localStorage ?? null): void {
  try {
    storage?.setItem(PLOT_PREFS_KEY, JSON.stringify({ hidden: [...new Set(p.hidden)] }));
  } catch {
    /* private mode or full storage: the choice lasts for this page only */
  }
}

/** CSV text: a header row, then one row per sample; NaN as an empty cell. */
export function toCsv(header: string[], columns: ArrayLike<number>[]): string {
  const q = (s: string) => (/[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s);
  const n = columns.length ? Math.min(...columns.map((c) => c.length)) : 0;
  const rows = [header.map(q).join(',')];
  for (let i = 0; i < n; i++) rows.push(columns.map((c) => (Number.isFinite(c[i]) ? String(c[i]) : '')).join(','));
  return rows.join('\n') + '\n';
}
