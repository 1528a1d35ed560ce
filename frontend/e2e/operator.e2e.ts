// What the pilot sees (issue 23.8, 23.9): `hidden` hides (Take control and Release never both
// show; "gamepad: ready" only with a gamepad); a viewer's page is read-only and says so; a value
// out of range is refused before any confirmation, and the numbers the page asks about are rounded.
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { api, HAVE_CHROMIUM, launch, pageUrl, startBackend, TOKENS, waitFor, type Backend, type BrowserSession } from './harness';

const holds = async (p: Page) => (await p.getByTestId('authority-holder').getAttribute('data-mine')) === 'true';
const visible = (p: Page, id: string) => p.getByTestId(id).isVisible();

describe.skipIf(!HAVE_CHROMIUM)('the pilot page shows what applies', () => {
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
});
