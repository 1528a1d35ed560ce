// Campaigns view: the campaigns of the server's campaigns directory (GET /api/campaigns) with
// their status and progress; one opened shows its summary (per scenario × controller: mean,
// bootstrap 95 % CI and median of every metric; the fraction of seeds on which each of the
// paper's claims holds) and its figures; a form starts a shipped campaign, a button stops a
// running one. An overlay over the dashboard, opened from a button in the top bar, so the live
// layout underneath is untouched; it polls the server only while it is open. Below the
// campaigns, the tuning runs (tunings.ts): their Pareto fronts, and a point's gains applied.

import type { Reply } from '../api';
import type { components } from '../api/schema';
import { errorSlot, h, setText } from '../dom';
import { KeyedList } from '../keyed';
import type { PanelContext } from './context';
import { overlay, type OverlayView } from '../overlay';
import { tuningsPart } from './tunings';
import './campaigns.css';

type List = Reply<'/api/campaigns', 'get'>;
export type CampaignInfo = List['campaigns'][number];
export type CampaignDetail = Reply<'/api/campaigns/{id}', 'get'>;
type Shipped = Reply<'/api/campaigns/shipped', 'get'>;
type Summary = NonNullable<CampaignDetail['summary']>;

export type CampaignsView = OverlayView;

/** A number with 3 significant digits ("—" when missing). */
export function sig(v: number | null | undefined): string {
  if (v === null || v === undefined || !Number.isFinite(v)) return '—';
  if (v === 0) return '0';
  const a = Math.abs(v);
  return a >= 1e4 || a < 1e-3 ? v.toExponential(2) : String(Number(v.toPrecision(3)));
}

export function progressText(c: CampaignInfo): string {
  const planned = c.planned ?? '?';
  const failed = c.failed ? `, ${c.failed} failed` : '';
  const lost = c.lost ? `, ${c.lost} tasks lost` : '';
  const part = c.status === 'running' && c.in_progress ? ` (+${c.in_progress.toFixed(1)} running)` : '';
  return `${c.done}/${planned} runs${part}${failed}${lost}`;
}

function statusPill(c: CampaignInfo): HTMLElement {
  const label = c.stopping ? 'stopping' : c.status;
  return h('span', { class: `pill camp-status camp-${c.status}`, 'data-status': c.status }, label);
}

function figureUrl(id: string, name: string): string {
  return `/api/campaigns/${encodeURIComponent(id)}/figures/${encodeURIComponent(name)}`;
}

/** The claims table: fraction of seeds on which each claim holds, with its Wilson 95 % interval. */
function claimsTable(s: Summary): HTMLElement {
  const body = h('tbody');
  for (const c of s.claims) {
    const [lo, hi] = c.ci95;
    body.append(
      h('tr', {}, h('td', {}, c.scenario), h('td', {}, c.claim), h('td', { class: 'num' }, `${c.holds}/${c.n}`),
        h('td', { class: 'num' }, sig(c.fraction)), h('td', { class: 'num' }, `${sig(lo)}–${sig(hi)}`)),
    ); // prettier-ignore
  }
  return h(
    'table',
    { class: 'camp-table', 'data-testid': 'campaign-claims' },
    h('thead', {}, h('tr', {}, h('th', {}, 'scenario'), h('th', {}, 'claim'), h('th', {}, 'holds'), h('th', {}, 'fraction'), h('th', {}, '95 % CI (Wilson)'))),
    body,
  );
}

type Metric = Summary['groups'][number]['metrics'][string];
type Comparison = Summary['comparisons'][number];

/** "k of n seeds (Wilson lo–hi)": a count with its interval, never a bare "1-1". */
export function countText(k: number, n: number, ci: (number | null)[] | null | undefined): string {
  const [lo, hi] = ci ?? [];
  return `${k} of ${n} (95 % Wilson ${sig(lo)}–${sig(hi)})`;
}

/** A metric's cell: mean [bootstrap 95 % CI] · median; a yes/no metric (0 or 1 per seed): how
 *  many seeds gave 1, with the Wilson interval (a bootstrap of 8 ones reads "[1, 1]"). */
function metricCell(d: Metric): HTMLElement {
  const title = `n = ${d.n}; 5–95 %: ${sig(d.p5)}–${sig(d.p95)}`;
  if (typeof d.holds === 'number' && d.wilson95)
    return h('td', { class: 'num', title, 'data-kind': 'count' }, h('strong', {}, `${d.holds}/${d.n}`), h('span', { class: 'muted' }, ` seeds · Wilson [${sig(d.wilson95[0])}, ${sig(d.wilson95[1])}]`));
  return h('td', { class: 'num', title }, h('strong', {}, sig(d.mean)), h('span', { class: 'muted' }, ` [${sig(d.ci95?.[0])}, ${sig(d.ci95?.[1])}] · med ${sig(d.median)}`));
}

