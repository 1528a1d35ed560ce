// Compare mode tells (issue 23.5): turned on after a disturbance was injected, the three plants go
// on from the running state with that disturbance (no restart at sim time 0), and the page shows
// each controller's running RMS and peak error since the disturbance and since compare began,
// the best named, the numbers GET /api/state has.
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { api, HAVE_CHROMIUM, launch, pageUrl, startBackend, waitFor, type Backend, type BrowserSession } from './harness';

type Score = { depth_rms_m: number | null };
type Win = { t0_s: number; disturbance: string | null; plants: Record<string, Score>; best: { depth: string | null; heading: string | null } };
type St = { sim_time: number; plants: string[]; disturbances: { id: string; active: boolean }[]; comparison: { since_compare: Win; since_disturbance: Win | null } | null };

const holds = async (p: Page) => (await p.getByTestId('authority-holder').getAttribute('data-mine')) === 'true';
const simTime = (p: Page) => p.evaluate(() => (window as unknown as { __uvms: { simTime: number } }).__uvms.simTime);

describe.skipIf(!HAVE_CHROMIUM)('compare mode scores the controllers from the running state', () => {
  let backend: Backend;
  let browser: BrowserSession;

  beforeAll(async () => {
    backend = await startBackend();
    browser = await launch(1280, 800);
    await browser.page.goto(pageUrl(backend));
  });
  afterAll(async () => {
    await browser?.close();
    await backend?.stop();
  });

  test('a kick, then compare: sim time goes on, the kick acts on all three, the score names the best', async () => {
    const page = browser.page;
    await waitFor('the page holds control', () => holds(page), 60_000);
    await waitFor('3 s of sim time', async () => (await simTime(page)) > 3, 60_000);
    await page.evaluate(() =>
      (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest('POST', '/api/disturbances', {
        kind: 'step', id: 'kick', axis: 'Z', magnitude: 60, t_off: 30,
      }),
    ); // prettier-ignore
    const before = ((await api(backend, 'GET', '/api/state')) as St).sim_time;
    expect(before).toBeGreaterThan(3);
    await page.getByTestId('compare-toggle').click();
    await page.getByTestId('confirm-dialog').waitFor();
    expect(await page.getByTestId('confirm-dialog').textContent()).not.toMatch(/sim time 0/);
    await page.getByTestId('confirm-ok').click();
    const st = await waitFor('three plants', async () => {
      const s = (await api(backend, 'GET', '/api/state')) as St;
      return s.plants.length === 3 && s.comparison ? s : null;
    }, 60_000); // prettier-ignore
    expect(st.comparison!.since_compare.t0_s).toBeGreaterThanOrEqual(before); // no restart at 0
    expect(st.sim_time).toBeGreaterThanOrEqual(before);
    expect(st.disturbances.find((d) => d.id === 'kick')?.active).toBe(true);
    expect(st.comparison!.since_disturbance?.disturbance).toBe('kick');
    // the page's score: both windows, a row per controller with numbers, the best marked
    const score = page.getByTestId('compare-score');
    await waitFor('the score in the page', async () => (await score.isVisible()) && (await page.locator('#score-since-dist tr[data-plant]').count()) === 3, 30_000);
    await waitFor('some seconds of score', async () => {
      const s = (await api(backend, 'GET', '/api/state')) as St;
      return (s.comparison?.since_compare.plants['pid'].depth_rms_m ?? 0) > 0 && s.sim_time > before + 3;
    }, 60_000); // prettier-ignore
    await waitFor('the page shows numbers in every cell', async () => {
      const cells = await page.locator('#score-since-dist td').allTextContents();
      return cells.length === 12 && cells.every((c) => /^\d+\.\d+( ★)?$/.test(c));
    }, 30_000); // prettier-ignore
    expect(await page.getByTestId('score-dist-head').textContent()).toMatch(/^since disturbance kick \(sim [\d.]+ s, [\d.]+ s\): best depth (PID|ASMC|NDO-ASMC) · best heading (PID|ASMC|NDO-ASMC)$/);
    expect(await page.getByTestId('score-compare-head').textContent()).toMatch(/^since compare began/);
    // the best the page marks is the server's
    await waitFor('the page marks the server\'s best depth', async () => {
      const s = (await api(backend, 'GET', '/api/state')) as St;
      const best = s.comparison?.since_disturbance?.best.depth;
      const marked = await page.locator('#score-since-dist tr[data-plant]:has(td:nth-child(2).best)').getAttribute('data-plant');
      return best && marked === best;
    }, 30_000); // prettier-ignore
    expect(await page.locator('#hud-depth-plants').textContent()).not.toMatch(/worst/);
  });
});
