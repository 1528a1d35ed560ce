// End-to-end: recorded sessions in the built dashboard against a real `uvms serve` (recordings
// in a temporary folder): the recording switch (off, on: a new session), a marker with a note
// (key M), the Recordings view, a replay of the session while it is still recorded (frames in
// the plots, the marker on the timeline, seek, speed, back to live while the live session ran
// on; the 3D panel shows the page's own replay view of the session — its frame switches to it,
// seeking and playing move its scene — and the live view again after), a CSV downloaded from the page holding the marker's note, rename and notes, the delete
// refused to a pilot's page (it says why), and an admin's page deleting the session it replays. Generous limits, polls only: CI is a loaded 2-core machine.
import { readFileSync } from 'node:fs';
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { viewerFrameUrl } from '../src/panels/viewer';
import { api, artifact, diagnose, freePort, HAVE_CHROMIUM, laps, pageUrl, startBoth, TOKENS, waitFor, waitForControl, type Backend, type BrowserSession } from './harness';

interface ReplayView {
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
interface ReplayScene {
  session: string;
  id: string | null;
  url: string | null;
  error: string | null;
}
/** GET /api/replay/views/{id}/scene: the replay view's Viewer.scene_state() */
interface Scene {
  sim_time: number | null;
  vehicles: { label: string; ned: [number, number, number]; trail_points: number }[];
  clients: unknown[];
}
declare const window: {
  __uvms: {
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
  };
};
const hook = <T>(page: Page, f: (h: typeof window.__uvms) => T) => page.evaluate(`(${f.toString()})(window.__uvms)`) as Promise<T>;
const replay = (page: Page) => page.evaluate(() => window.__uvms.replay);
const replayScene = (page: Page) => page.evaluate(() => window.__uvms.replayScene);
const frameSrc = (page: Page) => page.locator('#viewer-frame').getAttribute('src');

describe.skipIf(!HAVE_CHROMIUM)('recorded sessions in the page against a real backend', () => {
  let backend: Backend;
  let browser: BrowserSession;
  let page: Page;
  const pageErrors: string[] = [];

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({ UVMS_VIEWER_PORT: String(await freePort()) }, 1400, 900)); // the 3D view on: the replay gets its own
    page = browser.page;
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(pageUrl(backend));
    await waitFor('connected', () => hook(page, (h) => h.connected), 120_000);
    await waitForControl(backend, page);
  }, 240_000);

  afterAll(async () => {
    if (page) await page.screenshot({ path: artifact('recordings-final.png') }).catch(() => undefined);
    await browser?.close();
    await backend?.stop();
  });

  test('record, mark, replay while recording, seek, change speed, back to live, download the CSV', async () => {
    try {
      const toggle = page.getByTestId('rec-toggle');
      const lap = laps('recordings');
      // recording is on at the server's start: switch it off (asks first), then on (a new session)
      await expect.poll(() => toggle.getAttribute('data-state'), { timeout: 60_000 }).toBe('on');
      const first = await toggle.getAttribute('data-session');
      lap('recording on at the start');
      await toggle.click();
      await page.getByTestId('confirm-ok').click();
      await expect.poll(() => toggle.getAttribute('data-state'), { timeout: 60_000 }).toBe('off');
      lap('recording switched off');
      await toggle.click();
      await expect.poll(() => toggle.getAttribute('data-state'), { timeout: 60_000 }).toBe('on');
      const sid = (await toggle.getAttribute('data-session')) ?? '';
      expect(sid).not.toBe('');
      expect(sid).not.toBe(first);
      await expect.poll(() => toggle.textContent(), { timeout: 60_000 }).toMatch(/B$/); // its size

      lap('recording switched off and on');
      // a marker with a note: key M puts the cursor in the page's note field, Enter drops it
      // (no window.prompt: a dialog would fail this test)
      const t0 = await hook(page, (h) => h.simTime);
      await waitFor('a second of sim time recorded', async () => (await hook(page, (h) => h.simTime)) > t0 + 1, 120_000);
      const note = `e2e replay marker ${Date.now()}`;
      const onDialog = (d: import('playwright-core').Dialog) => void d.dismiss().then(() => { throw new Error(`unexpected dialog: ${d.message()}`); });
      page.on('dialog', onDialog);
      await page.getByTestId('keyboard-toggle').click();
      await expect.poll(() => page.getByTestId('keyboard-toggle').getAttribute('aria-pressed'), { timeout: 30_000 }).toBe('true');
      await page.click('h3');
      await page.keyboard.press('m');
      await expect.poll(() => page.evaluate(() => document.activeElement?.getAttribute('data-testid')), { timeout: 30_000 }).toBe('marker-note');
      await page.keyboard.type(note);
      await page.keyboard.press('Enter');
      const mark = await waitFor('the marker in the session', async () => {
        const d = (await api(backend, 'GET', `/api/sessions/${sid}`)) as { markers_list?: { summary: string; sim_time: number }[] };
        return d.markers_list?.find((m) => m.summary === note);
      }, 60_000);
      page.off('dialog', onDialog);
      await page.getByTestId('keyboard-toggle').click();
      const t1 = await hook(page, (h) => h.simTime);
      await waitFor('two more seconds recorded', async () => (await hook(page, (h) => h.simTime)) > t1 + 2, 120_000);

      lap('marker dropped, 2 s more recorded');
      // the Recordings view lists the session being recorded; replay it
      await page.getByTestId('open-recordings').click();
      const row = page.locator(`tr[data-session="${sid}"]`);
      await row.waitFor({ timeout: 60_000 });
      expect(await row.getAttribute('data-status')).toBe('recording');
      expect(await page.getByTestId('recordings-bytes').textContent()).toMatch(/on disk/);
      await page.getByTestId(`replay-${sid}`).click();
      await page.locator('#recordings-view[hidden]').waitFor({ state: 'attached' });
      const bar = page.getByTestId('replay-bar');
      await bar.waitFor();
      expect(await page.getByTestId('replay-title').textContent()).toContain(sid);
      lap('recordings view, replay opened');
      // the 3D panel shows this page's replay view of the session, not the live view
      const liveUrl = (await hook(page, (h) => h.viewerUrl)) ?? '';
      expect(liveUrl).toMatch(/^http:\/\/127\.0\.0\.1:\d+$/);
      const rs = await waitFor('the replay view opened', async () => {
        const s = await replayScene(page);
        return s?.url ? s : null;
      }, 60_000);
      expect(rs.session).toBe(sid);
      expect(rs.url).not.toBe(liveUrl);
      await expect.poll(() => frameSrc(page), { timeout: 60_000 }).toBe(viewerFrameUrl(rs.url, TOKENS.pilot));
      expect(await page.locator('#panel-viewer').getAttribute('data-mode')).toBe('replay');
      expect(await page.getByTestId('viewer-mode-note').textContent()).toBe(`REPLAY ${sid}`);
      const scene = (): Promise<Scene> => api(backend, 'GET', `/api/replay/views/${rs.id}/scene`) as Promise<Scene>;
      await waitFor('the page\'s viser client on the replay view, a vehicle drawn', async () => {
        const s = await scene();
        return s.clients.length > 0 && s.vehicles.length === 1;
      }, 120_000);
      await waitFor('replay frames in the plots', async () => {
        const v = await replay(page);
        return v && v.frames > 20 && (await hook(page, (h) => h.replaying)) && (await hook(page, (h) => h.bufferedSamples)) > 20;
      }, 120_000);
      expect(await page.locator('#plots-replay').isVisible()).toBe(true); // the replay's plots in place of the live ones
      expect(await page.locator('#plots').isVisible()).toBe(false);
      const depthPoints = await hook(page, (h) => h.plots().find((p) => p.id === 'depth')?.series[0]?.points ?? 0);
      expect(depthPoints).toBeGreaterThan(0);
      const marker = page.locator(`[data-testid="replay-marker"][data-note="${note}"]`);
      await marker.waitFor({ state: 'attached', timeout: 60_000 });
      await marker.hover();
      await expect.poll(() => page.getByTestId('replay-tip').textContent(), { timeout: 30_000 }).toContain(note);
      await page.screenshot({ path: artifact('replay-playing.png') });

      lap('replay view and frames, marker shown');
      // pause, then seek by a click on the track: the frame there is shown, paused
      await page.getByTestId('replay-play').click();
      await expect.poll(async () => (await replay(page))?.playing, { timeout: 30_000 }).toBe(false);
      const len = (await replay(page))!.length;
      expect(len).toBeGreaterThan(2);
      const box = (await page.getByTestId('replay-track').boundingBox())!;
      await page.mouse.click(box.x + box.width * 0.25, box.y + box.height / 2);
      await waitFor('the seek shown', async () => {
        const v = await replay(page);
        return v && !v.playing && Math.abs(v.position - 0.25 * len) < Math.max(0.5, 0.05 * len) && (await hook(page, (h) => h.bufferedSamples)) > 0;
      }, 60_000);
      const [x0] = await hook(page, (h) => h.xRange);
      expect(x0).toBeLessThan(0.25 * len + 1);
      lap('paused, seeked');
      // the replay scene is where the player is: the same sim time, the recorded path up to it
      // (the paused seek's preview frames may still be coming: compared with the player's state)
      let last = '';
      const { s: seen, v: atSeek } = await waitFor('the replay scene at the seek', async () => {
        const v = (await replay(page))!;
        const s = await scene();
        last = JSON.stringify({ page: { position: v.position, simTime: v.simTime, status: v.status }, scene: s.sim_time, view: await api(backend, 'GET', `/api/replay/views/${rs.id}`) });
        return !v.playing && s.sim_time !== null && Math.abs(s.sim_time - v.simTime) < 0.05 ? { s, v } : null;
      }, 60_000).catch((e: Error) => {
        throw new Error(`${e.message}; last seen ${last}`);
      });
      expect(seen.vehicles[0].trail_points).toBeGreaterThan(1);
      const rec = (await api(backend, 'GET', `/api/replay/views/${rs.id}`)) as { position: number; playing: boolean };
      expect(rec.playing).toBe(false);
      expect(Math.abs(rec.position - atSeek.position)).toBeLessThan(0.05);

      lap('replay scene at the seek');
      // the fastest speed, play: the position moves on from the seek
      await page.getByTestId('replay-speed').selectOption('10');
      await expect.poll(async () => (await replay(page))?.speed, { timeout: 30_000 }).toBe(10);
      await page.getByTestId('replay-play').click();
      const from = (await replay(page))!.position;
      await waitFor('playing at 10x', async () => {
        const v = await replay(page);
        return v && v.playing && v.position > from + 0.5;
      }, 60_000);
      await waitFor('the replay scene playing on', async () => {
        const s = await scene();
        return s.sim_time !== null && s.sim_time > seen.sim_time! + 0.5;
      }, 60_000);
      lap('10x playing');
      // at the end of what is stored the player follows the session being recorded
      await waitFor('at the live edge', async () => ['waiting', 'playing'].includes((await replay(page))?.status ?? '') && (await replay(page))!.position > len * 0.9, 120_000);
      await page.screenshot({ path: artifact('replay-fast.png') });

      lap('live edge reached');
      // back to live: the live plots again, the live session ran on meanwhile
      const liveBefore = await hook(page, (h) => h.simTime);
      await page.getByTestId('replay-back-live').click();
      await waitFor('live again', async () => (await replay(page)) === null && !(await hook(page, (h) => h.replaying)), 30_000);
      await bar.waitFor({ state: 'hidden' });
      expect(await page.locator('#plots').isVisible()).toBe(true);
      expect(await page.locator('#plots-replay').count()).toBe(0);
      lap('back to live plots');
      // the 3D panel is live again and the replay view is closed on the server
      await expect.poll(() => frameSrc(page), { timeout: 60_000 }).toBe(viewerFrameUrl(liveUrl, TOKENS.pilot));
      expect(await page.locator('#panel-viewer').getAttribute('data-mode')).toBe('live');
      expect(await page.getByTestId('viewer-mode-note').isVisible()).toBe(false);
      await waitFor('the replay view closed', async () => ((await api(backend, 'GET', '/api/replay/views')) as { open: number }).open === 0, 30_000);
      await expect(api(backend, 'GET', `/api/replay/views/${rs.id}`)).rejects.toThrow(/404/);
      await waitFor('live sim time advancing', async () => (await hook(page, (h) => h.simTime)) > liveBefore + 0.5, 60_000);
      expect(liveBefore).toBeGreaterThan(t1);

      lap('3D live again, live time on');
      // the CSV downloaded from the page (with the page's token) holds the marker's note
      await page.getByTestId('open-recordings').click();
      await page.locator(`tr[data-session="${sid}"] .camp-open`).click();
      await expect.poll(() => page.getByTestId('session-detail').getAttribute('data-id'), { timeout: 30_000 }).toBe(sid);
      // the session detail lists its markers: time and note
      await expect.poll(() => page.getByTestId('session-markers').textContent(), { timeout: 30_000 }).toContain(note);
      expect(await page.getByTestId('session-markers').locator('tbody tr td:nth-child(2)').first().textContent()).toMatch(/^\d+\.\d{2} s$/);
      lap('session detail');
      // the page streams the export and saves it when the last byte came; a failure says what
      // the page showed (its error line, the progress) and the server's last events. The range
      // typed in the page is the two seconds around the marker: the whole session (minutes of
      // rows by now on a loaded host, in the export's low-priority process) once took over the
      // 120 s the download may take; the marker's row and the CSV's columns are the same in either
      await page.getByTestId('export-from').fill(Math.max(0, mark.sim_time - 1).toFixed(3));
      await page.getByTestId('export-to').fill((mark.sim_time + 1).toFixed(3));
      const [download] = await Promise.all([page.waitForEvent('download', { timeout: 120_000 }), page.getByTestId('download-csv').click()]).catch(async (e: Error) => {
        const shown = await page.locator('[data-error-for="session"]').textContent().catch(() => '');
        const progress = await page.getByTestId('export-progress').textContent().catch(() => '');
        throw new Error(`${e.message}\nthe page's error line: ${shown}\nits export progress: ${progress}\n${await diagnose(backend, page)}`);
      });
      const csv = readFileSync((await download.path())!, 'utf8');
      expect(csv.split('\n')[0]).toContain('depth_m');
      expect(csv.trim().split('\n').length, 'rows of the two seconds besides the header').toBeGreaterThan(1);
      expect(download.suggestedFilename()).toMatch(/\.csv$/);
      lap('data CSV downloaded');
      // the marker is in the events CSV beside it (markers and events, one row each)
      const [events] = await Promise.all([page.waitForEvent('download', { timeout: 120_000 }), page.getByTestId('download-events').click()]);
      const eventsCsv = readFileSync((await events.path())!, 'utf8');
      expect(eventsCsv.split('\n')[0]).toContain('kind');
      expect(eventsCsv).toContain(note);
      expect(events.suggestedFilename()).toMatch(/\.events\.csv$/);

      lap('events CSV downloaded');
      // a range that is not a number is refused in the page
      await page.getByTestId('export-from').fill('1,5');
      await page.getByTestId('download-csv').click();
      await expect.poll(() => page.locator('[data-error-for="session"]').textContent(), { timeout: 30_000 }).toMatch(/comma/);
      await page.getByTestId('export-from').fill('');
      await page.getByTestId('export-to').fill('');

      lap('bad range refused');
      // rename and notes
      await page.getByTestId('session-name').fill('e2e dive');
      await page.getByTestId('session-rename').click();
      await expect.poll(() => row.locator('.camp-open').textContent(), { timeout: 30_000 }).toBe('e2e dive');
      await page.getByTestId('session-notes').fill('jets on at the marker');
      await page.getByTestId('session-save-notes').click();
      await expect.poll(() => row.locator('.camp-open').getAttribute('title'), { timeout: 30_000 }).toBe('jets on at the marker');

      lap('renamed, notes');
      // deleting needs the admin token: the pilot's page says so before any click (the session
      // being recorded is not deletable at all: use the first, closed one)
      await page.locator(`tr[data-session="${first}"] .camp-open`).click();
      await expect.poll(() => page.getByTestId('session-detail').getAttribute('data-id'), { timeout: 30_000 }).toBe(first);
      await expect.poll(() => page.getByTestId('delete-why').textContent(), { timeout: 30_000 }).toMatch(/needs the admin token .*pilot/);
      expect(await page.getByTestId('session-delete').isDisabled()).toBe(true);
      await page.getByTestId('close-recordings').click();

      lap('delete refused to pilot');
      // an admin's page deletes the session it is replaying: asked first (saying the replay
      // stops), then gone from the list, and the page is back to live
      const admin = await browser.context.newPage();
      admin.on('pageerror', (e) => pageErrors.push(String(e)));
      try {
        await admin.goto(`${backend.url}/?token=${TOKENS.admin}`);
        await waitFor('admin connected', () => hook(admin, (h) => h.connected), 120_000);
        lap('admin page connected');
        await admin.getByTestId('open-recordings').click();
        await admin.getByTestId(`replay-${first}`).click();
        await waitFor('admin replay frames', async () => ((await replay(admin))?.frames ?? 0) > 0, 120_000);
        lap('admin replaying');
        await admin.getByTestId('open-recordings').click();
        await admin.locator(`tr[data-session="${first}"] .camp-open`).click();
        await expect.poll(() => admin.getByTestId('session-detail').getAttribute('data-id'), { timeout: 30_000 }).toBe(first);
        expect(await admin.getByTestId('session-delete').isDisabled()).toBe(false);
        lap('admin session detail');
        await admin.getByTestId('session-delete').click();
        await admin.getByTestId('confirm-dialog').waitFor();
        expect(await admin.getByTestId('confirm-dialog').textContent()).toMatch(/being replayed/);
        await admin.getByTestId('confirm-ok').click();
        await admin.locator(`tr[data-session="${first}"]`).waitFor({ state: 'detached', timeout: 60_000 });
        await waitFor('admin back to live', async () => (await replay(admin)) === null, 30_000);
        expect(((await api(backend, 'GET', '/api/sessions')) as { sessions: { id: string }[] }).sessions.map((x) => x.id)).not.toContain(first);
      } finally {
        await admin.close();
      }
      lap('admin deleted the replayed session');
      expect(pageErrors).toEqual([]);
    } catch (e) {
      console.error(await diagnose(backend, page));
      throw e;
    }
  }, 900_000);
});
