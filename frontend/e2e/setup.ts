// The browser tests' global setup: run once before any file. Under `make test`
// (UVMS_E2E_REQUIRE_CHROMIUM=1) a missing chromium or a missing built dashboard fails the run
// instead of skipping every test; run alone (`npm run e2e`), the files skip without chromium and
// say why.
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { CHROMIUM, FRONTEND, HAVE_CHROMIUM } from './harness';

export default function setup(): void {
  const required = process.env.UVMS_E2E_REQUIRE_CHROMIUM === '1';
  if (!HAVE_CHROMIUM) {
    const why = `no chromium at ${CHROMIUM} (UVMS_CHROMIUM); install Debian's: apt-get install -y chromium`;
    if (required) throw new Error(`browser tests cannot run: ${why}`);
    console.warn(`\n[e2e] every browser test is SKIPPED: ${why}. \`make test\` fails instead.\n`);
    return;
  }
  if (!existsSync(join(FRONTEND, 'dist', 'index.html')))
    throw new Error('frontend/dist is missing: run `npm run build` before `npm run e2e` (make test builds it)');
}
