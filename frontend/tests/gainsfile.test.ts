import { describe, expect, it } from 'vitest';
import { parseGainsFile } from '../src/panels/gains';

const knee = {
  scenario: 'pool-depth', kind: 'uvms', controller: 'ndo-asmc', channel: 'depth', trial: 7, role: 'knee',
  objectives: { depth_error_rms_m: 0.01, thrust_variation_N: 0.4 },
  gains: { k1: 1.2, m1: 3.0, lambda: 0.3, f2: 4.0 },
};

describe('gains files from uvms tune', () => {
  it('gives the channel and the gains to send', () => {
    const p = parseGainsFile(JSON.stringify(knee), ['depth', 'heading']);
    expect(p).toEqual({ ok: true, channel: 'depth', controller: 'ndo-asmc', gains: knee.gains });
  });
  it.each([
    ['not json', 'not JSON'],
    [JSON.stringify({ ...knee, channel: 'pitch' }), 'channel "pitch"'],
    [JSON.stringify({ ...knee, kind: 'reduced' }), 'reduced scenario'],
    [JSON.stringify({ ...knee, gains: { k1: 'fast' } }), 'k1 is not a finite number'],
    [JSON.stringify({ ...knee, gains: {} }), 'empty'],
    [JSON.stringify({ ...knee, gains: undefined }), 'no "gains"'],
  ])('refuses %s with a message naming what is wrong', (text, msg) => {
    const p = parseGainsFile(text, ['depth', 'heading']);
    expect(p.ok).toBe(false);
    if (!p.ok) expect(p.message).toContain(msg);
  });
});
