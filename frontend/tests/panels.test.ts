// @vitest-environment happy-dom
// The panels against a fake server: what they build from the capabilities, what they send, and
// how they follow the store.
import { beforeEach, describe, expect, it, vi } from 'vitest';
import { armPanel } from '../src/panels/arm';
import { controllersPanel } from '../src/panels/controllers';
import { disturbancesPanel } from '../src/panels/disturbances';
import { sessionPanel } from '../src/panels/session';
import { setpointsPanel } from '../src/panels/setpoints';
import { linkView, statusBar } from '../src/panels/status';
import { setpointRanges } from '../src/capabilities';
import type { DisturbanceInfo, SessionState } from '../src/telemetry';
import { caps, confirm, context, settle } from './helpers';

const $ = <T extends HTMLElement = HTMLElement>(sel: string) => document.querySelector<T>(sel)!;
const $$ = <T extends HTMLElement = HTMLElement>(sel: string) => [...document.querySelectorAll<T>(sel)];
const session = (over: Partial<SessionState> = {}) =>
  ({ scenario: 'pool-depth', running: true, compare: false, plants: ['ndo-asmc'], modes: { depth: 'ndo-asmc', heading: 'ndo-asmc' }, setpoints: { depth: 1, heading_deg: 0, surge: 0 }, disturbances: [], ...over }) as SessionState; // prettier-ignore

beforeEach(() => {
  document.body.innerHTML = '';
});

describe('controllers panel', () => {
  it("builds one selector per channel from the server's modes and sends the choice", async () => {
    const t = context();
    document.body.append(controllersPanel(t.ctx).el);
    t.store.set({ caps: caps() });
    t.store.flush();
    expect($$('#modes-depth .seg-btn').map((b) => b.dataset.mode)).toEqual(['pid', 'asmc', 'ndo-asmc']);
    expect($$('#modes-heading .seg-btn')).toHaveLength(3);
    expect($('#panel-controllers').textContent).toContain('compare mode: PID, ASMC and NDO-ASMC side by side');
    $('[data-testid="mode-depth-pid"]').click();
    await settle();
    expect(t.calls).toContainEqual({ method: 'PUT', path: '/api/controllers/depth', body: { mode: 'pid' } });
    expect(t.refresh).toHaveBeenCalled();
  });

  it('marks the running mode, and is fixed in compare mode', () => {
    const t = context();
    document.body.append(controllersPanel(t.ctx).el);
    t.store.set({ caps: caps(), plants: [{ label: 'x', modes: { depth: 'asmc', heading: 'pid' } }] });
    t.store.flush();
    expect($('#modes-depth .seg-btn.active').dataset.mode).toBe('asmc');
    expect($('#modes-heading .seg-btn.active').dataset.mode).toBe('pid');
    t.store.set({ compare: true });
    t.store.flush();
    expect($$('#modes-depth .seg-btn').every((b) => b.hasAttribute('disabled'))).toBe(true);
    expect($$('.seg-btn.active')).toHaveLength(0);
  });

  it("shows the server's one-line message when a switch is refused", async () => {
    const t = context(undefined, { 'PUT /api/controllers/depth': { status: 409, body: { ok: false, error: 'conflict', message: 'controllers are fixed in compare mode' } } });
    const p = controllersPanel(t.ctx);
    document.body.append(p.el);
    t.store.set({ caps: caps() });
    t.store.flush();
    await p.setMode('depth', 'pid');
    expect($('[data-error-for="controllers"]').textContent).toBe('controllers are fixed in compare mode');
    expect(t.alerts.history[0].message).toMatch(/depth controller rejected: controllers are fixed/);
  });

  it('compare mode asks first, then follows the server', async () => {
    const t = context();
    const p = controllersPanel(t.ctx);
    document.body.append(p.el);
    t.store.set({ caps: caps(), session: session() });
    t.store.flush();
    p.toggleCompare();
    await confirm();
    expect(t.calls).toContainEqual({ method: 'PUT', path: '/api/compare', body: { enabled: true } });
    expect($<HTMLInputElement>('#chk-compare').checked).toBe(true);
    t.store.set({ session: session({ compare: false }) });
    t.store.flush();
    expect($<HTMLInputElement>('#chk-compare').checked).toBe(false);
  });

  it('loads a policy, shows its state and adds it to the compare legend once ready', async () => {
    const t = context();
    const p = controllersPanel(t.ctx);
    document.body.append(p.el);
    t.store.set({ caps: caps(), session: session({ policy: null }) });
    t.store.flush();
    expect($('[data-testid=policy-state]').textContent).toBe('no policy loaded: compare flies the three controllers');
    expect($('[data-testid=policy-unload]').hasAttribute('disabled')).toBe(true);
    $<HTMLInputElement>('[data-testid=policy-source]').value = ' sim.envs.policies:NdoAsmc ';
    $('[data-testid=policy-load]').click();
    await settle();
    expect(t.calls).toContainEqual({ method: 'PUT', path: '/api/policy', body: { source: 'sim.envs.policies:NdoAsmc' } });
    const policy = { label: 'policy', source: 'ppo.zip', algo: 'PPO', observer: false, action: 'channels', state: 'loading' as const, reason: null, fault: null };
    t.store.set({ session: session({ policy }) });
    t.store.flush();
    expect($('[data-testid=policy-state]').textContent).toBe('ppo.zip: loading…');
    expect($('#panel-controllers').textContent).toContain('compare mode: PID, ASMC and NDO-ASMC side by side');
    t.store.set({ session: session({ policy: { ...policy, state: 'ready' } }) });
    t.store.flush();
    expect($('#panel-controllers').textContent).toContain('compare mode: PID, ASMC, NDO-ASMC and Policy side by side');
    expect($$('.legend-item').map((e) => e.textContent)).toEqual(['PID', 'ASMC', 'NDO-ASMC', 'Policy']);
    t.store.set({ session: session({ policy: { ...policy, state: 'ready', fault: { at: 0.5, reason: 'RuntimeError: broke' } } }) });
    t.store.flush();
    expect($('[data-testid=policy-state]').textContent).toBe('ppo.zip: faulted at sim 0.50 s, its plant holds (RuntimeError: broke)');
    $('[data-testid=policy-unload]').click();
    await settle();
    expect(t.calls).toContainEqual({ method: 'DELETE', path: '/api/policy', body: undefined });
  });

  it('sets every channel for a shortcut', async () => {
    const t = context();
    const p = controllersPanel(t.ctx);
    t.store.set({ caps: caps() });
    await p.setModes('asmc');
    expect(t.calls.map((c) => `${c.path} ${JSON.stringify(c.body)}`)).toEqual(['/api/controllers/depth {"mode":"asmc"}', '/api/controllers/heading {"mode":"asmc"}']);
  });
});

