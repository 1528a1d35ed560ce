// End-to-end: recorded sessions in the built dashboard against a real `uvms serve` (recordings
// in a temporary folder): the recording switch (off, on: a new session), a marker with a note
// (key M), the Recordings view listing the session being recorded, a CSV downloaded from the
// page holding the marker's note (and the events CSV), a range that is not a number refused,
// rename and notes, and the delete refused to a pilot's page (it says why). The replay of a
// session (and an admin's page deleting the session it replays) is replay.e2e.ts: the two
// files run side by side, each with its own backend. Generous limits, polls only: CI is a
// loaded 2-core machine.
import { readFileSync } from 'node:fs';
import { describe, expect, test } from 'vitest';
import { api, diagnose, HAVE_CHROMIUM, laps, waitFor } from './harness';
import { hook, recordedPage } from './recorded';

describe.skipIf(!HAVE_CHROMIUM)('recorded sessions in the page against a real backend', () => {
  const f = recordedPage('recordings', async () => ({})); // no 3D view: nothing here replays

  test('record, mark, download the CSVs, rename, delete refused to a pilot', async () => {
    const { backend, page, pageErrors } = f;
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
      const note = `e2e marker ${Date.now()}`;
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
      // the Recordings view lists the session being recorded
      await page.getByTestId('open-recordings').click();
      const row = page.locator(`tr[data-session="${sid}"]`);
      await row.waitFor({ timeout: 60_000 });
      expect(await row.getAttribute('data-status')).toBe('recording');
      expect(await page.getByTestId('recordings-bytes').textContent()).toMatch(/on disk/);
      lap('recordings view');
      // the CSV downloaded from the page (with the page's token) holds the marker's note
      await row.locator('.camp-open').click();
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
      expect(pageErrors).toEqual([]);
    } catch (e) {
      console.error(await diagnose(backend, page));
      throw e;
    }
  }, 900_000);
});
