// The dashboard's shape (issue 9): main.ts is wiring, and the page's mutable state lives in the
// store, not in module-level variables.
import { readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';

const SRC = join(__dirname, '..', 'src');
const sources = (dir: string): string[] =>
  readdirSync(dir, { withFileTypes: true }).flatMap((e) =>
    e.isDirectory() ? sources(join(dir, e.name)) : e.name.endsWith('.ts') && !e.name.endsWith('.d.ts') ? [join(dir, e.name)] : [],
  );

describe('dashboard structure', () => {
  it('main.ts is wiring of under 150 lines', () => {
    const lines = readFileSync(join(SRC, 'main.ts'), 'utf8').split('\n').length;
    expect(lines).toBeLessThan(150);
  });
  it('no module-level mutable variables (the page state is in the store)', () => {
    const found: string[] = [];
    for (const f of sources(SRC))
      readFileSync(f, 'utf8')
        .split('\n')
        .forEach((line, i) => {
          if (/^(export )?(let|var) /.test(line)) found.push(`${f.slice(SRC.length + 1)}:${i + 1}: ${line.trim()}`);
        });
    expect(found).toEqual([]);
  });
});