describe('setpoints panel', () => {
  it("takes its ranges from the server, clamps the steppers to them and sends the value", async () => {
    const t = context();
    const p = setpointsPanel(t.ctx);
    document.body.append(p.el);
    t.store.set({ ranges: setpointRanges(caps()), session: session({ setpoints: { depth: 299.95, heading_deg: 0, surge: 0 } }), caps: caps() });
    t.store.flush();
    const depth = $<HTMLInputElement>('#sp-depth');
    expect([depth.min, depth.max]).toEqual(['0', '300']);
    expect($('#sp-surge-range').textContent).toBe('-1 … 2');
    expect(depth.value).toBe('299.95');
    expect($('#panel-setpoints .hint').textContent).toContain('1/2/3 PID/ASMC/NDO-ASMC');
    p.nudge('depth', 1);
    await settle();
    expect(t.calls).toContainEqual({ method: 'PUT', path: '/api/setpoints', body: { depth: 300 } });
    expect(t.store.state.session!.setpoints.depth).toBe(300);
  });

  it('leaves a typed value alone on server updates until sent or forgotten', async () => {
    const t = context();
    const p = setpointsPanel(t.ctx);
    document.body.append(p.el);
    t.store.set({ session: session() });
    t.store.flush();
    const heading = $<HTMLInputElement>('#sp-heading_deg');
    heading.value = '90';
    heading.dispatchEvent(new Event('input'));
    t.store.set({ session: session({ setpoints: { depth: 1, heading_deg: 10, surge: 0 } }) });
    t.store.flush();
    expect(heading.value).toBe('90');
    p.forget();
    expect(heading.value).toBe('10');
  });

  it('sends what was typed on Enter and shows a refusal next to the fields', async () => {
    const t = context(undefined, { 'PUT /api/setpoints': { status: 422, body: { ok: false, error: 'validation_error', message: 'depth: Input should be less than or equal to 300 (got 1000.0)' } } });
    document.body.append(setpointsPanel(t.ctx).el);
    const depth = $<HTMLInputElement>('#sp-depth');
    depth.value = '1000';
    depth.dispatchEvent(new KeyboardEvent('keydown', { key: 'Enter' }));
    await settle();
    expect(t.calls[0].body).toEqual({ depth: 1000 });
    expect($('[data-error-for="setpoints"]').textContent).toMatch(/less than or equal to 300/);
    depth.value = '';
    depth.dispatchEvent(new KeyboardEvent('keydown', { key: 'Enter' }));
    expect($('[data-error-for="setpoints"]').textContent).toBe('depth: enter a number');
    expect(t.calls).toHaveLength(1);
  });
});

