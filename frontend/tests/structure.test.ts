// The dashboard's shape (issue 9): main.ts is wiring, and the page's mutable state lives in the
// store, not in module-level variables.
import { describe, expect, it } from 'vitest';

const SOURCES = import.meta.glob<string>(['../src/**/*.ts', '!../src/**/*.d.ts'], { query: '?raw', import: 'default', eager: true });

describe('dashboard structure', () => {
  it('reads the sources', () => {
    expect(Object.keys(SOURCES)).toContain('../src/main.ts');
    expect(Object.keys(SOURCES).length).toBeGreaterThan(20);
  });
  it('main.ts is wiring of under 150 lines', () => {
    expect(SOURCES['../src/main.ts'].split('\n').length).toBeLessThan(150);
  });
  it('no module-level mutable variables (the page state is in the store)', () => {
    const found: string[] = [];
    for (const [file, text] of Object.entries(SOURCES))
      text.split('\n').forEach((line, i) => {
        if (/^(export )?(let|var) /.test(line)) found.push(`${file}:${i + 1}: ${line.trim()}`);
      });
    expect(found).toEqual([]);
  });
});
