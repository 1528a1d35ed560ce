// How controller modes look on the page: a colour and a display name per mode (the modes
// themselves come from GET /api/capabilities).

export const MODE_COLORS: Record<string, string> = {
  pid: '#3ddc84', // green
  asmc: '#ff9f1c', // orange
  'ndo-asmc': '#4da3ff', // blue
};
export const MODE_NAMES: Record<string, string> = { pid: 'PID', asmc: 'ASMC', 'ndo-asmc': 'NDO-ASMC' };
export const modeColor = (m: string): string => MODE_COLORS[m] ?? '#c8d0da';
export const modeName = (m: string): string => MODE_NAMES[m] ?? m;