describe('disturbances panel', () => {
  it('waits for the capabilities, then offers the presets the server accepts', () => {
    const t = context();
    document.body.append(disturbancesPanel(t.ctx).el);
    t.store.flush();
    const kick = $<HTMLButtonElement>('[data-testid="preset-kick"]');
    expect(kick.disabled).toBe(true);
    expect(kick.title).toMatch(/waiting/);
    t.store.set({ caps: caps() });
    t.store.flush();
    expect($$<HTMLButtonElement>('[data-preset]').every((b) => !b.disabled)).toBe(true);
    // a server with a lower force limit refuses the 120 N kick: the button says why
    const c = caps();
    c.disturbance_kinds.find((k) => k.kind === 'pulse')!.fields.find((f) => f.name === 'magnitude')!.maximum = 100;
    t.store.set({ caps: c });
    t.store.flush();
    expect(kick.disabled).toBe(true);
    expect(kick.title).toBe('not offered by this server: magnitude: 120 is above 100');
  });

  it('builds the custom form from the kinds and fields and sends its body', async () => {
    const t = context();
    document.body.append(disturbancesPanel(t.ctx).el);
    t.store.set({ caps: caps() });
    t.store.flush();
    const kind = $<HTMLSelectElement>('#dist-kind');
    expect([...kind.options].map((o) => o.value)).toEqual(['time_function', 'step', 'pulse', 'wave', 'current', 'water_jet']);
    kind.value = 'step';
    kind.dispatchEvent(new Event('change'));
    expect($$<HTMLInputElement>('#dist-fields [name]').map((i) => i.name)).toEqual(['axis', 'magnitude', 'frame', 'id', 't_on', 't_off']);
    expect([...$<HTMLSelectElement>('#dist-f-axis').options].map((o) => o.value)).toEqual(['X', 'Y', 'Z', 'K', 'M', 'N']);
    expect($('#dist-fields').textContent).toContain('-500 … 500 N or N·m');
    $<HTMLInputElement>('#dist-f-magnitude').value = '-15';
    $<HTMLInputElement>('#dist-f-id').value = 'push';
    $('#dist-add').click();
    await settle();
    expect(t.calls).toContainEqual({ method: 'POST', path: '/api/disturbances', body: { kind: 'step', axis: 'Z', magnitude: -15, frame: 'body', id: 'push', t_on: 0 } });
    expect(t.markers).toHaveLength(1);
  });

  it("offers a list of options as checkboxes (a wave's axes) and vectors as n values", async () => {
    const t = context();
    document.body.append(disturbancesPanel(t.ctx).el);
    t.store.set({ caps: caps() });
    t.store.flush();
    const kind = $<HTMLSelectElement>('#dist-kind');
    kind.value = 'wave';
    kind.dispatchEvent(new Event('change'));
    const boxes = $$<HTMLInputElement>('[data-testid^="dist-f-axes-"]');
    expect(boxes.map((b) => [b.value, b.checked])).toEqual([['X', true], ['Y', true], ['Z', true], ['K', false], ['M', false], ['N', false]]);
    expect($('#dist-fields').textContent).toContain('pick 1 to 6');
    boxes[1].click();
    boxes[4].click();
    $('#dist-add').click();
    await settle();
    expect(t.calls[0].body).toMatchObject({ kind: 'wave', axes: ['X', 'Z', 'M'] });
    kind.value = 'current';
    kind.dispatchEvent(new Event('change'));
    expect($('#dist-fields').textContent).toContain('3 × -5 … 5 m/s');
  });

  it('asks before a large one and sends nothing when cancelled', async () => {
    const t = context();
    document.body.append(disturbancesPanel(t.ctx).el);
    t.store.set({ caps: caps() });
    t.store.flush();
    $('[data-testid="preset-kick"]').click();
    await settle();
    $('[data-testid="confirm-cancel"]').click();
    await settle();
    expect(t.calls).toHaveLength(0);
    $('[data-testid="preset-kick"]').click();
    await confirm();
    expect(t.calls[0]).toMatchObject({ method: 'POST', body: { kind: 'pulse', magnitude: 120 } });
  });

  it('lists active and pending disturbances in server order, keyed', () => {
    const t = context();
    document.body.append(disturbancesPanel(t.ctx).el);
    expect($('#dist-list').textContent).toBe('none');
    const list: DisturbanceInfo[] = [
      { id: 'jet', kind: 'water_jet', active: false, remaining_s: null },
      { id: 'k', kind: 'time_function', active: true, remaining_s: 12.4 },
    ];
    t.store.set({ disturbances: list, distStarts: { jet: 30 }, simTime: 18 });
    t.store.flush();
    const rows = $$('#dist-list li');
    expect(rows.map((r) => r.dataset.distId)).toEqual(['jet', 'k']);
    expect(rows.map((r) => r.className)).toEqual(['pending', 'active']);
    expect($('[data-dist-id="jet"] .dist-rem').textContent).toBe('starts in 12 s');
    expect($('[data-dist-id="k"] .dist-rem').textContent).toBe('12 s left');
    t.store.set({ disturbances: [list[1]] });
    t.store.flush();
    expect($$('#dist-list li')[0]).toBe(rows[1]); // the same row, not a new one
    expect($$('#dist-list li')).toHaveLength(1);
  });
});

