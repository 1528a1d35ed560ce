// @vitest-environment happy-dom
// Tuning runs in the Campaigns view against a fake server: the fronts drawn per controller from
// GET /api/tunings/{id}, and Apply sending the point's gains file as the gains command after a
// confirmation (nothing sent when cancelled or when the file is not the full vehicle's).
import { beforeEach, describe, expect, it } from 'vitest';
import { frontsSvg, tuningsPart, type TuningDetail } from '../src/panels/tunings';
import { context, settle } from './helpers';

const front = (controller: string, channel: string, pts: [number, number, number, boolean][]) => ({
  controller, scenario: 'pool-depth', channel, objectives: ['depth_error_rms_m', 'thrust_variation_N'] as [string, string],
  trials: 8, failed: 1, feasible: 6, seeds: [0, 1],
  front: pts.map(([trial, error, effort, knee]) => ({ trial, error, effort, knee, gains_file: `${controller}-t${trial}.json` })),
}); // prettier-ignore
const tuning: TuningDetail = {
  id: 'tune-pool',
  controllers: ['pid', 'ndo-asmc'],
  figure: true,
  fronts: [front('pid', 'depth', [[3, 0.02, 1.5, true], [5, 0.01, 3.0, false]]), front('ndo-asmc', 'depth', [[2, 0.004, 2.0, true]])],
};
const gainsDoc = { scenario: 'pool-depth', kind: 'uvms', controller: 'pid', channel: 'depth', trial: 5, role: 'pareto', objectives: {}, gains: { pid_omega: 1.9 } };
const routes = (doc: unknown = gainsDoc) => ({
  'GET /api/tunings': { body: { dir: '/out', tunings: [{ id: 'tune-pool', controllers: ['pid', 'ndo-asmc'] }] } },
  'GET /api/tunings/tune-pool': { body: tuning },
  'GET /api/tunings/tune-pool/gains/pid-t5.json': { body: doc },
  'GET /api/controllers': { body: { compare: false, plants: {}, channels: { depth: { mode: 'pid', gains: {} }, heading: { mode: 'pid', gains: {} } } } },
});

beforeEach(() => {
  document.body.innerHTML = '';
});

describe('tuning runs', () => {
  it('draws every front point in its controller, the knee larger', () => {
    const svg = frontsSvg(tuning);
    const dots = [...svg.querySelectorAll('circle')];
    expect(dots.map((d) => `${d.getAttribute('data-controller')}:${d.getAttribute('data-trial')}`)).toEqual(['pid:3', 'pid:5', 'ndo-asmc:2']);
    expect(dots.filter((d) => d.getAttribute('r') === '6').map((d) => d.getAttribute('data-trial'))).toEqual(['3', '2']);
    // more effort is further right; less error is lower (larger y)
    const [a, b] = dots;
    expect(Number(b.getAttribute('cx'))).toBeGreaterThan(Number(a.getAttribute('cx')));
    expect(Number(b.getAttribute('cy'))).toBeGreaterThan(Number(a.getAttribute('cy')));
    expect(svg.textContent).toContain('thrust_variation_N');
  });

  it('lists the runs, opens one and applies a point through the gains command', async () => {
    const t = context(undefined, routes());
    const detail = document.createElement('div');
    const slot = document.createElement('div');
    const part = tuningsPart(t.ctx, detail, slot, () => undefined);
    document.body.append(part.el, detail);
    await part.refresh();
    document.querySelector<HTMLElement>('[data-tuning="tune-pool"]')!.click();
    await settle();
    expect(detail.querySelector('[data-testid=tuning-front-pid]')!.textContent).toContain('3 ★');
    detail.querySelector<HTMLElement>('[data-testid=tuning-apply-pid-5]')!.click();
    await settle();
    document.querySelector<HTMLElement>('[data-testid="confirm-ok"]')!.click();
    await settle();
    expect(t.calls).toContainEqual({ method: 'PUT', path: '/api/controllers/depth/gains', body: { pid_omega: 1.9 } });
  });

  it('sends nothing when cancelled or when the file is not for the full vehicle', async () => {
    const t = context(undefined, routes({ ...gainsDoc, kind: 'reduced' }));
    const detail = document.createElement('div');
    const slot = document.createElement('div');
    const part = tuningsPart(t.ctx, detail, slot, () => undefined);
    document.body.append(detail, slot);
    const f = tuning.fronts[0];
    const cancelled = part.apply('tune-pool', f, f.front[1]);
    await settle();
    document.querySelector<HTMLElement>('[data-testid="confirm-cancel"]')!.click();
    expect(await cancelled).toBe(false);
    const refused = part.apply('tune-pool', f, f.front[1]);
    await settle();
    document.querySelector<HTMLElement>('[data-testid="confirm-ok"]')!.click();
    expect(await refused).toBe(false);
    expect(slot.textContent).toContain('tuned on a reduced scenario');
    expect(t.calls.some((c) => c.method === 'PUT')).toBe(false);
  });
});
