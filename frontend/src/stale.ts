// When the page's numbers stop being current: the link is not open, or no frame came for a
// while. The readouts then grey out and say how old they are instead of looking live.

import type { LinkStats } from './connection';

/** No frame for this long on an open link counts as stale (the link pill says "stalled"). */
export const STALE_AFTER_MS = 2000;

/** Age of the newest data in ms when it is stale, else null (also null before any frame). */
export function staleAge(s: Pick<LinkStats, 'state' | 'lastFrameAt'>, now: number, after = STALE_AFTER_MS): number | null {
  if (!s.lastFrameAt) return null;
  const age = Math.max(0, now - s.lastFrameAt);
  return s.state !== 'open' || age > after ? age : null;
}

/** "data 12 s old", "data 2.5 s old", "data 3 min old". */
export function ageText(ms: number): string {
  const s = ms / 1000;
  if (s < 10) return `data ${s.toFixed(1)} s old`;
  if (s < 120) return `data ${s.toFixed(0)} s old`;
  return `data ${(s / 60).toFixed(0)} min old`;
}

/** A depth for display: NED depth is positive down, so below zero the vehicle is at the surface. */
export function depthText(v: number, digits = 3): { text: string; surfaced: boolean } {
  if (!Number.isFinite(v)) return { text: '—', surfaced: false };
  if (v < 0) return { text: 'surfaced', surfaced: true };
  return { text: v.toFixed(digits), surfaced: false };
}
