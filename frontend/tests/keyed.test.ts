// @vitest-environment happy-dom
// @vitest-environment-options {"settings": {"disableIframePageLoading": true, "disableJavaScriptFileLoading": true, "disableCSSFileLoading": true}}
// Lists that update in place (src/keyed.ts): an unchanged row keeps its DOM node (and the button
// in it) across updates, a changed row is patched, rows are added, moved and removed by key; and
// the page's lists use it (the campaigns view and the event log against a fake server).
import { beforeEach, describe, expect, it } from 'vitest';
import { h } from '../src/dom';
import { KeyedList, patch } from '../src/keyed';
import { campaignsView, type CampaignInfo } from '../src/panels/campaigns';
import { eventLogPanel, type LoggedEvent } from '../src/panels/events';
import { recordingsView } from '../src/panels/recordings';
import type { ReplayPlayer } from '../src/replay';
import { context, fakeApi, settle } from './helpers';

interface Item {
  id: string;
  label: string;
}

function setup() {
  const container = h('ul');
  document.body.append(container);
  let clicks = 0;
  const list = new KeyedList<Item>(container, {
    key: (i) => i.id,
    render: (i) => {
      const b = h('button', { 'data-id': i.id }, 'go');
      b.addEventListener('click', () => clicks++);
      return h('li', { 'data-id': i.id, class: i.label === 'hot' ? 'hot' : '' }, h('span', {}, i.label), b);
    },
    empty: () => h('li', { class: 'empty' }, 'none'),
  });
  return { container, list, clicks: () => clicks };
}

const ids = (c: HTMLElement) => [...c.children].map((e) => (e as HTMLElement).dataset.id ?? e.className);

beforeEach(() => {
  document.body.innerHTML = '';
});

describe('keyed list', () => {
  it('keeps the node of an unchanged row and its button across updates', () => {
    const { container, list, clicks } = setup();
    list.update([{ id: 'a', label: 'one' }, { id: 'b', label: 'two' }]);
    const [a, b] = [...container.children];
    const btn = a.querySelector('button')!;
    list.update([{ id: 'a', label: 'one' }, { id: 'b', label: 'two' }]);
    expect(container.children[0]).toBe(a);
    expect(container.children[1]).toBe(b);
    expect(container.children[0].querySelector('button')).toBe(btn);
    btn.click(); // the listener of the first render still answers
    expect(clicks()).toBe(1);
  });

  it('patches a changed row in place and leaves the others alone', () => {
    const { container, list } = setup();
    list.update([{ id: 'a', label: 'one' }, { id: 'b', label: 'two' }]);
    const [a, b] = [...container.children];
    const aSpan = a.querySelector('span')!;
    const bBtn = b.querySelector('button')!;
    list.update([{ id: 'a', label: 'one' }, { id: 'b', label: 'hot' }]);
    expect(container.children[0]).toBe(a);
    expect(a.querySelector('span')).toBe(aSpan);
    expect(container.children[1]).toBe(b); // the same row, its text and class updated
    expect(b.textContent).toBe('hotgo');
    expect(b.className).toBe('hot');
    expect(b.querySelector('button')).toBe(bBtn);
    list.update([{ id: 'a', label: 'one' }, { id: 'b', label: 'two' }]);
    expect(b.hasAttribute('class') ? b.className : '').toBe('');
  });

  it('adds, moves and removes rows by key, and shows the empty row when there are none', () => {
    const { container, list } = setup();
    list.update([]);
    expect(ids(container)).toEqual(['empty']);
    list.update([{ id: 'a', label: '1' }, { id: 'b', label: '2' }, { id: 'c', label: '3' }]);
    const [a, , c] = [...container.children];
    expect(ids(container)).toEqual(['a', 'b', 'c']);
    list.update([{ id: 'd', label: '4' }, { id: 'c', label: '3' }, { id: 'a', label: '1' }]);
    expect(ids(container)).toEqual(['d', 'c', 'a']);
    expect(container.children[1]).toBe(c);
    expect(container.children[2]).toBe(a);
    expect(list.node('b')).toBeUndefined();
    list.update([]);
    expect(ids(container)).toEqual(['empty']);
  });

  it('patch replaces a node whose tag changed and fixes attributes and children', () => {
    const host = h('div', {}, h('p', { title: 'x', 'data-k': '1' }, 'a', h('b', {}, 'b')));
    const p = host.firstElementChild!;
    patch(p, h('p', { 'data-k': '2' }, 'a'));
    expect(host.firstElementChild).toBe(p);
    expect(p.outerHTML).toBe('<p data-k="2">a</p>');
    patch(p, h('div', {}, 'new'));
    expect(host.innerHTML).toBe('<div>new</div>');
  });
});

