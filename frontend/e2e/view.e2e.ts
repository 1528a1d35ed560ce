// End-to-end: the 3D view against a real backend with the viser view on, in the `sea` scenario
// (the vehicle holds 10 m): the camera keeps the vehicle in view, checked from the viewer's
// scene state (GET /api/viewer/scene: where the vehicle is drawn and where the page's embedded
// viser client has its camera).
import type { Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, test } from 'vitest';
import { api, artifact, freePort, HAVE_CHROMIUM, pageUrl, startBoth, waitFor, type Backend, type BrowserSession } from './harness';

type Vec = [number, number, number];
interface Scene {
  follow: boolean;
  vehicles: { label: string; ned: Vec; viewer: Vec }[];
  clients: { id: number; position: Vec; look_at: Vec; fov_rad: number }[];
}

const sub = (a: Vec, b: Vec): Vec => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const norm = (a: Vec) => Math.hypot(...a);
/** Angle between the camera's view direction and the direction to p, rad. */
function offAxis(cam: Scene['clients'][number], p: Vec): number {
  const d = sub(cam.look_at, cam.position);
  const v = sub(p, cam.position);
  return Math.acos((d[0] * v[0] + d[1] * v[1] + d[2] * v[2]) / (norm(d) * norm(v)));
}

describe.skipIf(!HAVE_CHROMIUM)('3D view', () => {
  let backend: Backend;
  let browser: BrowserSession;
  let page: Page;

  beforeAll(async () => {
    ({ backend, browser } = await startBoth({ UVMS_SCENARIO: 'sea', UVMS_VIEWER_PORT: String(await freePort()) }, 1280, 720));
    page = browser.page;
    await page.goto(pageUrl(backend));
  });
  afterAll(async () => {
    await browser?.close();
    await backend?.stop();
  });

  test('the camera keeps a vehicle at 10 m in view, in the frame the layout gives it', async () => {
    await page.locator('#viewer-frame').waitFor({ timeout: 60_000 });
    const scene = await waitFor(
      'a vehicle near 10 m and the embedded client reporting its camera',
      async () => {
        const s = (await api(backend, 'GET', '/api/viewer/scene')) as Scene;
        return s.vehicles.length === 1 && Math.abs(s.vehicles[0].ned[2] - 10) < 1.5 && s.clients.length > 0 ? s : null;
      },
      90_000,
      500,
    );
    expect(scene.follow).toBe(true);
    const v = scene.vehicles[0].viewer;
    for (const cam of scene.clients) {
      const dist = norm(sub(v, cam.position));
      expect(dist, 'camera distance to the vehicle, m').toBeLessThan(12);
      expect(offAxis(cam, v), 'vehicle inside the field of view').toBeLessThan(cam.fov_rad / 2);
    }
    // the view is sized with the layout (not a fixed 200 px) and above the fold at 1280x720:
    // at least 560 px wide (it was 312 x 245 beside four readouts in a row; below 576 px viser
    // lays its panel out as a bottom sheet over the view)
    const box = (await page.locator('#viewer-frame').boundingBox())!;
    expect(box.height).toBeGreaterThanOrEqual(240);
    expect(box.width).toBeGreaterThanOrEqual(560);
    expect(box.y + box.height).toBeLessThanOrEqual(720);
    // inside the frame: no software-WebGL notice over the view (headless chromium renders in
    // software, so viser shows it here), and viser's panel folded to its title bar
    // the frame is looked up afresh on every try: the page rebuilds the iframe when its telemetry
    // link comes back after a loss (a loaded host can drop it), which detaches an older handle
    const frame = async () => (await (await page.locator('#viewer-frame').elementHandle())?.contentFrame())!;
    const cover = await waitFor(
      "viser's software-WebGL notice gone and its panel folded",
      async () => {
        const c = await (await frame()).evaluate(() => {
          const canvas = document.querySelector('canvas')!.getBoundingClientRect();
          const notices = document.querySelectorAll('.mantine-Notification-root').length;
          const papers = [...document.querySelectorAll('.mantine-Paper-root')].map((e) => e.getBoundingClientRect());
          const panel = Math.max(0, ...papers.map((r) => r.width * r.height));
          return { notices, fraction: panel / (canvas.width * canvas.height) };
        });
        return c.notices === 0 && c.fraction < 0.12 ? c : null;
      },
      30_000,
    );
    expect(cover.fraction, 'share of the view under viser panel').toBeLessThan(0.12);
    // the arrows' legend is in the page, under the view, not in the folded panel
    const legend = page.getByTestId('viewer-legend');
    await expect.poll(() => legend.textContent(), { timeout: 30_000 }).toContain('1 m = 40 N');
    expect(await legend.isVisible()).toBe(true);
    const lb = (await legend.boundingBox())!;
    expect(lb.y + lb.height, 'legend bottom').toBeLessThanOrEqual(720);
    // no sideways scroll at 1280 px
    const sideways = await page.evaluate(() => document.documentElement.scrollWidth - document.documentElement.clientWidth);
    expect(sideways, 'px of sideways scroll').toBeLessThanOrEqual(0);
    await page.screenshot({ path: artifact('20-layout-1280x720.png') });
    // above the fold at 1280x720: the readouts, the setpoints, the depth and heading plots
    for (const sel of ['#hud', '#panel-setpoints', '[data-plot="depth"]', '[data-plot="heading"]']) {
      const b = (await page.locator(sel).boundingBox())!;
      expect(b.y + b.height, `${sel} bottom`).toBeLessThanOrEqual(720);
    }
    await page.getByTestId('viewer-enlarge').click();
    const big = (await page.locator('#viewer-frame').boundingBox())!;
    expect(big.height).toBeGreaterThan(box.height * 1.5);
    await waitFor('the 3D view drawn at the enlarged size', async () => {
      const h = await (await frame()).evaluate(() => document.querySelector('canvas')?.clientHeight ?? 0);
      return (h ?? 0) >= big.height - 4;
    }, 30_000); // prettier-ignore
    await page.screenshot({ path: artifact('20-view-enlarged.png') });
    await page.keyboard.press('Escape');
    await expect.poll(async () => (await page.locator('#viewer-frame').boundingBox())!.height, { timeout: 30_000 }).toBeLessThan(big.height);
  });
});
