// temp: CPU of chromium processes with the dashboard open for N s
import { chromium } from 'playwright-core';
import { readFileSync, readdirSync } from 'node:fs';
const [url, secs, w, h] = [process.argv[2], Number(process.argv[3] ?? 15), Number(process.argv[4] ?? 1280), Number(process.argv[5] ?? 800)];
function cpu() {
  const out = {};
  for (const pid of readdirSync('/proc').filter((p) => /^\d+$/.test(p))) {
    try {
      const cmd = readFileSync(`/proc/${pid}/cmdline`, 'utf8');
      if (!cmd.includes('chromium')) continue;
      const type = (cmd.match(/--type=([a-z-]+)/) ?? [null, 'browser'])[1];
      const st = readFileSync(`/proc/${pid}/stat`, 'utf8').split(') ')[1].split(' ');
      out[type] = (out[type] ?? 0) + Number(st[11]) + Number(st[12]);
    } catch {}
  }
  return out;
}
const ctx = await chromium.launchPersistentContext('/tmp/pw/ud' + Date.now(), { executablePath: '/usr/bin/chromium', headless: true,
  args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', ...(process.env.EXTRA ? process.env.EXTRA.split(' ') : [])], viewport: { width: w, height: h } });
await ctx.addInitScript(() => { if (window.top === window) return; const raf = window.requestAnimationFrame.bind(window); window.requestAnimationFrame = (cb) => { setTimeout(() => raf(cb), 100); return 1; }; });
const page = ctx.pages()[0] ?? (await ctx.newPage());
await page.goto(url);
await new Promise((r) => setTimeout(r, 5000));
const a = cpu(); const t = Date.now();
await new Promise((r) => setTimeout(r, secs * 1000));
const b = cpu(); const dt = (Date.now() - t) / 1000;
for (const k of Object.keys(b)) console.log(k, ((b[k] - (a[k] ?? 0)) / 100 / dt * 100).toFixed(1), '% of a core');
await ctx.close();