describe("the page's lists update in place", () => {
  const info = (over: Partial<CampaignInfo>): CampaignInfo => ({
    id: 'paper-claims', campaign: 'paper-claims', campaign_id: 'b4bafc38901a', status: 'finished', stopping: false,
    planned: 4, done: 4, in_progress: 0, failed: 0, lost: 0, started: '2026-12-15T02:00:00+00:00', finished: null, reason: null, ...over,
  }); // prettier-ignore

  it('campaigns: a poll with the same list keeps every row; a running one is updated', async () => {
    const server = { list: { dir: '/srv', campaigns: [info({}), info({ id: 'pool', status: 'running', planned: 6, done: 2 })] } };
    const t = context(undefined, {
      'GET /api/campaigns': () => ({ body: server.list }),
      'GET /api/campaigns/shipped': { body: { campaigns: [], workers: 1 } },
    });
    const bar = document.createElement('header');
    document.body.append(bar);
    const v = campaignsView(t.ctx, 60_000);
    v.mount(bar);
    await v.open();
    await settle();
    const rows = () => [...document.querySelectorAll<HTMLElement>('[data-testid="campaign-list"] tr')];
    const [done, running] = rows();
    const stop = running.querySelector('[data-testid="campaign-stop-pool"]')!;
    await v.refresh();
    expect(rows()[0]).toBe(done);
    expect(rows()[1]).toBe(running);
    server.list = { ...server.list, campaigns: [info({}), info({ id: 'pool', status: 'running', planned: 6, done: 3 })] };
    await v.refresh();
    expect(rows()[0]).toBe(done);
    expect(rows()[1]).toBe(running);
    expect(running.querySelector('.camp-progress')!.textContent).toBe('3/6 runs');
    expect(running.querySelector('[data-testid="campaign-stop-pool"]')).toBe(stop); // still under the pointer
    v.close();
  });

  it('event log: new events go on top, the old entries keep their nodes', async () => {
    const ev = (seq: number): LoggedEvent => ({ seq, command: 'setpoints', ok: true, sim_time: seq, params: { depth: seq } });
    let reply = { last_seq: 2, events: [ev(1), ev(2)] };
    const { api } = fakeApi({ 'GET /api/events?since=0': () => ({ body: reply }), 'GET /api/events?since=2': () => ({ body: reply }) });
    const p = eventLogPanel(api);
    document.body.append(p.el);
    await p.poll();
    const items = () => [...p.el.querySelectorAll<HTMLElement>('li')];
    const [two, one] = items();
    expect(items().map((e) => e.dataset.seq)).toEqual(['2', '1']);
    reply = { last_seq: 3, events: [ev(3)] };
    await p.poll();
    expect(items().map((e) => e.dataset.seq)).toEqual(['3', '2', '1']);
    expect(items()[1]).toBe(two);
    expect(items()[2]).toBe(one);
  });
});

describe('the recordings view updates the opened session in place', () => {
  it('a session being recorded: each poll updates its numbers, its buttons and fields stay the same nodes', async () => {
    const seg = (rows: number) => ({ idx: 0, t_first: 0, t_last: rows / 100, rows, plants: ['ndo-asmc'], scenario: 'pool-depth' });
    const row = (rows: number) => ({ id: 's1', name: 's1', started: 1, status: 'recording', duration_s: rows / 100, segments: 1, scenarios: ['pool-depth'], controllers: ['ndo-asmc'], markers: 0, bytes: rows * 100, rows });
    let rows = 300;
    const t = context(undefined, {
      'GET /api/sessions': () => ({ body: { sessions: [row(rows)], bytes: rows * 100, dir: '/r' } }),
      'GET /api/sessions/s1': () => ({ body: { ...row(rows), segment_list: [seg(rows)] } }),
      'GET /api/lease': { body: { holder: null, role: 'pilot', timeout_s: 3, action: 'hold', last_event: null, failsafe: {} } },
    });
    const player = { sessionId: null, open: async () => undefined, close: () => undefined } as unknown as ReplayPlayer;
    const v = recordingsView(t.store, t.ctx.api, t.ctx.run, player, 60_000);
    document.body.append(v.el);
    await v.refresh();
    await v.select('s1');
    const q = (id: string) => v.el.querySelector<HTMLElement>(`[data-testid="${id}"]`)!;
    const csv = q('download-csv');
    const name = q('session-name') as HTMLInputElement;
    const del = q('session-delete');
    expect(q('session-detail').textContent).toContain('0:03.0');
    name.focus();
    name.value = 'half typed';
    rows = 900; // the recorder wrote 6 s more
    await v.refresh();
    expect(q('download-csv')).toBe(csv); // still under the pointer
    expect(q('session-name')).toBe(name);
    expect(q('session-delete')).toBe(del);
    expect(name.value).toBe('half typed'); // an edit in progress is kept
    expect(q('session-detail').textContent).toContain('0:09.0');
    expect(del.hasAttribute('disabled')).toBe(true);
  });
});
