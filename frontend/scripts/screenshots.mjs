#!/usr/bin/env node
// Screenshots of the console at 1280x720, 1600x1000 and 2560x1440 into docs/, against a running
// server (`uvms serve`; UVMS_URL, default http://127.0.0.1:8000) in Debian's chromium
// (/usr/bin/chromium or UVMS_CHROMIUM; never a downloaded browser). Take them on an idle machine:
//   ../.venv/bin/uvms serve &   # with the 3D view on (the default viewer port)
//   npm run screenshots
// It turns compare mode on and injects the paper's disturbance first (UVMS_SHOT_COMPARE=0: as is).
import { existsSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const url = process.env.UVMS_URL ?? 'http://127.0.0.1:8000';
const exe = process.env.UVMS_CHROMIUM ?? '/usr/bin/chromium';
const out = join(dirname(fileURLToPath(import.meta.url)), '..', 'docs');
const SIZES = [[1280, 720], [1600, 1000], [2560, 1440]];

async function call(method, path, body) {
  const r = await fetch(url + path, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
  if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${await r.text()}`);
  return r.json();
}

if (!existsSync(exe)) throw new Error(`${exe} not found (apt-get install -y chromium)`);
await call('GET', '/api/state'); // fails early with a clear message when nothing listens
if (process.env.UVMS_SHOT_COMPARE !== '0') {
  const st = await call('GET', '/api/state');
  if (!st.compare) await call('PUT', '/api/compare', { enabled: true });
  await call('POST', '/api/disturbances', { kind: 'time_function', expression: '5*sin(0.1*t) + 6*cos(0.3*t)', axis: 'Z' });
  await call('POST', '/api/start');
}
mkdirSync(out, { recursive: true });
const browser = await chromium.launch({ executablePath: exe, headless: true, args: ['--no-sandbox', '--disable-gpu', '--no-first-run'] });
try {
  for (const [width, height] of SIZES) {
    const page = await browser.newPage({ viewport: { width, height } });
    await page.goto(url + '/');
    await page.locator('#link-state[data-state="connected"]').waitFor({ timeout: 60_000 });
    await page.waitForTimeout(15_000); // some history in the plots, the 3D view loaded
    const file = join(out, `console-${width}x${height}.png`);
    await page.screenshot({ path: file });
    console.log(`wrote ${file}`);
    await page.close();
  }
} finally {
  await browser.close();
}
