// What the operator chose about the plots, kept in the browser (localStorage): which panels are
// shown, in the order of the definitions. Unknown or broken stored values fall back to all.

import { signalUnit } from './signals';

export const PLOT_PREFS_KEY = 'uvms.plots.v1';

export interface PlotPrefs {
  /** ids of the panels the operator hid */
  hidden: string[];
  /** telemetry channels of the "custom" panel, in the order chosen (at most MAX_CUSTOM) */
  custom?: string[];
}

export const MAX_CUSTOM = 6;

/** The custom panel's channels kept in the browser (names only: the hello decides what exists). */
export function loadCustomChannels(storage: StorageLike | null = globalThis.localStorage ?? null): string[] {
  try {
    const v = JSON.parse(storage?.getItem(PLOT_PREFS_KEY) ?? '{}') as { custom?: unknown };
    return Array.isArray(v.custom) ? [...new Set(v.custom.filter((x): x is string => typeof x === 'string' && /^[\w.]+$/.test(x)))].slice(0, MAX_CUSTOM) : [];
  } catch {
    return [];
  }
}

export function saveCustomChannels(custom: string[], storage: StorageLike | null = globalThis.localStorage ?? null): void {
  try {
    const v = JSON.parse(storage?.getItem(PLOT_PREFS_KEY) ?? '{}') as Record<string, unknown>;
    storage?.setItem(PLOT_PREFS_KEY, JSON.stringify({ ...v, custom: [...new Set(custom)].slice(0, MAX_CUSTOM) }));
  } catch {
    /* the choice lasts for this page only */
  }
}

/** The display unit of a telemetry channel: the server's signal catalogue's (./signals). */
export const channelUnit = signalUnit;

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
    const v = JSON.parse(storage?.getItem(PLOT_PREFS_KEY) ?? '{}') as Record<string, unknown>;
    storage?.setItem(PLOT_PREFS_KEY, JSON.stringify({ ...v, hidden: [...new Set(p.hidden)] }));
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
