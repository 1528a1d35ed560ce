// Command authority in the page: the first page takes control, a second page sees who holds it
// and takes over only after confirming; the first is told it lost control; when the pilot's
// page closes, every other page sees the failsafe act; a page whose main thread is blocked past
// the timeout keeps control (its heartbeat runs in a Web Worker).
import { afterAll, beforeAll, describe, expect, onTestFinished, test } from 'vitest';
import type { Page } from 'playwright-core';
import { api, HAVE_CHROMIUM, pageUrl, startBackend, startBoth, waitFor, type Backend, type BrowserSession } from './harness';

const holder = (p: Page) => p.getByTestId('authority-holder');

describe.skipIf(!HAVE_CHROMIUM)('command authority in the dashboard', () => {
  let backend: Backend;
  let browser: BrowserSession;

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({ UVMS_LEASE_TIMEOUT_S: '1.5', UVMS_FAILSAFE_ACTION: 'hold' }, 1280, 800));
  });
  afterAll(async () => {
    await browser?.close();
    await backend?.stop();
  });

  test('one pilot; a second page takes over only after confirming; the failsafe when it closes', async () => {
    // a backend of its own with a 6 s lease: with the file's 1.5 s one, page 1's lease ran out
    // on a loaded clean clone between "page 2 sees the holder" and page 2's click (nobody held
    // control, so no confirmation was asked, and the next test found page 2 holding it)
    const backend = await startBackend({ UVMS_LEASE_TIMEOUT_S: '6', UVMS_FAILSAFE_ACTION: 'hold' });
    onTestFinished(() => backend.stop());
    const p1 = browser.page;
    await p1.goto(pageUrl(backend));
    await waitFor('page 1 holds control', async () => (await holder(p1).getAttribute('data-mine')) === 'true');
    expect(new URL(p1.url()).searchParams.get('token')).toBeNull(); // not left in the address bar
    const p2 = await browser.context.newPage();
    await p2.goto(pageUrl(backend));
    await waitFor('page 2 sees the holder', async () => /dashboard-\w+ \(pilot\) holds control/.test((await holder(p2).textContent()) ?? ''));
    await p2.getByTestId('btn-take-control').click();
    await p2.getByTestId('confirm-cancel').click(); // cancelled: nothing changes
    expect(await holder(p2).getAttribute('data-mine')).toBe('false');
    await p2.getByTestId('btn-take-control').click();
    await p2.getByTestId('confirm-ok').click();
    await waitFor('page 2 holds control', async () => (await holder(p2).getAttribute('data-mine')) === 'true');
    await waitFor('page 1 told', async () =>
      (await p1.evaluate(() => (window as unknown as { __uvms: { alerts(): { key: string }[] } }).__uvms.alerts())).some((a) => a.key === 'authority'),
    ); // prettier-ignore
    // the pilot's page closes mid-descent: the failsafe acts, everyone sees it
    await p2.evaluate(() => (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest('PUT', '/api/setpoints', { depth: 5 })); // prettier-ignore
    await p2.close();
    await waitFor('failsafe engaged', async () => (await p1.getByTestId('authority-failsafe').getAttribute('data-state')) === 'engaged', 30_000);
    await waitFor('nobody holds control', async () => (await holder(p1).textContent()) === 'Nobody holds control', 10_000);
    const sp = (await api(backend, 'GET', '/api/setpoints')) as { depth: number };
    expect(sp.depth).toBeLessThan(5); // held where it was, not the last command
  });

  test('a page busy past the failsafe timeout keeps control: the heartbeat beats from a worker', async () => {
    const p1 = browser.page;
    await p1.goto(pageUrl(backend)); // the file's backend, its lease 1.5 s: nobody holds it
    await waitFor('page 1 holds control', async () => {
      if ((await holder(p1).getAttribute('data-mine')) === 'true') return true; // taken at load
      const take = p1.getByTestId('btn-take-control');
      if (await take.isVisible()) await take.click({ timeout: 5_000 }).catch(() => undefined);
      return false;
    });
    const name = ((await api(backend, 'GET', '/api/lease')) as { holder: { name: string } }).holder.name;
    // 4 s of a blocked main thread (the 3D view in software WebGL on a loaded machine did this),
    // against a 1.5 s timeout
    await p1.evaluate(() => {
      const end = performance.now() + 4000;
      while (performance.now() < end) {
        /* busy */
      }
    });
    const lease = (await api(backend, 'GET', '/api/lease')) as { holder: { name: string } | null; failsafe: { state?: string } };
    expect(lease.holder?.name).toBe(name);
    expect(lease.failsafe.state).not.toBe('engaged');
    expect(await holder(p1).getAttribute('data-mine')).toBe('true');
  });
});