describe('arm panel', () => {
  it("has one slider per joint within the server's limits, and a preset moves the sliders to the server's targets", async () => {
    const arm = { joints_deg: [0, 0, 135, 0], target_deg: [0, -30, -20, 0], torques_Nm: [0, 0, 0, 0], limits_deg: { lower: [], upper: [] }, effort_limit_Nm: [9, 9, 9, 5], presets: { reach: [0, -30, -20, 0] } };
    const t = context(undefined, { 'GET /api/arm': { body: arm } });
    document.body.append(armPanel(t.ctx).el);
    t.store.set({ caps: caps() });
    t.store.flush();
    expect($$<HTMLInputElement>('.arm-rows input').map((i) => [i.min, i.max])).toEqual([['-90.0', '90.0'], ['-90.0', '90.0'], ['-143.2', '143.2'], ['-180.0', '180.0']]);
    expect($$('[data-testid^="arm-preset-"]').map((b) => b.textContent)).toEqual(['stow', 'reach', 'grasp']);
    $('[data-testid="arm-preset-reach"]').click();
    await settle();
    expect(t.calls[0]).toEqual({ method: 'POST', path: '/api/arm/preset', body: { name: 'reach' } });
    t.store.flush();
    expect($<HTMLInputElement>('#arm-q2').value).toBe('-30');
  });

  it('shows the torques of the plant the HUD shows against each effort limit', () => {
    const t = context();
    document.body.append(armPanel(t.ctx).el);
    const ch = ['joint_1_deg', 'joint_torque_1_Nm'];
    t.store.set({ caps: caps(), channels: new Map(ch.map((c, i) => [c, i])), plants: [{ label: 'pid', modes: { depth: 'pid', heading: 'pid' } }, { label: 'asmc', modes: { depth: 'asmc', heading: 'asmc' } }], latest: [Float64Array.of(10, 1), Float64Array.of(20, 8.9)], hudPlant: 1 }); // prettier-ignore
    t.store.flush();
    const act = $$('.arm-act')[0];
    expect(act.textContent).toBe('20° 8.9/9 N·m');
    expect(act.classList.contains('warn')).toBe(true);
  });
});

