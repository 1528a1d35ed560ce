// How controller modes look on the page: a colour and a display label per mode, generated from
// the server's backend/display.py (the 3D view uses the same); the modes themselves come from
// GET /api/capabilities.

import { MODE_COLORS, MODE_LABELS } from './generated/signals';

export { MODE_COLORS, MODE_LABELS };
export const modeColor = (m: string): string => MODE_COLORS[m] ?? '#c8d0da';
export const modeName = (m: string): string => MODE_LABELS[m] ?? m;
