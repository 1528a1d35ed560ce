// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true, "disableJavaScriptFileLoading": true, "disableCSSFileLoading": true}}
// The campaigns view against a fake server: the list with status and progress, a campaign's
// summary tables and figures, start (the body sent, the server's refusal shown) and stop.
import { beforeEach, describe, expect, it, vi } from 'vitest';
import { campaignsView, progressText, sig, type CampaignDetail, type CampaignInfo } from '../src/panels/campaigns';
import { context, settle } from './helpers';

const $ = <T extends HTMLElement = HTMLElement>(sel: string) => document.querySelector<T>(sel)!;
const $$ = (sel: string) => [...document.querySelectorAll<HTMLElement>(sel)];

const info = (over: Partial<CampaignInfo>): CampaignInfo => ({
  id: 'paper-claims', campaign: 'paper-claims', campaign_id: 'b4bafc38901a', status: 'finished', stopping: false,
  planned: 4, done: 4, in_progress: 0, failed: 0, lost: 0, started: '2026-12-15T02:00:00+00:00', finished: '2026-12-15T02:01:00+00:00', reason: null, ...over,
}); // prettier-ignore
const stats = (mean: number) => ({ n: 2, missing: 0, mean, median: mean, p5: mean * 0.8, p95: mean * 1.2, ci95: [mean * 0.9, mean * 1.1] });
const detail = (over: Partial<CampaignDetail> = {}): CampaignDetail => ({
  ...info({}),
  figures: ['paper-claims.png', 'paper-max_abs_depth_error_window_m.png'],
  summary: {
    campaign: 'paper-claims', campaign_id: 'b4bafc38901a', description: 'paper scenario over seeds',
    runs: { planned: 4, done: 4, ok: 4, failed: 0 },
    groups: [
      { scenario: 'paper', grid: 0, point: {}, controller: 'asmc', n: 2, metrics: { max_abs_depth_error_window_m: stats(0.237) } },
      { scenario: 'paper', grid: 0, point: {}, controller: 'ndo-asmc', n: 2, metrics: { max_abs_depth_error_window_m: stats(0.0412) } },
    ],
    claims: [{ scenario: 'paper', grid: 0, point: {}, claim: 'ndo_window_error_at_most_third_of_asmc', n: 2, holds: 2, fraction: 1, ci95: [0.342, 1] }],
    comparisons: [], failures: [],
  },
  ...over,
}); // prettier-ignore
const shipped = {
  campaigns: [
    { name: 'paper-claims', description: 'the paper scenario', scenarios: ['paper'], controllers: ['asmc', 'ndo-asmc'], seeds: 200 },
    { name: 'pool', description: 'the pool', scenarios: ['pool-depth'], controllers: ['pid', 'asmc', 'ndo-asmc'], seeds: 50 },
  ],
  workers: 1,
};

beforeEach(() => {
  document.body.innerHTML = '';
});

function setup(routes: Record<string, unknown> = {}) {
  const server = {
    list: { dir: '/srv/out/campaigns', campaigns: [info({}), info({ id: 'pool', campaign: 'pool', status: 'running', planned: 6, done: 2, failed: 1, finished: null })] },
  };
  const t = context(undefined, {
    'GET /api/campaigns': () => ({ body: server.list }),
    'GET /api/campaigns/shipped': { body: shipped },
    'GET /api/campaigns/paper-claims': { body: detail() },
    'GET /api/campaigns/pool': { body: detail({ ...info({ id: 'pool', status: 'running', planned: 6, done: 2 }), summary: null, figures: [] }) },
    ...routes,
  });
  const bar = document.createElement('header');
  document.body.append(bar);
  const v = campaignsView(t.ctx, 60_000);
  v.mount(bar);
  return { ...t, v, server };
}

