// What the recorded-session browser tests (recordings.e2e.ts, replay.e2e.ts) read of the page:
// its test hook `window.__uvms` (the recording switch, the replay player and its 3D view), and
// the replay view's scene on the server.
import type { Page } from 'playwright-core';

export interface ReplayView {
  session: string;
  length: number;
  position: number;
  speed: number;
  playing: boolean;
  status: string;
  frames: number;
  marks: { kind: string; summary: string; pos: number }[];
  segment: number;
  simTime: number;
}
export interface ReplayScene {
  session: string;
  id: string | null;
  url: string | null;
  error: string | null;
}
/** GET /api/replay/views/{id}/scene: the replay view's Viewer.scene_state() */
export interface Scene {
  sim_time: number | null;
  vehicles: { label: string; ned: [number, number, number]; trail_points: number }[];
  clients: unknown[];
}
export interface RecordedHook {
  simTime: number;
  connected: boolean;
  replay: ReplayView | null;
  replayScene: ReplayScene | null;
  viewerUrl: string | null | undefined;
  replaying: boolean;
  recording: { enabled: boolean; session: string | null; bytes: number | null } | null;
  bufferedSamples: number;
  xRange: [number, number];
  plots(): { id: string; series: { points: number }[] }[];
}

/** `f` run in the page on its hook (`f` is sent as source: it may use nothing but `h`). */
export const hook = <T>(page: Page, f: (h: RecordedHook) => T) => page.evaluate(`(${f.toString()})(window.__uvms)`) as Promise<T>;
export const replay = (page: Page) => hook(page, (h) => h.replay);
export const replayScene = (page: Page) => hook(page, (h) => h.replayScene);
export const frameSrc = (page: Page) => page.locator('#viewer-frame').getAttribute('src');
