#!/usr/bin/env node
// Screenshots of the console at 1280x720, 1600x1000 and 2560x1440 into docs/, against a running
// server (`uvms serve`; UVMS_URL, default http://localhost:8000) in Debian's chromium
// (/usr/bin/chromium or UVMS_CHROMIUM; never a downloaded browser). Take them on an idle machine:
//   ../.venv/bin/uvms serve &   # with the 3D view on (the default viewer port)
//   UVMS_TOKEN=<pilot token it printed> npm run screenshots
// It turns compare mode on and injects the paper's disturbance first (UVMS_SHOT_COMPARE=0: as is).
import { existsSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

// localhost, not 127.0.0.1: the 3D view (127.0.0.1:8080) is then another site, so chromium draws
// it in a renderer process of its own, and its software WebGL does not hold the dashboard's thread
const url = process.env.UVMS_URL ?? 'http://localhost:8000';
const exe = process.env.UVMS_CHROMIUM ?? '/usr/bin/chromium';
const out = join(dirname(fileURLToPath(import.meta.url)), '..', 'docs');
const SIZES = [[1280, 720], [1600, 1000], [2560, 1440]];

if (!existsSync(exe)) throw new Error(`${exe} not found (apt-get install -y chromium)`);
const token = process.env.UVMS_TOKEN; // the pilot token `uvms serve` prints (or UVMS_PILOT_TOKEN)
if (!token) throw new Error('set UVMS_TOKEN to the pilot token `uvms serve` printed');
mkdirSync(out, { recursive: true });
const browser = await chromium.launch({ executablePath: exe, headless: true, args: ['--no-sandbox', '--disable-gpu', '--no-first-run'] });
try {
  // one page, resized: it takes control at load (commands need the pilot's lease) and keeps it
  const page = await browser.newPage({ viewport: { width: SIZES[0][0], height: SIZES[0][1] } });
  await page.goto(`${url}/?token=${encodeURIComponent(token)}`);
  await page.locator('#link-state[data-state="connected"]').waitFor({ timeout: 60_000 });
  if (process.env.UVMS_SHOT_COMPARE !== '0') {
    await page.waitForFunction(() => typeof window.__uvmsRequest === 'function');
    const send = (m, p, b) => page.evaluate(([m, p, b]) => window.__uvmsRequest(m, p, b), [m, p, b]);
    await page.waitForFunction(() => /control/.test(document.querySelector('[data-testid="authority-holder"]')?.textContent ?? ''));
    if ((await page.getByTestId('authority-holder').getAttribute('data-mine')) !== 'true') {
      await page.getByTestId('btn-take-control').click(); // take control (confirming a take-over)
      await page.getByTestId('confirm-ok').click({ timeout: 3000 }).catch(() => undefined);
      await page.waitForFunction(() => document.querySelector('[data-testid="authority-holder"]')?.getAttribute('data-mine') === 'true');
    }
    await send('PUT', '/api/compare', { enabled: true });
    await send('POST', '/api/disturbances', { kind: 'time_function', expression: '5*sin(0.1*t) + 6*cos(0.3*t)', axis: 'Z' });
    await send('POST', '/api/start');
  }
  for (const [width, height] of SIZES) {
    await page.setViewportSize({ width, height });
    await page.waitForTimeout(15_000); // some history in the plots, the 3D view loaded
    // headless chromium renders WebGL in software, and viser says so in a toast that a browser
    // with a GPU never shows: dismissed, as a user would
    await page.frameLocator('#viewer-frame').locator('.mantine-Notification-closeButton').click({ timeout: 10_000, force: true }).catch(() => undefined);
    await page.waitForTimeout(500);
    const file = join(out, `console-${width}x${height}.png`);
    await page.screenshot({ path: file });
    console.log(`wrote ${file}`);
  }
} finally {
  await browser.close();
}