describe('campaigns view', () => {
  it('says how confident it is: paired comparisons, win counts with Wilson intervals, the run’s own seed count', async () => {
    const yesNo = { n: 8, missing: 0, mean: 1, median: 1, p5: 1, p95: 1, ci95: [1, 1], holds: 8, wilson95: [0.6756, 1] };
    const summary = {
      ...detail().summary!,
      description: 'paper scenario — 8 seeds (0-7) × 1 scenario × 2 controllers = 16 runs',
      design: { seeds: 8, seed_min: 0, seed_max: 7, scenarios: ['paper'], controllers: ['asmc', 'ndo-asmc'], grid_points: 1, runs: 16, text: '8 seeds (0-7) × 1 scenario × 2 controllers = 16 runs' },
      groups: detail().summary!.groups.map((g) => ({ ...g, n: 8, metrics: { ...g.metrics, settled: yesNo } })),
      comparisons: [{ scenario: 'paper', grid: 0, a: 'asmc', b: 'ndo-asmc', metric: 'max_abs_depth_error_window_m', n: 8, median_diff: 0.19, median_diff_ci95: [0.15, 0.22], a_lower: 0, b_lower: 8, a_lower_ci95: [0, 0.3244], fraction_a_lower: 0, p_value: 0.0078125 }],
    }; // prettier-ignore
    const { v } = setup({ 'GET /api/campaigns/paper-claims': { body: detail({ summary }) } });
    await v.open();
    $('.camp-open[data-id="paper-claims"]').click();
    await settle();
    expect($('[data-testid="campaign-description"]').textContent).toContain('8 seeds (0-7)');
    const rows = $$('[data-testid="campaign-comparisons"] tbody tr').map((r) => [...r.children].map((c) => c.textContent));
    expect(rows).toEqual([['paper', 'max_abs_depth_error_window_m', 'asmc vs ndo-asmc', '8', '0.19 [0.15, 0.22]', '0 of 8 (95 % Wilson 0–0.324)', '8', '0.00781']]);
    expect($('[data-testid="campaign-comparisons"] tbody tr').classList.contains('significant')).toBe(true);
    // a yes/no metric: 8/8 seeds with its Wilson interval, not a bootstrap "[1, 1]"
    const settled = $$('[data-testid="campaign-summary"] tbody tr').find((r) => r.children[1].textContent === 'settled')!;
    expect(settled.children[2].textContent).toBe('8/8 seeds · Wilson [0.676, 1]');
    expect(settled.textContent).not.toContain('[1, 1]');
  });

  it('a summary from before designs says how many seeds its groups hold', async () => {
    const old = { ...detail().summary!, description: 'paper scenario, 200 seeds of disturbance phase' };
    const { v } = setup({ 'GET /api/campaigns/paper-claims': { body: detail({ summary: old }) } });
    await v.open();
    $('.camp-open[data-id="paper-claims"]').click();
    await settle();
    expect($('[data-testid="campaign-description"]').textContent).toContain('(2 seeds per controller in this summary)');
  });

  it('formats numbers and progress', () => {
    expect(sig(0.23734539)).toBe('0.237');
    expect(sig(12345.6)).toBe('1.23e+4');
    expect(sig(null)).toBe('—');
    expect(sig(NaN)).toBe('—');
    expect(progressText(info({ planned: null, done: 3, failed: 1 }))).toBe('3/? runs, 1 failed');
    expect(progressText(info({ status: 'running', planned: 300, done: 25, in_progress: 37.46, finished: null }))).toBe('25/300 runs (+37.5 running)');
    expect(progressText(info({ status: 'finished', planned: 300, done: 300, in_progress: 12 }))).toBe('300/300 runs');
  });

  it('opens from the top bar as an overlay and lists the campaigns with status and progress', async () => {
    const { v, calls } = setup();
    expect(v.el.hidden).toBe(true);
    expect(calls).toHaveLength(0); // nothing is polled while closed
    $('[data-testid="open-campaigns"]').click();
    await settle();
    expect(v.el.hidden).toBe(false);
    expect($('#campaigns-dir').textContent).toBe('/srv/out/campaigns');
    const rows = $$('[data-testid="campaign-list"] tr');
    expect(rows.map((r) => [r.dataset.campaign, r.dataset.status])).toEqual([['paper-claims', 'finished'], ['pool', 'running']]);
    expect(rows[1].querySelector('.camp-progress')!.textContent).toBe('2/6 runs, 1 failed');
    expect(rows[0].querySelector('[data-testid^="campaign-stop"]')).toBeNull();
    expect(rows[1].querySelector('[data-testid="campaign-stop-pool"]')).not.toBeNull();
    // the form offers the shipped campaigns, the seeds field shows the file's count
    expect($$('#camp-name option').map((o) => o.textContent)).toEqual(['paper-claims', 'pool']);
    expect($<HTMLInputElement>('#camp-seeds').placeholder).toBe('200');
    document.dispatchEvent(new KeyboardEvent('keydown', { key: 'Escape' }));
    expect(v.el.hidden).toBe(true);
  });

  it('shows a campaign’s claims, its metrics per controller and its figures', async () => {
    const { v } = setup();
    await v.open();
    $('.camp-open[data-id="paper-claims"]').click();
    await settle();
    const claims = $$('[data-testid="campaign-claims"] tbody tr').map((r) => [...r.children].map((c) => c.textContent));
    expect(claims).toEqual([['paper', 'ndo_window_error_at_most_third_of_asmc', '2/2', '1', '0.342–1']]);
    const claimHead = $$('[data-testid="campaign-claims"] th').map((c) => c.textContent);
    expect(claimHead).toEqual(['scenario', 'claim', 'holds', 'fraction', '95 % CI (Wilson)']);
    const head = $$('[data-testid="campaign-summary"] th').map((c) => c.textContent);
    expect(head).toEqual(['scenario', 'metric', 'asmc: mean [95 % CI] · median', 'ndo-asmc: mean [95 % CI] · median']);
    const cells = [...$('[data-testid="campaign-summary"] tbody tr').children].map((c) => c.textContent);
    expect(cells).toEqual(['paper', 'max_abs_depth_error_window_m', '0.237 [0.213, 0.261] · med 0.237', '0.0412 [0.0371, 0.0453] · med 0.0412']);
    const imgs = $$('[data-testid="campaign-figures"] img').map((i) => i.getAttribute('src'));
    expect(imgs).toEqual(['/api/campaigns/paper-claims/figures/paper-claims.png', '/api/campaigns/paper-claims/figures/paper-max_abs_depth_error_window_m.png']);
    // a running one has no summary yet
    $('.camp-open[data-id="pool"]').click();
    await settle();
    expect($('[data-testid="campaign-detail"]').dataset.status).toBe('running');
    expect($('[data-testid="campaign-detail"]').textContent).toContain('appear when it finishes');
    expect(document.querySelector('[data-testid="campaign-summary"]')).toBeNull();
  });

  it('starts a shipped campaign with the seeds and id given and opens it', async () => {
    const started = info({ id: 'quick', status: 'running', planned: 2, done: 0, finished: null });
    const post = vi.fn(() => ({ body: started }));
    const { v, calls, server } = setup({
      'POST /api/campaigns': post,
      'GET /api/campaigns/quick': { body: detail({ ...started, summary: null, figures: [] }) },
    });
    await v.open();
    server.list = { ...server.list, campaigns: [...server.list.campaigns, started] };
    $<HTMLSelectElement>('#camp-name').value = 'paper-claims';
    $<HTMLInputElement>('#camp-seeds').value = '1';
    $<HTMLInputElement>('#camp-id').value = ' quick ';
    $<HTMLFormElement>('[data-testid="campaign-form"]').dispatchEvent(new Event('submit', { cancelable: true }));
    await settle();
    expect(calls.find((c) => c.method === 'POST')?.body).toEqual({ name: 'paper-claims', seeds: 1, id: 'quick' });
    expect($('[data-testid="campaign-detail"]').dataset.id).toBe('quick');
    expect($('tr[data-campaign="quick"]').classList.contains('selected')).toBe(true);
  });

  it('shows the server’s refusal next to the form', async () => {
    const { v, alerts } = setup({
      'POST /api/campaigns': { status: 409, body: { ok: false, error: 'conflict', message: "campaign 'pool' is running; at most 1 at a time (stop it first)", detail: null } },
    });
    await v.open();
    $<HTMLFormElement>('[data-testid="campaign-form"]').dispatchEvent(new Event('submit', { cancelable: true }));
    await settle();
    expect($('[data-error-for="campaigns"]').textContent).toContain('at most 1 at a time');
    expect(alerts.history.some((a) => a.message.includes('at most 1 at a time'))).toBe(true);
  });

  it('stops a running campaign and refreshes the list', async () => {
    const { v, calls, server } = setup({
      'POST /api/campaigns/pool/stop': () => {
        server.list = { ...server.list, campaigns: [server.list.campaigns[0], { ...server.list.campaigns[1], status: 'stopped' }] };
        return { body: server.list.campaigns[1] };
      },
    });
    await v.open();
    $('[data-testid="campaign-stop-pool"]').click();
    await settle();
    expect(calls.some((c) => c.method === 'POST' && c.path === '/api/campaigns/pool/stop')).toBe(true);
    expect($('tr[data-campaign="pool"]').dataset.status).toBe('stopped');
    expect(document.querySelector('[data-testid="campaign-stop-pool"]')).toBeNull();
  });
});