describe('session panel and status bar', () => {
  it('pauses when running and resumes when paused; the time scale follows the server', async () => {
    const t = context();
    const p = sessionPanel(t.ctx, () => {});
    document.body.append(p.el);
    t.store.set({ running: true, timeScale: 4 });
    t.store.flush();
    expect($('#btn-run').textContent).toBe('Pause');
    expect($<HTMLSelectElement>('#sel-time-scale').value).toBe('4');
    await p.toggleRun();
    t.store.set({ running: false });
    t.store.flush();
    expect($('#btn-run').textContent).toBe('Resume');
    await p.toggleRun();
    expect(t.calls.map((c) => c.path)).toEqual(['/api/pause', '/api/start']);
  });

  it('drops a marker from its note field and button, no window.prompt; key M only puts the cursor there', async () => {
    const t = context(undefined, { 'POST /api/recording/markers': { body: { ok: true, sim_time: 12.5 } } });
    const prompt = vi.fn(() => 'never');
    window.prompt = prompt;
    const p = sessionPanel(t.ctx, () => {});
    document.body.append(p.el);
    await p.dropMarker(); // key M
    expect(document.activeElement).toBe($('[data-testid="marker-note"]'));
    expect(t.calls).toEqual([]);
    $<HTMLInputElement>('[data-testid="marker-note"]').value = '  thruster 3 noise  ';
    $<HTMLFormElement>('[data-testid="marker-form"]').requestSubmit();
    await settle();
    expect(t.calls.map((c) => [c.path, c.body])).toEqual([['/api/recording/markers', { note: 'thruster 3 noise' }]]);
    expect(t.markers).toEqual([{ t: 12.5, text: 'thruster 3 noise' }]);
    expect($<HTMLInputElement>('[data-testid="marker-note"]').value).toBe('');
    $('[data-testid="marker-drop"]').click(); // the button alone: a marker without a note
    await settle();
    expect(t.calls.at(-1)?.body).toEqual({ note: '' });
    expect(prompt).not.toHaveBeenCalled();
  });

  it('reset asks first and then restarts the setpoints', async () => {
    const t = context();
    let restarted = 0;
    document.body.append(sessionPanel(t.ctx, () => restarted++).el);
    $('#btn-reset').click();
    await confirm();
    expect(t.calls.map((c) => c.path)).toEqual(['/api/reset']);
    expect(restarted).toBe(1);
  });

  it("names every channel's controller, or compare mode with the number of plants", () => {
    const t = context();
    document.body.append(statusBar(t.store, document.createElement('span')).el);
    t.store.set({ caps: caps(), session: session(), simTime: 3.14159, running: false });
    t.store.flush();
    expect($('#mode-depth').textContent).toBe('NDO-ASMC');
    expect($('#sim-time').textContent).toBe('3.14 s');
    expect($('#run-state').textContent).toBe('paused');
    t.store.set({ compare: true, plants: ['pid', 'asmc', 'ndo-asmc'].map((m) => ({ label: m, modes: { depth: m, heading: m } })) });
    t.store.flush();
    expect($('#mode-heading').textContent).toBe('all');
    expect($('#mode-heading').title).toBe('compare mode: PID · ASMC · NDO-ASMC, one plant each');
    expect($('#compare-state').textContent).toBe('compare ×3');
  });

  it('describes the link', () => {
    const base = { state: 'open', attempt: 0, retryInMs: 0, frames: 10, gaps: 2, serverDropped: 0, rateHz: 50, lastFrameAt: 1000, latencyMs: 3.2, decodeErrors: 0, lastError: '' } as const; // prettier-ignore
    expect(linkView(base, 1010)).toMatchObject({ label: 'connected', state: 'connected', stats: 'age 10 ms · latency 3 ms · 50 Hz · lost 2' });
    expect(linkView(base, 4000)).toMatchObject({ label: 'stalled', cls: 'pill link-stale' });
    expect(linkView({ ...base, state: 'reconnecting', attempt: 3, retryInMs: 1500 }, 0).label).toBe('reconnecting (attempt 3, 1.5 s)');
  });
});
