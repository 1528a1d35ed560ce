import { defineConfig } from 'vitest/config';

// Browser tests: headless Debian chromium (playwright-core) against a real backend that the
// tests start themselves (one per file). Long timeouts: CI is a loaded 2-core machine.
// e2e/setup.ts runs first: it fails the run when chromium is required and missing.
//
// Two files at a time: each file has its own backend (a free port, its own recordings and
// campaigns folders) and its own chromium profile, so files share nothing but the built
// dashboard. Most of a file's time is spent waiting for sim time to pass and for pages to
// show it (`time npm run e2e` shows user+sys well under half the wall time), so two files
// overlap their waits on 2 cores. Vitest starts the largest file first (on a fresh clone, by
// size: dashboard, then replay; later runs by their cached durations), which keeps the two
// workers' shares even. The recorded sessions' tests are two files for that reason: replay
// (the replay and its 3D view, an admin deleting the session it replays; the longest after
// dashboard) and recordings (the recording switch, markers, downloads; no 3D view), which
// run on the two workers side by side rather than one after the other in one file.
// UVMS_E2E_WORKERS=1 runs them one after another. `npm run e2e` runs e2e/loads.e2e.ts alone,
// after the others: its CPU hog starves whatever runs beside it. The 3D-view files (view,
// replay) run side by side since the harness caps the 3D view's frame rate (e2e/harness.ts
// `throttleFramesInFrames`): uncapped, chromium's software WebGL (its GPU process at nice -8
// as root) failed both on a slow day's clean clone.
const workers = Math.max(1, Number(process.env.UVMS_E2E_WORKERS ?? 2) || 1);

export default defineConfig({
  test: {
    include: ['e2e/**/*.e2e.ts'],
    globalSetup: ['e2e/setup.ts'],
    environment: 'node',
    testTimeout: 180_000,
    hookTimeout: 180_000,
    fileParallelism: workers > 1,
    maxWorkers: workers,
    reporters: ['default'],
  },
});
