// What the pilot sees (issue 23.8, 23.9, 23.5), one backend for all: `hidden` hides (Take control
// and Release never both show; "gamepad: ready" only with a gamepad); a value out of range is
// refused before any confirmation, and the numbers the page asks about are rounded; a viewer's
// page is read-only and says so; compare mode, turned on after a disturbance was injected, goes
// on from the running state with that disturbance (no restart at sim time 0) and the page shows
// each controller's running RMS and peak error since the disturbance and since compare began,
// the best named, the numbers GET /api/state has.
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { api, HAVE_CHROMIUM, pageUrl, startBoth, TOKENS, waitFor, type Backend, type BrowserSession } from './harness';

type Score = { depth_rms_m: number | null };
type Win = { t0_s: number; disturbance: string | null; plants: Record<string, Score>; best: { depth: string | null; heading: string | null } };
type St = { sim_time: number; plants: string[]; disturbances: { id: string; active: boolean }[]; comparison: { since_compare: Win; since_disturbance: Win | null } | null };

const holds = async (p: Page) => (await p.getByTestId('authority-holder').getAttribute('data-mine')) === 'true';
const simTime = (p: Page) => p.evaluate(() => (window as unknown as { __uvms: { simTime: number } }).__uvms.simTime);
const visible = (p: Page, id: string) => p.getByTestId(id).isVisible();

describe.skipIf(!HAVE_CHROMIUM)('the pilot page shows what applies', () => {
  let backend: Backend;
  let browser: BrowserSession;

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({}, 1280, 800));
    await browser.page.goto(pageUrl(backend));
  });
  afterAll(async () => {
    await browser?.close();
    await backend?.stop();
  });

  test('Take control and Release never show together; no gamepad, no "gamepad: ready"', async () => {
    const page = browser.page;
    await waitFor('the page holds control', () => holds(page), 60_000);
    expect(await visible(page, 'btn-release-control')).toBe(true);
    expect(await visible(page, 'btn-take-control')).toBe(false);
    expect(await visible(page, 'pad-state')).toBe(false); // headless chromium has no gamepad
    await page.getByTestId('btn-release-control').click();
    await waitFor('released', async () => !(await holds(page)), 10_000);
    expect(await visible(page, 'btn-take-control')).toBe(true);
    expect(await visible(page, 'btn-release-control')).toBe(false);
    await page.getByTestId('btn-take-control').click();
    await waitFor('holds control again', () => holds(page), 10_000);
    expect(await visible(page, 'btn-take-control')).toBe(false);
  });

  test('out of range is refused before any confirmation; the dialog shows rounded numbers', async () => {
    const page = browser.page;
    await waitFor('ranges known', async () => (await page.getByTestId('sp-depth').getAttribute('max')) !== null, 30_000);
    await page.getByTestId('sp-depth').fill('-50');
    await page.getByTestId('sp-depth-apply').click();
    await waitFor('the range message', async () => /outside 0 … 300 m/.test((await page.locator('[data-error-for=setpoints]').textContent()) ?? ''), 10_000);
    expect(await page.getByTestId('confirm-dialog').count()).toBe(0); // never asked
    expect(await page.getByTestId('sp-depth').getAttribute('aria-invalid')).toBe('true');
    await page.getByTestId('sp-depth').press('Escape'); // drop what was typed
    // the server's depth setpoint is not a round number: the dialog rounds it
    await page.evaluate(() =>
      (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest('PUT', '/api/setpoints', { depth: 1.2345678912 }),
    ); // prettier-ignore
    await waitFor('the page has the new setpoint', async () => (await page.getByTestId('sp-depth').inputValue()) === '1.235', 30_000);
    await page.getByTestId('sp-depth').fill('40');
    await page.getByTestId('sp-depth-apply').click();
    await page.getByTestId('confirm-dialog').waitFor();
    const text = (await page.getByTestId('confirm-dialog').textContent()) ?? '';
    expect(text).toMatch(/Change depth from 1\.235 to 40 m\?/);
    expect(text).not.toMatch(/1\.2345/);
    await page.getByTestId('confirm-cancel').click();
  });

  test("a viewer's page is read-only and says so: no Take control, no Set", async () => {
    const viewer = await browser.context.newPage();
    await viewer.goto(`${backend.url}/?token=${TOKENS.viewer}`);
    await waitFor('read-only note', () => visible(viewer, 'read-only'), 30_000);
    expect(await viewer.getByTestId('read-only').textContent()).toMatch(/^Read-only: this page’s token is a viewer’s/);
    await waitFor('the setpoints panel drawn', async () => (await viewer.getByTestId('sp-depth').count()) === 1, 30_000);
    expect(await visible(viewer, 'btn-take-control')).toBe(false);
    for (const id of ['sp-depth-apply', 'sp-depth-plus', 'btn-run', 'btn-reset', 'dist-add', 'arm-send', 'gains-apply']) expect(await visible(viewer, id), id).toBe(false);
    expect(await viewer.getByTestId('sp-depth').isDisabled()).toBe(true);
    expect(await viewer.getByTestId('compare-toggle').isDisabled()).toBe(true);
    expect(await viewer.getByTestId('keyboard-toggle').isDisabled()).toBe(true);
    // the mode buttons come with the capabilities, after the lock: locked too
    await waitFor('mode buttons drawn', async () => (await viewer.getByTestId('mode-depth-pid').count()) === 1, 30_000);
    expect(await visible(viewer, 'mode-depth-pid')).toBe(false);
    // it still shows the session, and the pilot keeps control
    await waitFor('sim time shown', async () => /\d/.test((await viewer.getByTestId('sim-time').textContent()) ?? ''), 30_000);
    expect(((await api(backend, 'GET', '/api/lease')) as { holder: { role: string } | null }).holder?.role).toBe('pilot');
    await viewer.close();
  });

  test('a kick, then compare: sim time goes on, the kick acts on all three, the score names the best', async () => {
    const page = browser.page;
    await waitFor('the page holds control', () => holds(page), 60_000);
    // from the scenario's start: its own water jets begin at 20 and 25 s, the kick before them
    await page.evaluate(() => (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest('POST', '/api/reset')); // prettier-ignore
    await waitFor('3 s of sim time', async () => {
      const t = ((await api(backend, 'GET', '/api/state')) as St).sim_time;
      return t > 3 && t < 15 && (await simTime(page)) > 3;
    }, 60_000); // prettier-ignore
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
    // the window the page shows is the server's (the scenario's jets open a new one when they begin)
    await waitFor('the page names the server\'s last disturbance', async () => {
      const id = ((await api(backend, 'GET', '/api/state')) as St).comparison?.since_disturbance?.disturbance;
      const head = (await page.getByTestId('score-dist-head').textContent()) ?? '';
      return id && new RegExp(`^since disturbance ${id} \\(sim [\\d.]+ s, [\\d.]+ s\\): best depth (PID|ASMC|NDO-ASMC) · best heading (PID|ASMC|NDO-ASMC)$`).test(head);
    }, 30_000); // prettier-ignore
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