/** Paired comparisons (same seeds): pairs, median a − b with its bootstrap 95 % CI, on how many
 *  seeds each was lower (Wilson interval), Wilcoxon p. */
function comparisonsTable(s: Summary): HTMLElement {
  const body = h('tbody');
  for (const c of s.comparisons as Comparison[]) {
    const ci = c.median_diff_ci95;
    const p = c.p_value;
    const wins = typeof c.a_lower === 'number' ? countText(c.a_lower, c.n, c.a_lower_ci95) : `${sig(c.fraction_a_lower)} of pairs`;
    const winsB = typeof c.b_lower === 'number' ? `${c.b_lower}` : '—';
    body.append(
      h('tr', { 'data-a': c.a, 'data-b': c.b, 'data-metric': c.metric, class: typeof p === 'number' && p < 0.05 ? 'significant' : '' },
        h('td', {}, c.scenario), h('td', {}, c.metric), h('td', {}, `${c.a} vs ${c.b}`), h('td', { class: 'num' }, String(c.n)),
        h('td', { class: 'num' }, sig(c.median_diff), h('span', { class: 'muted' }, ci ? ` [${sig(ci[0])}, ${sig(ci[1])}]` : '')),
        h('td', { class: 'num' }, wins), h('td', { class: 'num' }, winsB), h('td', { class: 'num' }, sig(p))),
    ); // prettier-ignore
  }
  return h(
    'table',
    { class: 'camp-table', 'data-testid': 'campaign-comparisons' },
    h('thead', {}, h('tr', {}, h('th', {}, 'scenario'), h('th', {}, 'metric'), h('th', {}, 'a vs b'), h('th', {}, 'pairs'), h('th', {}, 'median a − b [95 % CI]'), h('th', {}, 'a lower on'), h('th', {}, 'b lower on'), h('th', {}, 'Wilcoxon p'))),
    body,
  );
}

/** Per scenario (and grid point) × metric, one column per controller: mean, its 95 % CI, median. */
function metricsTable(s: Summary): HTMLElement {
  const controllers = [...new Set(s.groups.map((g) => g.controller))];
  const cells = new Map<string, Summary['groups']>();
  for (const g of s.groups) {
    const key = `${g.scenario}\u0000${g.grid}`;
    cells.set(key, [...(cells.get(key) ?? []), g]);
  }
  const body = h('tbody');
  for (const groups of cells.values()) {
    const metrics = [...new Set(groups.flatMap((g) => Object.keys(g.metrics)))];
    const point = Object.entries(groups[0].point ?? {}).map(([k, v]) => `${k} = ${String(v)}`).join(', ');
    for (const m of metrics) {
      const row = h('tr', {}, h('td', {}, groups[0].scenario + (point ? ` (${point})` : '')), h('td', {}, m));
      for (const ctl of controllers) {
        const d = groups.find((g) => g.controller === ctl)?.metrics[m];
        row.append(d ? metricCell(d) : h('td', { class: 'num muted' }, '—'));
      }
      body.append(row);
    }
  }
  return h(
    'table',
    { class: 'camp-table', 'data-testid': 'campaign-summary' },
    h('thead', {}, h('tr', {}, h('th', {}, 'scenario'), h('th', {}, 'metric'), ...controllers.map((c) => h('th', {}, `${c}: mean [95 % CI] · median`)))),
    body,
  );
}

