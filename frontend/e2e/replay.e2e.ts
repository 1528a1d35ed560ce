// End-to-end: the replay of a recorded session in the built dashboard against a real `uvms
// serve` with the 3D view (recordings in a temporary folder): a replay of the session while it
// is still recorded (frames in the plots, the marker on the timeline, seek, speed, back to live
// while the live session ran on; the 3D panel shows the page's own replay view of the session —
// its frame switches to it, seeking and playing move its scene — and the live view again
// after), and an admin's page deleting the session it replays. The sessions and the marker are
// made through the REST API: the page's recording switch and marker key are recordings.e2e.ts's
// (the two files run side by side, each with its own backend). Generous limits, polls only: CI
// is a loaded 2-core machine.
import { describe, expect, test } from 'vitest';
import { viewerFrameUrl } from '../src/panels/viewer';
import { api, artifact, diagnose, freePort, HAVE_CHROMIUM, laps, TOKENS, waitFor } from './harness';
import { frameSrc, hook, recordedPage, replay, replayScene, type Scene } from './recorded';

interface RecordingStatus {
  enabled: boolean;
  session: string | null;
}

describe.skipIf(!HAVE_CHROMIUM)('the replay of a recorded session in the page against a real backend', () => {
  const f = recordedPage('replay', async () => ({ UVMS_VIEWER_PORT: String(await freePort()) })); // the 3D view on: the replay gets its own

  test('replay while recording, seek, change speed, back to live; an admin deletes the session it replays', async () => {
    const { backend, browser, page, pageErrors } = f;
    try {
      const lap = laps('replay');
      // recording is on at the server's start: switched off (the first session closed) and on
      // again (a new session) through the API, with the page's token and lease
      const first = (await waitFor('recording on at the start', async () => ((await api(backend, 'GET', '/api/recording')) as RecordingStatus).session, 60_000)) as string;
      const off = (await api(backend, 'PUT', '/api/recording', { enabled: false })) as RecordingStatus;
      expect(off.enabled).toBe(false);
      const on = (await api(backend, 'PUT', '/api/recording', { enabled: true })) as RecordingStatus;
      const sid = on.session ?? '';
      expect(sid).not.toBe('');
      expect(sid).not.toBe(first);
      lap('recording switched off and on');
      // a marker with a note a second into the session, then two more seconds recorded
      const t0 = await hook(page, (h) => h.simTime);
      await waitFor('a second of sim time recorded', async () => (await hook(page, (h) => h.simTime)) > t0 + 1, 120_000);
      const note = `e2e replay marker ${Date.now()}`;
      await api(backend, 'POST', '/api/recording/markers', { note });
      await waitFor('the marker in the session', async () => {
        const d = (await api(backend, 'GET', `/api/sessions/${sid}`)) as { markers_list?: { summary: string }[] };
        return d.markers_list?.find((m) => m.summary === note);
      }, 60_000);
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
        return s?.url ? { ...s, url: s.url } : null;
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
