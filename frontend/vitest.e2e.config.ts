import { defineConfig } from 'vitest/config';

// Browser tests: headless Debian chromium (playwright-core) against a real backend that the
// tests start themselves. Long timeouts: CI is a loaded 2-core machine.
export default defineConfig({
  test: {
    include: ['e2e/**/*.e2e.ts'],
    environment: 'node',
    testTimeout: 180_000,
    hookTimeout: 180_000,
    fileParallelism: false,
    maxWorkers: 1,
    reporters: ['default'],
  },
});
