import { defineConfig } from 'vitest/config';

// Browser tests: headless Debian chromium (playwright-core) against a real backend that the
// tests start themselves (one per file). Long timeouts: CI is a loaded 2-core machine.
// e2e/setup.ts runs first: it fails the run when chromium is required and missing.
export default defineConfig({
  test: {
    include: ['e2e/**/*.e2e.ts'],
    globalSetup: ['e2e/setup.ts'],
    environment: 'node',
    testTimeout: 180_000,
    hookTimeout: 180_000,
    fileParallelism: false,
    maxWorkers: 1,
    reporters: ['default'],
  },
});
