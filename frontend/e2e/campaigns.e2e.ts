// End-to-end: the Campaigns view of the built dashboard against a real `uvms serve` (campaigns in
// a temporary folder): open it, start a one-seed paper-claims campaign, see it listed as running
// and then finished, with its claims and metrics tables and its figures; the live dashboard keeps
// advancing underneath. Generous limits: CI is a loaded 2-core machine.
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { artifact, HAVE_CHROMIUM, pageUrl, startBoth, waitFor, type Backend, type BrowserSession } from './harness';

declare const window: { __uvms: { simTime: number; connected: boolean } };
const simTime = (page: Page) => page.evaluate(() => window.__uvms.simTime);

describe.skipIf(!HAVE_CHROMIUM)('campaigns view against a real backend', () => {
  let backend: Backend;
  let browser: BrowserSession;
  let page: Page;
  const dir = mkdtempSync(join(tmpdir(), 'uvms-e2e-campaigns-'));
  const pageErrors: string[] = [];

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({ UVMS_CAMPAIGNS_DIR: dir, UVMS_CAMPAIGN_WORKERS: '1' }, 1400, 900));
    page = browser.page;
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(pageUrl(backend));
  });

  afterAll(async () => {
    if (page) await page.screenshot({ path: artifact('campaigns-final.png') }).catch(() => undefined);
    await browser?.close();
    await backend?.stop();
    rmSync(dir, { recursive: true, force: true });
  });

  test('start a tiny campaign from the page and see it finish with its summary', async () => {
    await waitFor('connected', () => page.evaluate(() => window.__uvms.connected));
    await page.getByTestId('open-campaigns').click();
    await page.locator('#campaigns-view:not([hidden])').waitFor();
    await expect.poll(() => page.locator('#camp-name option').allTextContents(), { timeout: 60_000 }).toContain('paper-claims');
    await expect.poll(() => page.locator('#campaigns-dir').textContent(), { timeout: 30_000 }).toBe(dir);

    await page.locator('#camp-name').selectOption('paper-claims');
    await page.getByTestId('campaign-seeds').fill('1');
    await page.getByTestId('campaign-id').fill('e2e');
    await page.getByTestId('campaign-start').click();
    const row = page.locator('tr[data-campaign="e2e"]');
    await row.waitFor({ timeout: 60_000 });
    expect(await row.getAttribute('data-status')).toBe('running');
    await expect.poll(() => page.getByTestId('campaign-detail').getAttribute('data-id'), { timeout: 30_000 }).toBe('e2e');
    await page.screenshot({ path: artifact('campaigns-running.png') });

    // the live session advances while the campaign runs
    const t0 = await simTime(page);
    await waitFor('sim time advancing during the campaign', async () => (await simTime(page)) > t0 + 1, 120_000);
    expect(await row.getAttribute('data-status')).toBe('running');

    await waitFor('the campaign to finish', async () => (await row.getAttribute('data-status')) === 'finished', 600_000, 1000);
    expect(await row.locator('.camp-progress').textContent()).toBe('2/2 runs');
    const summary = page.getByTestId('campaign-summary');
    await summary.waitFor({ timeout: 30_000 });
    const head = await summary.locator('th').allTextContents();
    expect(head.slice(2)).toEqual(['asmc: mean [95 % CI] · median', 'ndo-asmc: mean [95 % CI] · median']);
    const metrics = await summary.locator('tbody tr td:nth-child(2)').allTextContents();
    expect(metrics).toContain('max_abs_depth_error_window_m');
    // the description is the run's own: 1 seed, not the file's default of 200 (issue 23.6)
    const described = (await page.getByTestId('campaign-description').textContent()) ?? '';
    expect(described).toContain('1 seed (0-0) × 1 scenario × 2 controllers = 2 runs');
    expect(described).not.toMatch(/200 seeds/);
    // paired comparisons: pairs, the median difference, win counts with their Wilson interval
    const cmp = page.getByTestId('campaign-comparisons').locator('tr[data-metric="max_abs_depth_error_window_m"]');
    const cells = await cmp.locator('td').allTextContents();
    expect(cells.slice(2, 4)).toEqual(['asmc vs ndo-asmc', '1']);
    expect(cells[5]).toMatch(/^[01] of 1 \(95 % Wilson 0(\.\d+)?–(0\.\d+|1)\)$/);
    const claims = await page.getByTestId('campaign-claims').locator('tbody tr td:nth-child(2)').allTextContents();
    expect(claims).toContain('ndo_window_error_at_most_third_of_asmc');
    const fig = page.locator('[data-testid="campaign-figures"] img[alt="paper-claims.png"]');
    await fig.scrollIntoViewIfNeeded();
    await waitFor('a figure drawn', () => fig.evaluate((img: HTMLImageElement) => img.complete && img.naturalWidth > 0), 30_000);
    await page.screenshot({ path: artifact('campaigns-finished.png') });

    // closing the view leaves the live dashboard as it was
    await page.getByTestId('close-campaigns').click();
    await page.locator('#campaigns-view[hidden]').waitFor({ state: 'attached' });
    await page.getByTestId('hud-depth').waitFor();
    expect(pageErrors).toEqual([]);
  }, 900_000);
});
