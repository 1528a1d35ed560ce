// What the recorded-session browser tests (recordings.e2e.ts, replay.e2e.ts) share: their page
// against its own backend (`recordedPage`), what they read of it (its test hook `window.__uvms`:
// the recording switch, the replay player and its 3D view) and the replay view's scene on the
// server.
import type { Page } from 'playwright-core';
import { afterAll, beforeAll } from 'vitest';
import { artifact, pageUrl, startBoth, waitFor, waitForControl, type Backend, type BrowserSession } from './harness';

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

/** A file's page against its own backend, filled in by the `beforeAll` this registers: */
export interface RecordedPage {
  backend: Backend;
  browser: BrowserSession;
  /** connected and holding control when the file's tests start */
  page: Page;
  /** the page's uncaught errors (a test ends by expecting none) */
  pageErrors: string[];
}

/** Call inside a file's `describe`: a backend started with `env()` (called in `beforeAll`, so
 *  it may pick a free port) and chromium at 1400 × 900 side by side, the page loaded with the
 *  pilot token, connected and holding control; afterwards its screenshot as `<name>-final.png`
 *  (for the CI log), then both closed. */
export function recordedPage(name: string, env: () => Promise<Record<string, string>>): RecordedPage {
  const f = { pageErrors: [] as string[] } as RecordedPage;
  beforeAll(async () => {
    Object.assign(f, await startBoth(await env(), 1400, 900));
    f.page = f.browser.page;
    f.page.on('pageerror', (e) => f.pageErrors.push(String(e)));
    await f.page.goto(pageUrl(f.backend));
    await waitFor('connected', () => hook(f.page, (h) => h.connected), 120_000);
    await waitForControl(f.backend, f.page);
  }, 240_000);
  afterAll(async () => {
    if (f.page) await f.page.screenshot({ path: artifact(`${name}-final.png`) }).catch(() => undefined);
    await f.browser?.close();
    await f.backend?.stop();
  });
  return f;
}
