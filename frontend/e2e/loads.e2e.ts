// Issue 23.1's must-show: the pilot page, loaded again and again on a loaded machine (a CPU hog
// beside the browser), takes control and keeps it: on every load the lease it took is still
// its own 5 s later (page and server agree at every look), no "Control lost". The default run
// loads it UVMS_E2E_LOADS = 5 times (the suite's time budget); UVMS_E2E_LOADS=50 is the full
// check.
import { spawn, type ChildProcess } from 'node:child_process';
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { api, HAVE_CHROMIUM, pageUrl, startBoth, waitFor, type Backend, type BrowserSession } from './harness';

const LOADS = Math.max(1, Number(process.env.UVMS_E2E_LOADS ?? 5));
const HOLD_MS = 5_000;

type Lease = { holder: { name: string } | null };
type Alerts = { key: string; message: string }[];
const mine = async (p: Page) => (await p.getByTestId('authority-holder').getAttribute('data-mine')) === 'true';
const alerts = (p: Page) => p.evaluate(() => (window as unknown as { __uvms: { alerts(): Alerts } }).__uvms.alerts());

describe.skipIf(!HAVE_CHROMIUM)(`${LOADS} page loads in a row with a CPU hog beside the browser`, () => {
  let backend: Backend;
  let browser: BrowserSession;
  let hog: ChildProcess | undefined;

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({ UVMS_FAILSAFE_ACTION: 'hold' }, 1280, 800));
    hog = spawn(process.execPath, ['-e', 'for (;;) {}'], { stdio: 'ignore' }); // one core busy
  });
  afterAll(async () => {
    if (hog?.pid) process.kill(hog.pid, 'SIGKILL');
    await browser?.close();
    await backend?.stop();
  });

  test('every load takes control and still holds it 5 s later', { timeout: 60_000 + LOADS * 45_000 }, async () => {
    const lost: string[] = [];
    let page: Page | undefined;
    for (let i = 1; i <= LOADS; i++) {
      await page?.close(); // the last page's lease lapses on the server's timeout (or is taken over)
      page = await browser.context.newPage();
      await page.goto(pageUrl(backend));
      // a fresh page takes control when nobody holds it; with the last page's lease not yet
      // lapsed, the pilot takes over (Take control, the confirmation, a forced take)
      const p = page;
      await waitFor(`load ${i}: holds control`, async () => {
        if (await mine(p)) return true;
        const dialog = p.getByTestId('confirm-ok');
        if (await dialog.isVisible()) await dialog.click({ timeout: 2_000 }).catch(() => undefined);
        else if (await p.getByTestId('btn-take-control').isVisible()) await p.getByTestId('btn-take-control').click({ timeout: 2_000 }).catch(() => undefined);
        return false;
      }, 60_000, 200); // prettier-ignore
      const name = ((await api(backend, 'GET', '/api/lease')) as Lease).holder?.name;
      const until = Date.now() + HOLD_MS;
      while (Date.now() < until) {
        const held = await mine(p);
        const holder = ((await api(backend, 'GET', '/api/lease')) as Lease).holder?.name;
        if (!held || holder !== name) {
          lost.push(`load ${i}: page holds ${held}, server holder ${holder ?? 'nobody'} (took as ${name})`);
          break;
        }
        await new Promise((r) => setTimeout(r, 250));
      }
      const a = (await alerts(p)).filter((x) => x.key === 'authority');
      if (a.length) lost.push(`load ${i}: ${a.map((x) => x.message).join('; ')}`);
    }
    console.log(`[e2e] ${LOADS} loads, ${lost.length} lost the lease${lost.length ? ': ' + lost.join(' | ') : ''}`);
    expect(lost).toEqual([]);
  });
});
