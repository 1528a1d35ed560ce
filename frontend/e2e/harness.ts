// Shared setup for the browser tests: a real backend (`uvms serve`) on a free port and
// headless Debian chromium driven by playwright-core. No browser is ever downloaded.
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium, type Browser, type BrowserContext, type Page } from 'playwright-core';

export const CHROMIUM = process.env.UVMS_CHROMIUM ?? '/usr/bin/chromium';
export const HAVE_CHROMIUM = existsSync(CHROMIUM);
const here = dirname(fileURLToPath(import.meta.url));
export const FRONTEND = resolve(here, '..');
export const REPO = resolve(FRONTEND, '..');
export const ARTIFACTS = join(FRONTEND, 'test-artifacts');

export async function freePort(): Promise<number> {
  return new Promise((ok, fail) => {
    const srv = createServer();
    srv.unref();
    srv.on('error', fail);
    srv.listen(0, '127.0.0.1', () => {
      const a = srv.address();
      const port = typeof a === 'object' && a ? a.port : 0;
      srv.close(() => ok(port));
    });
  });
}

export async function waitFor<T>(what: string, fn: () => Promise<T | undefined | false | null> | T | undefined | false | null, timeoutMs = 60_000, everyMs = 200): Promise<T> {
  const began = Date.now();
  const end = began + timeoutMs;
  let lastErr: unknown;
  for (;;) {
    try {
      const v = await fn();
      if (v) {
        const took = Date.now() - began;
        if (took > 2000) console.log(`[e2e] waited ${(took / 1000).toFixed(1)} s for ${what}`); // where a slow run spends its time
        return v as T;
      }
    } catch (e) {
      lastErr = e;
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}${lastErr ? `: ${String(lastErr)}` : ''}`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

/** The tokens the harness starts every backend with (docs/api.md "Command authority"). */
export const TOKENS = { pilot: 'e2e-pilot-token', viewer: 'e2e-viewer-token', admin: 'e2e-admin-token' };

/** The dashboard's URL with the pilot token (what `make run` prints), plus `query`. */
export function pageUrl(b: Backend, query = ''): string {
  return `${b.url}/?token=${TOKENS.pilot}${query ? '&' + query : ''}`;
}

export interface Backend {
  url: string;
  port: number;
  proc: ChildProcess;
  log: () => string;
  stop: () => Promise<void>;
}

/** Start `uvms serve` from the repo's .venv (or `python -m cli serve`), wait for /healthz. */
export async function startBackend(extraEnv: Record<string, string> = {}, fixedPort?: number): Promise<Backend> {
  if (!existsSync(join(FRONTEND, 'dist', 'index.html')))
    throw new Error('frontend/dist is missing: run `npm run build` before `npm run e2e`');
  const port = fixedPort ?? (await freePort());
  const began = Date.now();
  const venvUvms = join(REPO, '.venv', 'bin', 'uvms');
  const venvPy = join(REPO, '.venv', 'bin', 'python');
  const [cmd, args] = existsSync(venvUvms)
    ? [venvUvms, ['serve']]
    : [existsSync(venvPy) ? venvPy : 'python3', ['-m', 'cli', 'serve']];
  let out = '';
  const proc = spawn(cmd, args, {
    cwd: REPO,
    env: {
      ...process.env, UVMS_HOST: '127.0.0.1', UVMS_PORT: String(port), UVMS_VIEWER_PORT: '0',
      UVMS_RECORDINGS_DIR: mkdtempSync(join(tmpdir(), 'uvms-e2e-rec-')),
      UVMS_CAMPAIGNS_DIR: mkdtempSync(join(tmpdir(), 'uvms-e2e-campaigns-')), // files run two at a time: none shares a folder
      UVMS_PILOT_TOKEN: TOKENS.pilot, UVMS_VIEWER_TOKEN: TOKENS.viewer, UVMS_ADMIN_TOKEN: TOKENS.admin,
      ...extraEnv,
    }, // prettier-ignore
    stdio: ['ignore', 'pipe', 'pipe'],
    detached: false,
  });
  proc.stdout?.on('data', (d) => (out = (out + d).slice(-20_000)));
  proc.stderr?.on('data', (d) => (out = (out + d).slice(-20_000)));
  const url = `http://127.0.0.1:${port}`;
  let exited = false;
  proc.on('exit', () => (exited = true));
  try {
    await waitFor(
      'backend /healthz',
      async () => {
        if (exited) throw new Error(`backend exited:\n${out}`);
        const r = await fetch(`${url}/healthz`);
        return r.ok;
      },
      120_000,
      250,
    );
  } catch (e) {
    proc.kill('SIGKILL');
    throw new Error(`${(e as Error).message}\n--- backend output ---\n${out}`);
  }
  console.log(`[e2e] backend on :${port} up in ${((Date.now() - began) / 1000).toFixed(1)} s`); // where a slow run spends its time
  return {
    url,
    port,
    proc,
    log: () => out,
    stop: async () => {
      if (exited) return;
      proc.kill('SIGTERM');
      const t = Date.now();
      while (!exited && Date.now() - t < 10_000) await new Promise((r) => setTimeout(r, 100));
      if (!exited) proc.kill('SIGKILL');
    },
  };
}

/** A REST call. Reads carry the viewer token; commands go through the page that holds the
 *  lease (its `__uvmsRequest`: the page's token and lease), as only the pilot may command. */
export async function api(b: Backend, method: string, path: string, body?: unknown): Promise<unknown> {
  if (method !== 'GET' && pilotPage) {
    return pilotPage.evaluate(
      ([m, p, bd]) => (window as unknown as { __uvmsRequest: (m: string, p: string, b?: unknown) => Promise<unknown> }).__uvmsRequest(m as string, p as string, bd),
      [method, path, body] as const,
    ); // prettier-ignore
  }
  const headers: Record<string, string> = { Authorization: `Bearer ${TOKENS.viewer}` };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const r = await fetch(b.url + path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await r.text();
  if (!r.ok) throw new Error(`${method} ${path}: ${r.status} ${text}`);
  return text ? JSON.parse(text) : undefined;
}

let pilotPage: Page | undefined;

/** What a failed test leaves for the CI log: who holds control, the failsafe, the last events,
 *  any dialog on the page. A failure on a loaded machine is then explained, not guessed at. */
export async function diagnose(b: Backend, page?: Page): Promise<string> {
  const part = async (name: string, f: () => Promise<unknown>) => {
    try {
      return `${name}: ${JSON.stringify(await f())}`;
    } catch (e) {
      return `${name}: (${(e as Error).message})`;
    }
  };
  const events = async () => ((await api(b, 'GET', '/api/events')) as { events?: unknown[] }).events?.slice(-12);
  const dialogs = async () => page?.locator('.dialog-backdrop').allTextContents();
  return ['--- diagnosis ---', await part('lease', () => api(b, 'GET', '/api/lease')), await part('events', events), await part('dialogs', dialogs), await part('cpu over 1 s', busiest)].join('\n');
}

/** Jiffies (user + system) of every process now, by pid, with its command name (/proc). */
function cpuTimes(): Map<number, [string, number]> {
  const out = new Map<number, [string, number]>();
  for (const d of readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    try {
      const st = readFileSync(`/proc/${d}/stat`, 'utf8');
      const close = st.lastIndexOf(')'); // the name may hold spaces and parentheses
      const f = st.slice(close + 2).split(' '); // f[0] is field 3 (state): utime is field 14
      out.set(Number(d), [st.slice(st.indexOf('(') + 1, close), Number(f[11]) + Number(f[12])]);
    } catch {
      // the process ended between the listing and the read
    }
  }
  return out;
}

/** The ten processes that used the most CPU over the next second (% of one core; 100 jiffies a
 *  second, Linux's USER_HZ) and the load average: whether a timed-out wait was a starved machine. */
async function busiest(): Promise<{ load: string; top: string[] }> {
  const a = cpuTimes();
  await new Promise((r) => setTimeout(r, 1000));
  const rows: [number, string][] = [];
  for (const [pid, [name, t]] of cpuTimes()) rows.push([t - (a.get(pid)?.[1] ?? t), `${name}[${pid}]`]);
  rows.sort((x, y) => y[0] - x[0]);
  return { load: readFileSync('/proc/loadavg', 'utf8').trim(), top: rows.slice(0, 10).map(([j, n]) => `${n} ${j}%`) };
}

/** Wait until `page` holds control (the pilot page takes it by itself at load when nobody
 *  holds it). On a timeout the error says why: the page's authority panel and alerts, the
 *  server's lease and last events, and the backend's last output lines. */
export async function waitForControl(b: Backend, page: Page, timeoutMs = 60_000): Promise<void> {
  const mine = async () => (await page.getByTestId('authority-holder').getAttribute('data-mine')) === 'true';
  try {
    await waitFor('control taken', mine, timeoutMs);
  } catch (e) {
    const panel = await page.locator('#panel-authority').textContent().catch((x: Error) => `(${x.message})`);
    const alerts = await page.evaluate(() => (window as unknown as { __uvms?: { alerts?: () => unknown } }).__uvms?.alerts?.()).catch((x: Error) => `(${x.message})`);
    const tail = b.log().split('\n').slice(-40).join('\n');
    throw new Error(`${(e as Error).message}\npage's control panel: ${panel}\npage's alerts: ${JSON.stringify(alerts)}\n${await diagnose(b, page)}\n--- backend output (last lines) ---\n${tail}`);
  }
}

export interface BrowserSession {
  browser: Browser;
  context: BrowserContext;
  page: Page;
  close: () => Promise<void>;
}

/** Run in every frame of every page before its scripts: in an iframe (the 3D view: viser, drawn
 *  by chromium's software WebGL here) animation frames come at most every `FRAME_MS`. viser
 *  draws on demand, but the scene moves with every 3D-view update, so it drew ~60 frames a
 *  second, and its GPU process (nice -8 as root) took 35-49 % of a core while a page showed
 *  it, starving everything else on 2 cores. The page itself (the top frame) is left alone. */
function throttleFramesInFrames(): void {
  if (window.top === window) return;
  const FRAME_MS = 100;
  const raf = window.requestAnimationFrame.bind(window);
  const caf = window.cancelAnimationFrame.bind(window);
  const pending = new Map<number, { timer?: ReturnType<typeof setTimeout>; frame?: number }>();
  let next = 1;
  window.requestAnimationFrame = (cb: FrameRequestCallback): number => {
    const id = next++;
    const entry: { timer?: ReturnType<typeof setTimeout>; frame?: number } = {};
    entry.timer = setTimeout(() => {
      entry.frame = raf((t) => {
        pending.delete(id);
        cb(t);
      });
    }, FRAME_MS);
    pending.set(id, entry);
    return id;
  };
  window.cancelAnimationFrame = (id: number): void => {
    const entry = pending.get(id);
    if (!entry) return;
    pending.delete(id);
    clearTimeout(entry.timer);
    if (entry.frame !== undefined) caf(entry.frame);
  };
}

export async function launch(width = 1280, height = 800): Promise<BrowserSession> {
  const userDataDir = mkdtempSync(join(tmpdir(), 'uvms-e2e-chromium-'));
  const began = Date.now();
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: [
      '--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ], // prettier-ignore
    viewport: { width, height },
    timeout: 120_000,
  });
  await context.addInitScript(throttleFramesInFrames);
  const page = context.pages()[0] ?? (await context.newPage());
  console.log(`[e2e] chromium up in ${((Date.now() - began) / 1000).toFixed(1)} s`);
  // every page of the context (a test's second page too) waits up to 60 s for an action: on a
  // loaded CI host a page with the 3D view in software WebGL has held a click for over 30 s
  context.setDefaultTimeout(60_000);
  page.setDefaultTimeout(60_000);
  pilotPage = page; // the first page of a session is the pilot (api() commands through it)
  return {
    browser: context.browser() as Browser,
    context,
    page,
    close: async () => {
      await context.close().catch(() => undefined);
      rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

export function artifact(name: string): string {
  mkdirSync(ARTIFACTS, { recursive: true });
  return join(ARTIFACTS, name);
}

/** A test's phases on the log: `lap('what')` prints how long the phase that ends there took and
 *  the time since the start (where a slow run spends its time). */
export function laps(name: string): (what: string) => void {
  const began = Date.now();
  let last = began;
  return (what) => {
    const now = Date.now();
    console.log(`[e2e] ${name}: ${what} took ${((now - last) / 1000).toFixed(1)} s (at ${((now - began) / 1000).toFixed(1)} s)`);
    last = now;
  };
}

/** A file's backend and browser, started side by side (chromium's start-up overlaps the
 *  backend's); if either fails, the other is stopped and the first failure thrown. */
export async function startBoth(env: Record<string, string>, width: number, height: number): Promise<{ backend: Backend; browser: BrowserSession }> {
  const [b, s] = await Promise.allSettled([startBackend(env), launch(width, height)]);
  if (b.status === 'fulfilled' && s.status === 'fulfilled') return { backend: b.value, browser: s.value };
  if (b.status === 'fulfilled') await b.value.stop();
  if (s.status === 'fulfilled') await s.value.close();
  throw (b.status === 'rejected' ? b.reason : (s as PromiseRejectedResult).reason) as Error;
}
