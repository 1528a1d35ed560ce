// End-to-end: the built dashboard (frontend/dist) served by a real `uvms serve`, driven in
// headless Debian chromium. Values are read from the page's read-only `window.__uvms` hook
// and its DOM. Everything polls with generous timeouts (CI is a loaded 2-core machine).
import { copyFileSync, mkdirSync, statSync } from 'node:fs';
import { join } from 'node:path';
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import capsFixture from '../tests/capabilities.fixture.json';
import { api, artifact, FRONTEND, HAVE_CHROMIUM, CHROMIUM, launch, pageUrl, startBackend, waitFor, type Backend, type BrowserSession } from './harness';

if (!HAVE_CHROMIUM)
  console.warn(`\n[e2e] SKIPPED: ${CHROMIUM} not found. Install Debian's chromium (apt-get install -y chromium).\n`);

type Hook = {
  connected: boolean;
  simTime: number;
  plants: { label: string; modes: { depth: string; heading: string } }[];
  latest(p?: number): Record<string, number> | null;
  disturbances: { id: string; kind: string; active: boolean; remaining_s: number | null }[];
  plots(): { id: string; series: { label: string; color: string; last: number; points: number }[] }[];
  alerts(): { key: string; severity: string; message: string }[];
};
declare const window: { __uvms: Hook };

const PAPER_K = '5*sin(0.1*t) + 6*cos(0.3*t)';

async function hook<T>(page: Page, fn: (h: Hook) => T): Promise<T> {
  return page.evaluate(`(${fn.toString()})(window.__uvms)`) as Promise<T>;
}
async function latest(page: Page, ch: string, plant = 0): Promise<number> {
  return page.evaluate(([c, p]) => window.__uvms.latest(p as number)?.[c as string] ?? NaN, [ch, plant] as const);
}
async function series(page: Page, plot: string) {
  return page.evaluate((id) => window.__uvms.plots().find((p) => p.id === id)?.series ?? [], plot);
}
async function shot(page: Page, name: string) {
  await page.screenshot({ path: artifact(name) });
}
async function confirmDialog(page: Page) {
  await page.getByTestId('confirm-ok').click();
  await page.getByTestId('confirm-dialog').waitFor({ state: 'detached' });
}

