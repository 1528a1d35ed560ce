// End-to-end: the built dashboard (frontend/dist) served by a real `uvms serve`, driven in
// headless Debian chromium. Values are read from the page's read-only `window.__uvms` hook
// and its DOM. Everything polls with generous timeouts (CI is a loaded 2-core machine).
import { copyFileSync, mkdirSync, statSync } from 'node:fs';
import { join } from 'node:path';
import type { Page, Request } from 'playwright-core';
import { afterAll, beforeAll, beforeEach, describe, expect, onTestFailed, onTestFinished, test } from 'vitest';
import capsFixture from '../tests/capabilities.fixture.json';
import { api, artifact, diagnose, FRONTEND, HAVE_CHROMIUM, pageUrl, startBackend, startBoth, TOKENS, waitFor, type Backend, type BrowserSession } from './harness';

type Hook = {
  connected: boolean;
  simTime: number;
  plants: { label: string; modes: { depth: string; heading: string } }[];
  latest(p?: number): Record<string, number> | null;
  disturbances: { id: string; kind: string; active: boolean; remaining_s: number | null }[];
  plots(): { id: string; series: { label: string; color: string; last: number; points: number }[] }[];
  alerts(): { key: string; severity: string; message: string }[];
  perf: { renders: number };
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
/** A setpoint jump beyond the page's threshold asks first: wait until the page has either asked
 *  (then confirm) or sent the setpoint without asking (`applied()` is true). */
async function confirmIfAsked(page: Page, applied: () => Promise<boolean>) {
  const dialog = page.getByTestId('confirm-dialog');
  const what = await waitFor('the page asks first or the setpoint is applied', async () => ((await dialog.count()) ? 'asked' : (await applied()) ? 'applied' : null), 30_000);
  if (what === 'asked') await confirmDialog(page);
}
/** Until `seconds` of sim time have come in by telemetry and the plots have redrawn `renders`
 *  times (0 for a zoomed plot: it stays put, so it may not redraw). */
async function timeRuns(page: Page, seconds = 0.5, renders = 0) {
  const [t0, n0] = await hook(page, (h) => [h.simTime, h.perf.renders]);
  await waitFor(`${seconds} s of sim time in${renders ? ' and the plots redrawn' : ''}`, async () => {
    const [t, n] = await hook(page, (h) => [h.simTime, h.perf.renders]);
    return t > t0 + seconds && n >= n0 + renders;
  }, 30_000); // prettier-ignore
}
/** PUT /api/setpoints requests the page has sent and not yet had answered. */
function setpointRequests(page: Page): { inflight: () => number; stop: () => void } {
  const open = new Set<Request>();
  const sent = (r: Request) => void (r.method() === 'PUT' && r.url().endsWith('/api/setpoints') && open.add(r));
  const done = (r: Request) => void open.delete(r);
  page.on('request', sent);
  page.on('requestfinished', done);
  page.on('requestfailed', done);
  return {
    inflight: () => open.size,
    stop: () => {
      page.off('request', sent);
      page.off('requestfinished', done);
      page.off('requestfailed', done);
    },
  };
}
/** Keyboard control on or off, whatever an earlier (failed) test left. */
async function keyboardControl(page: Page, on: boolean) {
  const toggle = page.getByTestId('keyboard-toggle');
  if ((await toggle.getAttribute('aria-pressed')) !== String(on)) await toggle.click();
  await expect.poll(() => toggle.getAttribute('aria-pressed'), { timeout: 30_000 }).toBe(String(on));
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
    ({ backend, browser } = await startBoth({}, 1280, 800));
    page = browser.page;
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    await page.goto(pageUrl(backend));
  });

  beforeEach(() => {
    onTestFailed(async () => console.error(await diagnose(backend, page)));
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

  test('safe input: "3,5" is refused, a big jump asks first, keys act only with keyboard control on', async () => {
    const input = page.getByTestId('sp-depth');
    const err = page.locator('[data-error-for="setpoints"]');
    const server = async () => ((await api(backend, 'GET', '/api/state')) as { setpoints: { depth: number } }).setpoints.depth;
    const before = await server();
    await input.fill('3,5');
    await input.press('Enter');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toMatch(/comma/);
    expect(await server()).toBe(before); // nothing was sent: not 35, not 3.5
    await input.press('Escape');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toBe('');
    // a jump beyond the threshold (2 m) asks; Cancel leaves the server's value in the field
    await input.fill(String(before + 5));
    await input.press('Enter');
    await page.getByTestId('confirm-dialog').waitFor();
    expect(await page.getByTestId('confirm-dialog').textContent()).toMatch(/Large setpoint change/);
    await page.getByTestId('confirm-cancel').click();
    await page.getByTestId('confirm-dialog').waitFor({ state: 'detached' });
    expect(await server()).toBe(before);
    expect(Number(await input.inputValue())).toBeCloseTo(before, 6);
    // keyboard control: off on load, so W does nothing; on, W is one stepper step up
    const toggle = page.getByTestId('keyboard-toggle');
    expect(await toggle.textContent()).toBe('keyboard control: off');
    await page.evaluate(() => (document.activeElement as HTMLElement | null)?.blur());
    await page.keyboard.press('w');
    await page.keyboard.press('3');
    await page.waitForTimeout(500);
    expect(await server()).toBe(before);
    await toggle.click();
    await expect.poll(() => toggle.getAttribute('aria-pressed'), { timeout: 30_000 }).toBe('true'); // drawn on the next frame
    await page.evaluate(() => (document.activeElement as HTMLElement | null)?.blur());
    await page.keyboard.press('s');
    await waitFor('S nudged the depth setpoint', async () => Math.abs((await server()) - (before + 0.1)) < 1e-9, 10_000);
    await toggle.click();
    await expect.poll(() => toggle.textContent(), { timeout: 30_000 }).toBe('keyboard control: off');
    // ? opens the help with the units and the API docs link
    await page.evaluate(() => (document.activeElement as HTMLElement | null)?.blur());
    await page.keyboard.press('?');
    await page.getByTestId('help-overlay').waitFor({ state: 'visible' });
    expect(await page.locator('#help-overlay a[href="/api/docs"]').count()).toBe(1);
    await page.getByTestId('help-close').click();
    await shot(page, '01b-safe-input.png');
  });

  test('a gamepad (simulated through navigator.getGamepads) pilots only with control on and the deadman held', async () => {
    const depthSp = async () => ((await api(backend, 'GET', '/api/state')) as { setpoints: { depth: number } }).setpoints.depth;
    await page.evaluate(() => {
      const w = window as unknown as { __pad: { axes: number[]; buttons: { pressed: boolean }[]; connected: boolean; id: string } | null };
      w.__pad = { id: 'simulated', connected: true, axes: [0, 1, 0, 0], buttons: Array.from({ length: 8 }, () => ({ pressed: false })) };
      Object.defineProperty(navigator, 'getGamepads', { configurable: true, value: () => (w.__pad ? [w.__pad] : []) });
    });
    const setPad = (deadman: boolean, present = true) =>
      page.evaluate(([d, p]) => {
        const w = window as unknown as { __pad: { buttons: { pressed: boolean }[] } | null; __padKeep?: unknown };
        if (!p) {
          w.__padKeep = w.__pad;
          w.__pad = null;
          return;
        }
        if (!w.__pad) w.__pad = w.__padKeep as typeof w.__pad;
        w.__pad!.buttons[0] = { pressed: d as boolean };
      }, [deadman, present] as const);
    const state = page.getByTestId('pad-state');
    const sent = setpointRequests(page);
    onTestFinished(() => sent.stop());
    await keyboardControl(page, false);
    await expect.poll(() => state.getAttribute('data-state'), { timeout: 30_000 }).toBe('disabled');
    const before = await depthSp();
    await setPad(true); // deadman held, stick pulled back: but keyboard control is off
    await page.waitForTimeout(700);
    expect(await depthSp()).toBe(before);
    await keyboardControl(page, true);
    await expect.poll(() => state.getAttribute('data-state'), { timeout: 30_000 }).toBe('piloting');
    await waitFor('depth setpoint going deeper', async () => (await depthSp()) > before + 0.15, 10_000);
    await setPad(false); // deadman released: it stops
    await expect.poll(() => state.getAttribute('data-state'), { timeout: 30_000 }).toBe('connected');
    await waitFor("the pad's last setpoints answered", () => sent.inflight() === 0, 10_000);
    const held = await depthSp();
    await page.waitForTimeout(800);
    expect(await depthSp()).toBe(held);
    await setPad(true);
    await waitFor('piloting again', async () => (await depthSp()) > held + 0.05, 10_000);
    await setPad(true, false); // the pad goes away while held
    await expect.poll(() => state.getAttribute('data-state'), { timeout: 30_000 }).toBe('none');
    await waitFor("the pad's last setpoints answered", () => sent.inflight() === 0, 10_000);
    const gone = await depthSp();
    await page.waitForTimeout(800);
    expect(await depthSp()).toBe(gone);
    await keyboardControl(page, false);
    await api(backend, 'PUT', '/api/setpoints', { depth: before });
  });

  test('changing the depth setpoint moves the plotted depth toward it', async () => {
    await api(backend, 'PUT', '/api/time-scale', { scale: 4 });
    const start = await latest(page, 'depth_m');
    const target = start < 2 ? 2.5 : 1.0;
    await page.getByTestId('sp-depth').fill(String(target));
    await page.getByTestId('sp-depth').press('Enter');
    const inTelemetry = async () => Math.abs((await latest(page, 'depth_setpoint_m')) - target) < 1e-6;
    await confirmIfAsked(page, inTelemetry);
    await waitFor('setpoint in telemetry', inTelemetry, 30_000);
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

  test('plots: live legend values, drag to zoom, double-click to reset, chooser kept across a reload', async () => {
    const depth = page.locator('[data-plot="depth"]');
    await depth.scrollIntoViewIfNeeded();
    // the legend shows numbers without hovering
    await expect.poll(async () => (await depth.locator('.u-legend .u-value').allTextContents()).slice(1, 2).join(), { timeout: 30_000 }).toMatch(/^-?\d+\.\d+$/);
    expect(await page.locator('[data-plot="error"]').count()).toBe(1); // the error has its own panel
    expect(await depth.locator('.u-legend').textContent()).not.toMatch(/error/);
    const before = await hook(page, (h) => (h as unknown as { xRange: [number, number] }).xRange);
    const over = (await depth.locator('.u-over').boundingBox())!;
    await page.mouse.move(over.x + over.width * 0.4, over.y + over.height / 2);
    await page.mouse.down();
    await page.mouse.move(over.x + over.width * 0.6, over.y + over.height / 2, { steps: 5 });
    await page.mouse.up();
    const xr = () => hook(page, (h) => (h as unknown as { xRange: [number, number] }).xRange);
    const zoomed = await waitFor('zoomed (drawn on the next frame)', async () => {
      const r = await xr();
      return r[1] - r[0] < 0.35 * (before[1] - before[0]) ? r : null;
    }, 10_000); // prettier-ignore
    expect(zoomed[1] - zoomed[0]).toBeGreaterThan(0.1 * (before[1] - before[0]));
    await timeRuns(page); // a zoomed plot need not redraw
    const still = await hook(page, (h) => (h as unknown as { xRange: [number, number] }).xRange);
    expect(still).toEqual(zoomed); // a zoomed view stays put while time runs
    await depth.locator('.u-over').dblclick();
    await waitFor('window back', async () => {
      const r = await hook(page, (h) => (h as unknown as { xRange: [number, number] }).xRange);
      return Math.abs(r[1] - r[0] - (before[1] - before[0])) < 1e-6 && r[1] > still[1];
    }, 10_000);
    // the chooser hides a panel and the browser remembers it
    await page.evaluate(() => scrollTo(0, 0));
    await page.getByTestId('plot-chooser').click();
    await page.getByTestId('plot-choice-sigma').uncheck();
    expect(await page.locator('[data-plot="sigma"]').isHidden()).toBe(true);
    // and builds a custom panel over any telemetry channel
    await page.getByTestId('custom-add').focus();
    await page.getByTestId('custom-add').selectOption('current_n_mps');
    await page.locator('[data-plot="custom"]').waitFor();
    await page.reload();
    await waitFor('connected after reload', () => hook(page, (h) => h.connected));
    // a reloaded page is a new client: the old page's lease is not its own, so it takes
    // control explicitly (with the confirmation a take-over asks for)
    await page.getByTestId('btn-take-control').click();
    const ok = page.getByTestId('confirm-ok');
    await ok.waitFor({ timeout: 3000 }).then(() => ok.click(), () => undefined);
    await waitFor('holds control again', async () => (await page.getByTestId('authority-holder').getAttribute('data-mine')) === 'true');
    await page.locator('[data-plot="depth"]').waitFor();
    expect(await page.locator('[data-plot="sigma"]').isHidden()).toBe(true);
    await page.getByTestId('plot-chooser').click();
    expect(await page.getByTestId('plot-choice-sigma').isChecked()).toBe(false);
    await page.getByTestId('plot-choice-sigma').check();
    await waitFor('custom panel kept and drawn', async () => {
      const c = (await hook(page, (h) => h.plots())).find((p) => p.id === 'custom');
      return c && c.series[0]?.label === 'current_n_mps (m/s)' && c.series[0].points > 5;
    }, 30_000); // prettier-ignore
    await page.getByTestId('custom-remove-current_n_mps').click();
    await page.locator('[data-plot="custom"]').waitFor({ state: 'detached' });
    await page.getByTestId('plot-chooser').click();
    expect(await page.locator('[data-plot="sigma"]').isVisible()).toBe(true);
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
    const compareFrom = await hook(page, (h) => h.simTime); // compare goes on from the running state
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
    // every plant's value under each readout (the score under the readouts: compare.e2e.ts)
    await expect.poll(() => page.locator('#hud-depth-plants').textContent(), { timeout: 30_000 }).toMatch(/^PID .+ ASMC .+ NDO-ASMC \S+$/);
    await expect.poll(() => page.locator('#hud-heading-plants').textContent(), { timeout: 30_000 }).toMatch(/^PID .+ ASMC .+ NDO-ASMC \S+$/);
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
    // the disturbance acting on the three plants for the artifact's screenshot; the docs'
    // screenshot (UVMS_UPDATE_DOC_SCREENSHOT) shows 14 s of it (no check reads either)
    const history = process.env.UVMS_UPDATE_DOC_SCREENSHOT ? 14 : 4;
    await waitFor('some compare history', async () => (await hook(page, (h) => h.simTime)) > compareFrom + history, 120_000, 500);
    await shot(page, '05-compare.png');
    if (process.env.UVMS_UPDATE_DOC_SCREENSHOT) {
      const out = join(FRONTEND, 'docs', 'dashboard.png');
      mkdirSync(join(FRONTEND, 'docs'), { recursive: true });
      await page.setViewportSize({ width: 1600, height: 1000 });
      await timeRuns(page, 0.5, 3); // drawn at the new size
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
    const kept = ((await api(backend, 'GET', '/api/state')) as { setpoints: { depth: number } }).setpoints.depth;
    await input.fill('1000');
    await input.press('Enter');
    // out of the server's range: refused in the page before any confirmation (issue 23.8)
    const err = page.locator('[data-error-for="setpoints"]');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toMatch(/outside 0 … 300 m/);
    expect(await page.getByTestId('confirm-dialog').count()).toBe(0);
    expect(await err.isVisible()).toBe(true);
    await input.press('Escape'); // the field shows what the server keeps again
    await expect.poll(async () => Number(await input.inputValue()), { timeout: 30_000 }).toBeCloseTo(kept, 3); // as the field rounds it
    // the server refuses it too, with its own message (what the event log lists next)
    const refused = await page.evaluate(() =>
      (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest('PUT', '/api/setpoints', { depth: 1000 }).then(() => 'applied', (e: Error) => e.message),
    ); // prettier-ignore
    expect(refused).toMatch(/less than or equal to 300/);
    await shot(page, '06-rejected-setpoint.png');
    // a valid command clears it
    await input.fill(String(kept + 0.5));
    await input.press('Enter');
    await expect.poll(() => err.textContent(), { timeout: 30_000 }).toBe('');
  });

  test('the event log lists that rejection and filters; the gains panel round-trips', async () => {
    await page.locator('#panel-events').scrollIntoViewIfNeeded();
    await page.getByTestId('events-outcome').selectOption('rejected');
    await expect.poll(() => page.getByTestId('event-list').textContent(), { timeout: 30_000 }).toMatch(/setpoints.*1000.*less than or equal to 300/);
    expect(await page.locator('#event-list li.ev-ok').count()).toBe(0);
    await page.getByTestId('events-outcome').selectOption('all');
    await page.getByTestId('events-filter').fill('compare');
    await expect.poll(async () => (await page.locator('#event-list li').allTextContents()).every((t) => /compare/.test(t)), { timeout: 30_000 }).toBe(true);
    expect(await page.locator('#event-list li').count()).toBeGreaterThan(0);
    await page.getByTestId('events-filter').fill('');
    expect(await page.locator('#clients-rows tr').count()).toBeGreaterThan(0);
    // gains: view, edit, refuse a value out of range without sending it, revert to the scenario's
    type Ctl = { channels: Record<string, { gains: Record<string, number | null> }> };
    const k1 = async () => ((await api(backend, 'GET', '/api/controllers')) as Ctl).channels.depth.gains.k1;
    const base = await k1();
    await page.evaluate(() => scrollTo(0, 0));
    await page.getByTestId('gains-open').click();
    await page.getByTestId('gains-channel').selectOption('depth');
    const field = page.getByTestId('gain-k1');
    await expect.poll(() => field.inputValue(), { timeout: 30_000 }).toBe(String(base));
    expect(await page.locator('#gains-grid').textContent()).toMatch(/> 0/);
    await field.fill(String(base + 0.5));
    await page.getByTestId('gains-apply').click();
    await expect.poll(k1, { timeout: 30_000 }).toBeCloseTo(base + 0.5, 9);
    // the panel reloads the server's gains after a command: edit only once it shows them
    await expect.poll(() => field.inputValue(), { timeout: 30_000 }).toBe(String(base + 0.5));
    await field.fill('0');
    await page.getByTestId('gains-apply').click();
    await expect.poll(() => page.locator('[data-error-for="gains"]').textContent(), { timeout: 30_000 }).toBe('k1 must be > 0');
    expect(await k1()).toBeCloseTo(base + 0.5, 9);
    await page.getByTestId('gains-revert').click();
    await expect.poll(k1, { timeout: 30_000 }).toBeCloseTo(base, 9);
    await expect.poll(() => field.inputValue(), { timeout: 30_000 }).toBe(String(base));
    await page.getByTestId('gains-open').click();
  });

  test('loss-of-control alerts come first; their thresholds are edited in the page', async () => {
    type Th = { thresholds: Record<string, number> };
    const orig = ((await api(backend, 'GET', '/api/alerts')) as Th).thresholds;
    await page.getByTestId('thresholds-open').click();
    const field = page.getByTestId('threshold-depth_error_m');
    await expect.poll(() => field.inputValue(), { timeout: 30_000 }).toBe(String(orig.depth_error_m));
    await field.fill('0,05');
    await page.getByTestId('thresholds-apply').click();
    await expect.poll(() => page.locator('[data-error-for="thresholds"]').textContent(), { timeout: 30_000 }).toMatch(/comma/);
    await field.fill('0.02');
    await page.getByTestId('thresholds-apply').click();
    await expect.poll(async () => ((await api(backend, 'GET', '/api/alerts')) as Th).thresholds.depth_error_m, { timeout: 30_000 }).toBe(0.02);
    // a heave push far beyond the vertical thrusters: the depth error leaves 2 cm for certain, a
    // loss-of-control alert is raised and listed first
    await api(backend, 'DELETE', '/api/disturbances');
    await api(backend, 'POST', '/api/start');
    await api(backend, 'POST', '/api/disturbances', { kind: 'step', id: 'loc-push', axis: 'Z', magnitude: 400, t_off: 6 });
    await waitFor('loss-of-control alert', async () => (await hook(page, (h) => h.alerts())).some((a) => a.key.startsWith('loc-')), 60_000);
    await expect.poll(() => page.locator('#alerts-active li').first().getAttribute('data-category'), { timeout: 30_000 }).toBe('control');
    await shot(page, '07b-loss-of-control.png');
    await api(backend, 'PUT', '/api/alerts', { depth_error_m: orig.depth_error_m });
    await api(backend, 'DELETE', '/api/disturbances');
    await page.getByTestId('thresholds-open').click();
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

  test('key M puts the cursor in the marker field; Enter drops a marker with that note into the recorded session; it is in the events CSV export', async () => {
    const note = `e2e marker ${Date.now()}`;
    const dialogs: string[] = [];
    const onDialog = (d: import('playwright-core').Dialog) => void (dialogs.push(d.message()), d.dismiss());
    page.on('dialog', onDialog);
    try {
      await keyboardControl(page, true);
      await page.click('body');
      await page.keyboard.press('m');
      await expect.poll(() => page.evaluate(() => document.activeElement?.getAttribute('data-testid')), { timeout: 30_000 }).toBe('marker-note');
      await page.keyboard.type(note);
      await page.keyboard.press('Enter');
      const marker = await waitFor('the marker in the recording', async () => {
        const r = await fetch(`${backend.url}/api/sessions/latest`, { headers: { authorization: `Bearer ${TOKENS.viewer}` } });
        const body = (await r.json()) as { markers_list?: { summary: string; segment: number; sim_time: number }[] };
        return body.markers_list?.find((m) => m.summary === note);
      });
      // the export of the marker's segment from a second before it to now (the whole session,
      // minutes of rows by this test, took ~40 s in the export's low-priority process on a
      // loaded machine; the marker's row is the same in either)
      const range = `segment=${marker.segment}&from=${Math.max(0, marker.sim_time - 1)}`;
      // markers and events are exported in their own CSV beside the data's (docs/recording.md)
      const res = await fetch(`${backend.url}/api/sessions/latest/export?format=events&${range}`, { headers: { authorization: `Bearer ${TOKENS.viewer}` } });
      expect(res.status).toBe(200);
      const csv = await res.text();
      expect(csv.split('\n')[0]).toContain('kind');
      expect(csv).toContain(note);
      expect(dialogs, 'no window.prompt').toEqual([]);
    } finally {
      page.off('dialog', onDialog);
      await keyboardControl(page, false);
    }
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
    // the numbers grey out and say how old they are; the run state is no longer a green "running"
    await page.locator('#hud-box.stale').waitFor({ timeout: 30_000 });
    await expect.poll(() => page.getByTestId('hud-stale').textContent(), { timeout: 30_000 }).toMatch(/^data \d+(\.\d)? s old · link lost/);
    expect(await page.getByTestId('run-state').textContent()).toMatch(/^unknown \(was (running|paused)\)$/);
    await shot(page, '09-reconnecting.png');
    backend = await startBackend({}, port);
    await page.locator('#link-state[data-state="connected"]').waitFor({ timeout: 90_000 });
    await waitFor('alert cleared', async () => !(await hook(page, (h) => h.alerts())).some((a) => a.key === 'link'));
    await waitFor('live again', async () => (await page.locator('#hud-box.stale').count()) === 0, 30_000);
    expect(pageErrors).toEqual([]);
  });
});
