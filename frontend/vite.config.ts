import { defineConfig } from 'vitest/config';

// The backend serves frontend/dist at `/`; in `npm run dev` the API and the websocket are
// proxied to a backend on UVMS_BACKEND (default http://127.0.0.1:8000).
const backend = process.env.UVMS_BACKEND ?? 'http://127.0.0.1:8000';

export default defineConfig({
  base: './',
  build: { outDir: 'dist', emptyOutDir: true, target: 'es2022', chunkSizeWarningLimit: 800 },
  server: {
    proxy: {
      '/api': backend,
      '/healthz': backend,
      '/ws': { target: backend.replace(/^http/, 'ws'), ws: true },
    },
  },
  test: {
    include: ['tests/**/*.test.ts'],
    environment: 'node',
    // no check is about wall time; the default 5 s timed out a replay test on a loaded 2-core
    // machine (the fake server streams on timers), so a slow machine is not a failure
    testTimeout: 30_000,
  },
});
