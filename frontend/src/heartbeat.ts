// The pilot's lease heartbeat (docs/api.md "Command authority"): POST /api/lease/heartbeat every
// `heartbeat_s`, from a dedicated Web Worker when the browser has one. The page's main thread
// also draws the plots and, in software WebGL, the 3D view: on a loaded machine that work has
// held a main-thread timer for more than the 3 s failsafe timeout, and the page lost its own
// lease while its operator was at the controls. A worker's timer runs on its own thread, so only
// a closed page, a dead network or a crashed browser stops the beat, which is what the failsafe
// is for. Where there is no Worker (tests in node, very old browsers) the same loop runs on the
// main thread.
//
// A 409 (the lease is not this page's any more: expired, taken over, released) is reported once
// and stops the beat; other failures (network, 5xx, 429) are retried at the next beat, since the
// server's timeout, not the page, decides when control is lost.

import { ApiClient, ApiError } from './api';

/** What a beat reports to the page. */
export type BeatReport = { kind: 'lost'; message: string } | { kind: 'failed'; status: number; message: string };

/** The worker's protocol: the page sends `start`/`stop`, the worker answers with BeatReports. */
export type BeatCommand = { kind: 'start'; base: string; headers: Record<string, string>; intervalMs: number } | { kind: 'stop' };

/** Smallest beat period: a server that asks for less is not obeyed below this. */
export const MIN_INTERVAL_MS = 200;

type Timers = { set: (f: () => void, ms: number) => unknown; clear: (id: unknown) => void };
const realTimers: Timers = {
  set: (f, ms) => setInterval(f, ms),
  clear: (id) => clearInterval(id as ReturnType<typeof setInterval>),
};

/** Beat `client.heartbeat()` at once (the first beat must not wait a period after the lease
 *  was taken: a slow page then lost control seconds after taking it, issue 23.1), then every
 *  `intervalMs`, until the returned stop is called or a 409. */
export function beatLoop(client: Pick<ApiClient, 'heartbeat'>, intervalMs: number, report: (r: BeatReport) => void, timers: Timers = realTimers): () => void {
  let stopped = false;
  const beat = () => {
    client.heartbeat().catch((e: unknown) => {
      if (stopped) return;
      if (e instanceof ApiError && e.status === 409) {
        stop();
        report({ kind: 'lost', message: e.message });
      } else report({ kind: 'failed', status: e instanceof ApiError ? e.status : 0, message: (e as Error)?.message ?? String(e) });
    });
  };
  const id = timers.set(beat, Math.max(MIN_INTERVAL_MS, intervalMs));
  beat();
  const stop = () => {
    if (stopped) return;
    stopped = true;
    timers.clear(id);
  };
  return stop;
}

/** The worker's side: one loop at a time, restarted on every `start` (a new lease, new headers). */
export function serveBeats(post: (r: BeatReport) => void, fetchImpl?: (input: string, init?: RequestInit) => Promise<Response>): (cmd: BeatCommand) => void {
  let stop: (() => void) | null = null;
  return (cmd) => {
    stop?.();
    stop = null;
    if (cmd.kind === 'start') {
      const headers = { ...cmd.headers };
      stop = beatLoop(new ApiClient(cmd.base, fetchImpl, () => headers), cmd.intervalMs, post);
    }
  };
}

export interface Heartbeat {
  /** Beat with these headers (the token and this page's lease) every `intervalMs`. */
  start(headers: Record<string, string>, intervalMs: number): void;
  stop(): void;
  /** true when the beat runs in a Web Worker */
  readonly inWorker: boolean;
}

/** The page's heartbeat, in a worker if it can be made. `base` must be absolute (a worker
 *  resolves relative URLs against its own script); `report` gets every 409 and failure. */
export function createHeartbeat(base: string, report: (r: BeatReport) => void, makeWorker: () => Worker | null = defaultWorker): Heartbeat {
  let worker: Worker | null = null;
  try {
    worker = makeWorker();
  } catch {
    worker = null;
  }
  if (worker) {
    const w = worker;
    w.onmessage = (ev: MessageEvent<BeatReport>) => report(ev.data);
    return {
      start: (headers, intervalMs) => w.postMessage({ kind: 'start', base, headers, intervalMs } satisfies BeatCommand),
      stop: () => w.postMessage({ kind: 'stop' } satisfies BeatCommand),
      inWorker: true,
    };
  }
  const serve = serveBeats(report);
  return {
    start: (headers, intervalMs) => serve({ kind: 'start', base, headers, intervalMs }),
    stop: () => serve({ kind: 'stop' }),
    inWorker: false,
  };
}

function defaultWorker(): Worker | null {
  if (typeof Worker === 'undefined') return null;
  return new Worker(new URL('./heartbeat.worker.ts', import.meta.url), { type: 'module', name: 'uvms-heartbeat' });
}