describe.skipIf(!HAVE_CHROMIUM)('dashboard against a real backend', () => {
  let backend: Backend;
  let browser: BrowserSession;
  let page: Page;
  const pageErrors: string[] = [];

  beforeAll(async () => {
    backend = await startBackend();
    browser = await launch(1280, 800);
    page = browser.page;
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(pageUrl(backend));
  });

  afterAll(async () => {
    if (page) await shot(page, '99-final.png').catch(() => undefined);
    await browser?.close();
    await backend?.stop();
  });

  test('the page loads, connects and plots', async () => {
    await waitFor('connected', () => hook(page, (h) => h.connected));
    await page.locator('#link-state[data-state="connected"]').waitFor();
    const t0 = await hook(page, (h) => h.simTime);
    await waitFor('sim time advancing', async () => (await hook(page, (h) => h.simTime)) > t0 + 0.5);
    await waitFor('HUD depth', async () => /^\d+\.\d{3}$/.test((await page.getByTestId('hud-depth').textContent()) ?? ''));
    await expect.poll(() => page.getByTestId('run-state').textContent(), { timeout: 30_000 }).toBe('running');
    await waitFor('plots with data', async () => {
      const plots = await hook(page, (h) => h.plots());
      const ids = plots.map((p) => p.id);
      return ['depth', 'heading', 'attitude', 'observer', 'observer-yaw', 'thrusters', 'joints', 'torques', 'sigma', 'gain'].every((i) => ids.includes(i)) &&
        plots.every((p) => p.series.length > 0 && p.series[0].points > 5);
    }); // prettier-ignore
    // the panels on screen are drawn; the others are drawn when scrolled into view
    const visible = (await hook(page, (h) => h.plots())).filter((p) => (p as { visible?: boolean }).visible);
    expect(visible.length).toBeGreaterThan(0);
    await waitFor('visible panels drawn', async () => (await hook(page, (h) => h.plots())).filter((p) => (p as { visible?: boolean }).visible).every((p) => (p.series[0] as { drawn?: number }).drawn! > 5));
    await page.locator('[data-plot="gain"]').scrollIntoViewIfNeeded();
    await waitFor('scrolled-in panel drawn', async () => ((await series(page, 'gain'))[0] as { drawn?: number }).drawn! > 5);
    await page.evaluate(() => scrollTo(0, 0));
    expect(await page.locator('#link-stats').textContent()).toMatch(/age \d+ ms · latency -?\d+ ms · \d+ Hz · lost \d+/);
    expect(await page.getByTestId('mode-depth').textContent()).toMatch(/PID|ASMC|NDO-ASMC/);
    expect(await page.getByTestId('hud-plant').textContent()).toMatch(/PID|ASMC|NDO-ASMC/);
    // the lists come from GET /api/capabilities: every mode, kind and preset the server offers
    const caps = (await api(backend, 'GET', '/api/capabilities')) as { controller_modes: string[]; disturbance_kinds: { kind: string }[]; arm_presets: string[] };
    expect(caps, 'the unit tests use the server\'s capabilities: `make api-types` rewrites tests/capabilities.fixture.json').toEqual(capsFixture);
    expect(await page.locator('#modes-depth .seg-btn').evaluateAll((b) => b.map((x) => (x as HTMLElement).dataset.mode))).toEqual(caps.controller_modes);
    expect(await page.locator('#dist-kind option').evaluateAll((o) => o.map((x) => (x as HTMLOptionElement).value))).toEqual(caps.disturbance_kinds.map((k) => k.kind));
    expect(await page.locator('[data-testid^="arm-preset-"]').allTextContents()).toEqual(caps.arm_presets);
    const refused = await page.locator('[data-preset]:disabled').evaluateAll((b) => b.map((x) => `${(x as HTMLElement).dataset.preset}: ${(x as HTMLElement).title}`));
    expect(refused, 'presets the server would refuse').toEqual([]);
    await shot(page, '01-connected.png');
  });

  test('changing the depth setpoint moves the plotted depth toward it', async () => {
    await api(backend, 'PUT', '/api/time-scale', { scale: 4 });
    const start = await latest(page, 'depth_m');
    const target = start < 2 ? 2.5 : 1.0;
    await page.getByTestId('sp-depth').fill(String(target));
    await page.getByTestId('sp-depth').press('Enter');
    await waitFor('setpoint in telemetry', async () => Math.abs((await latest(page, 'depth_setpoint_m')) - target) < 1e-6, 30_000);
    await waitFor(
      'depth near the new setpoint',
      async () => {
        const s = await series(page, 'depth');
        const d = s.find((x) => x.label.startsWith('depth'));
        return d && Math.abs(d.last - target) < 0.15;
      },
      150_000,
      500,
    );
    const hud = Number(await page.getByTestId('hud-depth').textContent());
    expect(Math.abs(hud - target)).toBeLessThan(0.3);
    expect(await page.locator('#hud-depth-sp').textContent()).toContain(target.toFixed(3));
    await shot(page, '02-depth-setpoint.png');
  });

  test('switching controllers shows in the status and in the plots', async () => {
    await page.getByTestId('mode-depth-pid').click();
    await expect.poll(() => page.getByTestId('mode-depth').textContent(), { timeout: 30_000 }).toBe('PID');
    await waitFor('PID series', async () => (await series(page, 'depth'))[0]?.label === 'depth (PID)');
    expect((await series(page, 'depth'))[0].color).toBe('#3ddc84');
    await page.getByTestId('mode-depth-ndo-asmc').click();
    await expect.poll(() => page.getByTestId('mode-depth').textContent(), { timeout: 30_000 }).toBe('NDO-ASMC');
    await waitFor('NDO-ASMC series', async () => (await series(page, 'depth'))[0]?.label === 'depth (NDO-ASMC)');
    expect((await series(page, 'depth'))[0].color).toBe('#4da3ff');
    expect(await page.locator('#modes-depth .seg-btn.active').getAttribute('data-mode')).toBe('ndo-asmc');
    expect(await hook(page, (h) => h.plants[0].modes.depth)).toBe('ndo-asmc');
    await page.getByTestId('mode-heading-ndo-asmc').click();
    await expect.poll(() => page.getByTestId('mode-heading').textContent(), { timeout: 30_000 }).toBe('NDO-ASMC');
    await shot(page, '03-ndo-asmc.png');
  });

  test("injecting the paper's disturbance lists it and moves the observer trace", async () => {
    await api(backend, 'DELETE', '/api/disturbances');
    const before = await latest(page, 'k_true_depth_N');
    await page.getByTestId('preset-paper-z').click();
    await waitFor('listed', async () => {
      const d = await hook(page, (h) => h.disturbances);
      return d.some((x) => x.kind === 'time_function' && x.active);
    }, 30_000);
    await page.locator('#dist-list li.active', { hasText: 'time_function' }).waitFor();
    expect(await page.locator('#dist-list li.active .dist-rem').first().textContent()).toMatch(/\d+ s left/);
    // the true heave disturbance and the observer's estimate follow k(t) (a few N)
    await waitFor('observer follows', async () => {
      const s = await series(page, 'observer');
      const kh = s.find((x) => x.label.startsWith('k̂ heave'));
      const kt = s.find((x) => x.label.startsWith('k heave'));
      return kh && kt && Math.abs(kt.last - before) > 2 && Math.abs(kh.last) > 2 && Math.abs(kh.last - kt.last) < 0.5 * Math.abs(kt.last);
    }, 60_000, 300); // prettier-ignore
    await shot(page, '04-disturbance.png');
  });

  test('compare mode shows three series in every plot, one colour each', async () => {
    await page.getByTestId('compare-toggle').click();
    await page.getByTestId('confirm-dialog').waitFor();
    await confirmDialog(page);
    await waitFor('three plants', async () => (await hook(page, (h) => h.plants.length)) === 3, 60_000);
    await expect.poll(() => page.getByTestId('compare-state').textContent(), { timeout: 30_000 }).toBe('compare ×3');
    await waitFor('three depth series with data', async () => {
      const s = (await series(page, 'depth')).filter((x) => x.label.startsWith('depth '));
      return s.length === 3 && s.every((x) => x.points > 5 && Number.isFinite(x.last));
    }); // prettier-ignore
    const s = (await series(page, 'depth')).filter((x) => x.label.startsWith('depth '));
    expect(s.map((x) => x.label)).toEqual(['depth PID', 'depth ASMC', 'depth NDO-ASMC']);
    expect(s.map((x) => x.color)).toEqual(['#3ddc84', '#ff9f1c', '#4da3ff']);
    for (const id of ['heading', 'attitude', 'observer', 'observer-yaw', 'sigma', 'gain', 'joints', 'torques', 'thrusters']) {
      const colors = new Set((await series(page, id)).map((x) => x.color));
      for (const c of ['#3ddc84', '#ff9f1c', '#4da3ff']) expect(colors.has(c), `${id} has ${c}`).toBe(true);
    }
    expect(await page.locator('#hud-depth-plants').textContent()).toMatch(/PID .*ASMC .*NDO-ASMC/);
    // the big readouts say which plant they show, and the operator picks it
    await expect.poll(() => page.getByTestId('hud-plant').textContent(), { timeout: 30_000 }).toBe('PID (plant 1 of 3)');
    await page.getByTestId('hud-plant-ndo-asmc').click();
    await expect.poll(() => page.getByTestId('hud-plant').textContent(), { timeout: 30_000 }).toBe('NDO-ASMC (plant 3 of 3)');
    await waitFor('HUD shows plant 3', async () => {
      const shown = Number(await page.getByTestId('hud-depth').getAttribute('data-value'));
      return Math.abs(shown - (await latest(page, 'depth_m', 2))) < 0.05;
    }, 30_000); // prettier-ignore
    // controllers are fixed in compare mode (PUT /api/controllers is a 409 then)
    expect(await page.getByTestId('mode-depth-pid').isDisabled()).toBe(true);
    // a disturbance in compare mode, for the screenshot
    await page.getByTestId('preset-paper-z').click();
    await waitFor('disturbance active', async () => (await hook(page, (h) => h.disturbances)).some((d) => d.active && d.kind === 'time_function'), 30_000);
    await waitFor('some compare history', async () => (await hook(page, (h) => h.simTime)) > 14, 120_000, 500);
    await shot(page, '05-compare.png');
    if (process.env.UVMS_UPDATE_DOC_SCREENSHOT) {
      const out = join(FRONTEND, 'docs', 'dashboard.png');
      mkdirSync(join(FRONTEND, 'docs'), { recursive: true });
      await page.setViewportSize({ width: 1600, height: 1000 });
      await page.waitForTimeout(1500);
      await page.screenshot({ path: artifact('dashboard-doc.png') });
      copyFileSync(artifact('dashboard-doc.png'), out);
      console.log(`wrote ${out} (${statSync(out).size} bytes)`);
      await page.setViewportSize({ width: 1280, height: 800 });
    }
    await page.getByTestId('compare-toggle').click();
    await confirmDialog(page);
    await waitFor('one plant again', async () => (await hook(page, (h) => h.plants.length)) === 1, 60_000);
  });

  test('a rejected setpoint shows the server message next to the field', async () => {
    const input = page.getByTestId('sp-depth');
    expect(await input.getAttribute('max')).toBe('300');
    await input.fill('1000'); // bypasses the input's min/max
    await input.press('Enter');
    const err = page.locator('[data-error-for="setpoints"]');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toMatch(/less than or equal to 300/);
    expect(await err.isVisible()).toBe(true);
    await shot(page, '06-rejected-setpoint.png');
    // a valid command clears it
    await input.fill('1');
    await input.press('Enter');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toBe('');
  });

  test('a custom disturbance with a bad expression shows the server message', async () => {
    await page.locator('#dist-custom summary').click();
    await page.getByTestId('dist-kind').selectOption('time_function');
    await page.getByTestId('dist-f-expression').fill('__import__("os").getcwd()');
    await page.getByTestId('dist-add').click();
    const err = page.locator('[data-error-for="dist-custom"]');
    await expect.poll(async () => ((await err.textContent()) ?? '').length, { timeout: 30_000 }).toBeGreaterThan(5);
    expect(await err.textContent()).toMatch(/express/i);
    await page.locator('[data-error-for="dist-custom"]').scrollIntoViewIfNeeded();
    await shot(page, '07-rejected-disturbance.png');
    // a good custom one lists, and removing it works
    await page.getByTestId('dist-f-expression').fill(PAPER_K);
    await page.getByTestId('dist-f-axis').selectOption('M');
    await page.getByTestId('dist-f-id').fill('paper-m-custom');
    await page.getByTestId('dist-add').click();
    await page.locator('[data-dist-id="paper-m-custom"]').waitFor();
    expect(await err.textContent()).toBe('');
    await page.getByTestId('dist-remove-paper-m-custom').click();
    await page.locator('[data-dist-id="paper-m-custom"]').waitFor({ state: 'detached' });
  });

  test("every kind's custom form, as the server's defaults fill it, is accepted", async () => {
    await api(backend, 'DELETE', '/api/disturbances');
    const kinds = await page.locator('#dist-kind option').evaluateAll((o) => o.map((x) => (x as HTMLOptionElement).value));
    expect(kinds.length).toBeGreaterThan(0);
    const err = page.locator('[data-error-for="dist-custom"]');
    for (const [i, kind] of kinds.entries()) {
      await page.getByTestId('dist-kind').selectOption(kind);
      await page.getByTestId('dist-f-id').fill(`form-${i}`);
      await page.getByTestId('dist-add').click();
      if (await page.getByTestId('confirm-dialog').isVisible()) await confirmDialog(page);
      await page.locator(`[data-dist-id="form-${i}"]`).waitFor({ timeout: 30_000 });
      expect(await err.textContent(), kind).toBe('');
    }
    await api(backend, 'DELETE', '/api/disturbances');
  });

  test('clear all and reset ask for confirmation in the page', async () => {
    await page.getByTestId('preset-waves').click();
    await waitFor('waves listed', async () => (await hook(page, (h) => h.disturbances)).some((d) => d.kind === 'wave'), 30_000);
    await page.getByTestId('dist-clear').click();
    await page.getByTestId('confirm-cancel').click();
    expect((await hook(page, (h) => h.disturbances)).some((d) => d.kind === 'wave')).toBe(true);
    await page.getByTestId('dist-clear').click();
    await confirmDialog(page);
    await waitFor('cleared', async () => (await hook(page, (h) => h.disturbances)).length === 0, 30_000);

    await waitFor('some sim time', async () => (await hook(page, (h) => h.simTime)) > 3, 60_000);
    await page.getByTestId('btn-reset').click();
    await page.getByTestId('confirm-dialog').waitFor();
    await shot(page, '08-confirm-reset.png');
    await confirmDialog(page);
    await waitFor('reset to t≈0', async () => (await hook(page, (h) => h.simTime)) < 2.5, 60_000, 100);
  });

  test('the arm moves to a preset; joint and torque limits come from the server', async () => {
    const torques = await series(page, 'torques');
    expect(torques.map((s) => s.label)).toEqual(['τ1', 'τ2', 'τ3', 'τ4']);
    expect(await page.getByTestId('arm-q3').getAttribute('max')).toBe('143.2');
    await page.getByTestId('arm-preset-reach').click();
    await waitFor('joint 2 toward -30°', async () => Math.abs((await latest(page, 'joint_2_deg')) + 30) < 5, 120_000, 500);
    expect(await latest(page, 'joint_target_2_deg')).toBeCloseTo(-30, 3);
  });

  test('binary telemetry works too', async () => {
    const p2 = await browser.context.newPage();
    try {
      await p2.goto(pageUrl(backend, 'encoding=binary'));
      await waitFor('binary connected', () => hook(p2, (h) => h.connected));
      await waitFor('binary values', async () => Number.isFinite(await latest(p2, 'depth_m')) && (await hook(p2, (h) => h.plants[0]?.label)) !== undefined);
      expect(await hook(p2, (h) => h.plants[0].modes.depth)).toMatch(/pid|asmc|ndo-asmc/);
    } finally {
      await p2.close();
    }
  });

  test('lays out on a large screen', async () => {
    await page.setViewportSize({ width: 2560, height: 1440 });
    try {
      await waitFor('three plot columns', async () => {
        const widths = await page.$$eval('.plot-panel', (els) => els.map((e) => Math.round(e.getBoundingClientRect().left)));
        return new Set(widths).size === 3;
      }, 30_000); // prettier-ignore
      await waitFor('plots resized', async () => {
        const w = await page.$eval('[data-plot="depth"] canvas', (c) => c.getBoundingClientRect().width);
        return w > 600;
      }, 30_000); // prettier-ignore
      await shot(page, '10-large-screen.png');
    } finally {
      await page.setViewportSize({ width: 1280, height: 800 });
    }
  });

  test('loses the backend, says so, and reconnects by itself', async () => {
    const port = backend.port;
    await backend.stop();
    await page.locator('#link-state[data-state="reconnecting"]').waitFor({ timeout: 60_000 });
    await expect.poll(() => page.locator('#link-state').textContent(), { timeout: 30_000 }).toMatch(/reconnecting \(attempt \d+/);
    await waitFor('lost-connection alert', async () => (await hook(page, (h) => h.alerts())).some((a) => a.key === 'link' && a.severity === 'critical'));
    await shot(page, '09-reconnecting.png');
    backend = await startBackend({}, port);
    await page.locator('#link-state[data-state="connected"]').waitFor({ timeout: 90_000 });
    await waitFor('alert cleared', async () => !(await hook(page, (h) => h.alerts())).some((a) => a.key === 'link'));
    expect(pageErrors).toEqual([]);
  });
});