export function campaignsView(ctx: Pick<PanelContext, 'api' | 'run'>, pollMs = 2000): CampaignsView {
  const { api, run } = ctx;
  const button = h('button', { class: 'btn small', id: 'btn-campaigns', 'data-testid': 'open-campaigns', title: 'Monte Carlo campaigns: results and runs' }, 'Campaigns');
  const list = h('tbody', { 'data-testid': 'campaign-list' });
  const dirLabel = h('div', { class: 'hint', id: 'campaigns-dir' });
  const selName = h('select', { id: 'camp-name', 'data-testid': 'campaign-name' });
  const inSeeds = h('input', { id: 'camp-seeds', 'data-testid': 'campaign-seeds', type: 'number', min: 1, step: 1, placeholder: 'file', style: 'width: 6em' });
  const inId = h('input', { id: 'camp-id', 'data-testid': 'campaign-id', type: 'text', placeholder: 'default: name', style: 'width: 10em' });
  const btnStart = h('button', { class: 'btn primary', 'data-testid': 'campaign-start' }, 'Start');
  const startHint = h('div', { class: 'hint' });
  const slot = errorSlot('campaigns');
  const detail = h('div', { class: 'camp-detail', 'data-testid': 'campaign-detail' }, h('p', { class: 'muted' }, 'Open a campaign to see its summary and figures.'));
  const btnClose = h('button', { class: 'btn', 'data-testid': 'close-campaigns', title: 'Esc' }, 'Close');
  const el = h(
    'section',
    { class: 'campaigns-view', id: 'campaigns-view', role: 'dialog', 'aria-label': 'Campaigns', hidden: true },
    h('header', { class: 'camp-head' }, h('h2', {}, 'Campaigns'), dirLabel, btnClose),
    h(
      'div',
      { class: 'camp-body' },
      h(
        'div',
        { class: 'camp-side' },
        h('table', { class: 'camp-table camp-list' }, h('thead', {}, h('tr', {}, h('th', {}, 'id'), h('th', {}, 'status'), h('th', {}, 'progress'), h('th', {}, ''))), list),
        h('form', { class: 'camp-form', 'data-testid': 'campaign-form' },
          h('h3', {}, 'Start a shipped campaign'),
          h('div', { class: 'row' }, h('label', { for: 'camp-name' }, 'campaign'), selName),
          h('div', { class: 'row' }, h('label', { for: 'camp-seeds' }, 'seeds'), inSeeds, h('label', { for: 'camp-id' }, 'id'), inId),
          h('div', { class: 'row' }, btnStart), startHint, slot), // prettier-ignore
      ),
      detail,
    ),
  );
  const form = el.querySelector('form') as HTMLFormElement;
  const tunings = tuningsPart(ctx, detail, slot, () => {
    view.selected = ''; // the detail pane is the tuning run's now: no campaign reloads into it
    for (const tr of list.querySelectorAll('tr')) tr.classList.remove('selected');
  });
  el.querySelector('.camp-side')!.append(tunings.el);
  // the view's own state (not the live page's): what the list and the opened campaign showed
  const view = { selected: '', shown: '', shipped: [] as Shipped['campaigns'], infos: [] as CampaignInfo[] };

  const stop = (id: string, btn: HTMLElement) => run(slot, `stop campaign ${id}`, () => api.call('post', '/api/campaigns/{id}/stop', undefined, { id }), btn).then(() => refresh());

  const rows = new KeyedList<CampaignInfo>(list, {
    key: (c) => c.id,
    empty: () => h('tr', {}, h('td', { colspan: 4, class: 'muted' }, 'No campaigns in this folder yet.')),
    render: (c) => {
      const open = h('button', { class: 'btn small camp-open', 'data-id': c.id, title: c.campaign ?? '' }, c.id);
      open.addEventListener('click', () => void select(c.id));
      const stopBtn = h('button', { class: 'btn small danger', 'data-testid': `campaign-stop-${c.id}`, disabled: c.status !== 'running' || c.stopping }, 'Stop');
      stopBtn.addEventListener('click', () => void stop(c.id, stopBtn));
      const bar = h('progress', { max: Math.max(1, c.planned ?? 1), value: c.done + (c.status === 'running' ? c.in_progress : 0) });
      return h('tr', { 'data-campaign': c.id, 'data-status': c.status, class: c.id === view.selected ? 'selected' : '' },
          h('td', {}, open), h('td', {}, statusPill(c)), h('td', {}, bar, ' ', h('span', { class: 'camp-progress' }, progressText(c))),
          h('td', {}, c.status === 'running' ? stopBtn : '')); // prettier-ignore
    },
  });

  function renderList(l: List): void {
    view.infos = l.campaigns;
    setText(dirLabel, l.dir);
    rows.update(l.campaigns); // in place: buttons stay under the pointer between polls
  }

  function renderDetail(d: CampaignDetail): void {
    detail.textContent = '';
    detail.dataset.id = d.id;
    detail.dataset.status = d.status;
    const s = d.summary;
    detail.append(
      h('header', { class: 'row spread' }, h('h3', {}, `${d.id}`, h('span', { class: 'muted' }, ` ${d.campaign ?? ''} ${d.campaign_id ?? ''}`)), statusPill(d)),
      h('div', { class: 'hint' }, `${progressText(d)}${d.started ? ` · started ${d.started}` : ''}${d.finished ? ` · ended ${d.finished}` : ''}`),
    );
    if (d.reason) detail.append(h('div', { class: 'cmd-error visible' }, d.reason));
    if (!s) {
      detail.append(h('p', { class: 'muted' }, d.status === 'running' ? 'Running: the summary and figures appear when it finishes.' : 'No summary: the campaign did not finish (start it again to resume).'));
      return;
    }
    // the run's own design (its seeds, scenarios, controllers) is in its description; a summary
    // from before designs says how many seeds its groups hold instead
    const seeds = s.design ? '' : ` (${Math.max(0, ...s.groups.map((g) => g.n))} seeds per controller in this summary)`;
    detail.append(h('p', { 'data-testid': 'campaign-description' }, s.description + seeds, h('span', { class: 'muted' }, ` — ${s.runs.ok ?? 0} runs ok, ${s.runs.failed ?? 0} failed of ${s.runs.planned ?? '?'}`)));
    if (s.claims.length) detail.append(h('h4', {}, 'The paper’s claims: fraction of seeds on which each holds'), claimsTable(s));
    detail.append(h('h4', {}, 'Metrics per scenario and controller'), metricsTable(s));
    if (s.comparisons.length) detail.append(h('h4', {}, 'Paired comparisons (same seeds; Wilcoxon signed-rank)'), comparisonsTable(s));
    if (d.figures.length) {
      const figs = h('div', { class: 'camp-figures', 'data-testid': 'campaign-figures' });
      for (const f of d.figures)
        figs.append(h('figure', {}, h('a', { href: figureUrl(d.id, f), target: '_blank', rel: 'noopener' }, h('img', { src: figureUrl(d.id, f), alt: f, loading: 'lazy' })), h('figcaption', {}, f)));
      detail.append(h('h4', {}, 'Figures'), figs);
    }
  }

  async function loadDetail(id: string): Promise<void> {
    const d = await run(slot, `campaign ${id}`, () => api.call('get', '/api/campaigns/{id}', undefined, { id }));
    if (d && view.selected === id) {
      renderDetail(d);
      view.shown = `${d.status}/${d.done}`;
    }
  }

  async function select(id: string): Promise<void> {
    view.selected = id;
    view.shown = '';
    for (const tr of list.querySelectorAll('tr')) tr.classList.toggle('selected', tr.getAttribute('data-campaign') === id);
    await loadDetail(id);
  }

  async function refresh(): Promise<void> {
    const l = await run(slot, 'campaigns', () => api.call('get', '/api/campaigns'));
    void tunings.refresh();
    if (!l) return;
    renderList(l);
    const c = l.campaigns.find((x) => x.id === view.selected);
    // the opened campaign again when it moved on (runs done, status; it is `finished` once its
    // summary and figures are written)
    if (c && view.shown !== `${c.status}/${c.done}`) await loadDetail(c.id);
  }

  async function loadShipped(): Promise<void> {
    const s = await run(slot, 'shipped campaigns', () => api.call('get', '/api/campaigns/shipped'));
    if (!s) return;
    view.shipped = s.campaigns;
    const keep = selName.value;
    selName.textContent = '';
    for (const c of s.campaigns) selName.append(h('option', { value: c.name, title: c.description }, c.name));
    if (keep) selName.value = keep;
    showShipped();
    setText(startHint, `Runs as \`uvms campaign\` in a process of its own on ${s.workers} Dask worker${s.workers === 1 ? '' : 's'}; one campaign at a time. The same id resumes it.`);
  }
  function showShipped(): void {
    const c = view.shipped.find((x) => x.name === selName.value);
    inSeeds.placeholder = c ? String(c.seeds) : 'file';
    selName.title = c ? `${c.description} (${c.scenarios.join(', ')}; ${c.controllers.join(', ')})` : '';
  }
  selName.addEventListener('change', showShipped);

  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    const name = selName.value;
    if (!name) return;
    // the names come from GET /api/campaigns/shipped, the same list the schema's enum holds
    const body: components['schemas']['StartCampaignBody'] = { name: name as components['schemas']['StartCampaignBody']['name'] };
    if (inSeeds.value.trim() !== '') body.seeds = Number(inSeeds.value); // the server checks the range
    if (inId.value.trim() !== '') body.id = inId.value.trim();
    const started = await run(slot, `start campaign ${name}`, () => api.call('post', '/api/campaigns', body), btnStart);
    if (started) {
      await refresh();
      await select(started.id);
    }
  });

  const ov = overlay({ button, el, closeButton: btnClose, refresh, pollMs, onOpen: loadShipped });

  return { button, el, open: ov.open, close: ov.close, refresh, select, mount: ov.mount };
}
