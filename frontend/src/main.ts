// uvms-console operator dashboard: wiring of the REST client, the telemetry socket, the ring
// buffers, the plots and the controls. Talks only to the API in docs/api.md.

import './style.css';
import { AlertManager, type Alert } from './alerts';
import { ApiClient, ApiError, DEFAULT_ARM, DEFAULT_RANGES, type ArmInfo, type DisturbanceBody, type Setpoints } from './api';
import { TelemetryConnection, telemetryUrl, type LinkStats } from './connection';
import { confirmAction } from './dialog';
import { bodyFromForm, describeBody, fieldsFor, isLarge, KINDS, PRESETS } from './disturbances';
import { $, fmt, h, setText } from './dom';
import { modeColor, modeName, plotDefs, plottedChannels, PlotManager } from './plots';
import { TelemetryStore } from './ring';
import type { DisturbanceInfo, Frame, Hello, SessionState } from './telemetry';

const params = new URLSearchParams(location.search);
const ENCODING: 'json' | 'binary' = params.get('encoding') === 'binary' ? 'binary' : 'json';
const HISTORY_S = 240; // ring capacity in seconds of telemetry at the server's rate
const MODES = ['pid', 'asmc', 'ndo-asmc'] as const;
const HUD_CHANNELS = [
  'depth_m', 'depth_setpoint_m', 'heading_deg', 'heading_setpoint_deg', 'pitch_deg', 'roll_deg',
  'surge_setpoint_mps', 'u_mps', 'sat_1', 'sat_2', 'sat_3', 'sat_4',
  'joint_1_deg', 'joint_2_deg', 'joint_3_deg', 'joint_4_deg',
  'joint_torque_1_Nm', 'joint_torque_2_Nm', 'joint_torque_3_Nm', 'joint_torque_4_Nm',
]; // prettier-ignore

const api = new ApiClient('');
const alerts = new AlertManager();

// ---------------------------------------------------------------- app state
let hello: Hello | null = null;
let channelIndex = new Map<string, number>();
let store: TelemetryStore | null = null;
let plots: PlotManager | null = null;
let session: SessionState | null = null;
let arm: ArmInfo = structuredClone(DEFAULT_ARM);
let ranges = { ...DEFAULT_RANGES };
let latestFrame: Frame | null = null;
/** copies of the newest values per plant (the decoder reuses its arrays) */
const latestValues: Float64Array[] = [];
const latestMeta: { label: string; modes: { depth: string; heading: string } }[] = [];
let latestDisturbances: DisturbanceInfo[] = [];
let latestRunning = false;
let latestCompare = false;
let latestTimeScale: number | null | undefined = undefined;
let plantVals: Float64Array[] = [];
let prevModes = '';
let hudDirty = true;
let everConnected = false;
let viewerUrl: string | null | undefined = undefined;
const thrustLimits: [number, number] = [36, 29]; // N forward / reverse (sim/data/uvms.toml, T200 at 12 V)

// ---------------------------------------------------------------- page skeleton
const app = $('#app');
app.innerHTML = '';

const el = {
  link: h('span', { class: 'pill', id: 'link-state', 'data-testid': 'link-state' }, 'connecting'),
  linkStats: h('span', { class: 'link-stats', id: 'link-stats' }),
  simTime: h('span', { class: 'stat-value', id: 'sim-time', 'data-testid': 'sim-time' }, '—'),
  runState: h('span', { class: 'pill', id: 'run-state', 'data-testid': 'run-state' }, '—'),
  timeScale: h('span', { class: 'stat-value', id: 'time-scale' }, '—'),
  rtf: h('span', { class: 'stat-value', id: 'rtf' }, '—'),
  scenario: h('span', { class: 'stat-value', id: 'scenario-name' }, '—'),
  modeDepth: h('span', { class: 'mode-badge', id: 'mode-depth', 'data-testid': 'mode-depth' }, '—'),
  modeHeading: h('span', { class: 'mode-badge', id: 'mode-heading', 'data-testid': 'mode-heading' }, '—'),
  compareBadge: h('span', { class: 'pill', id: 'compare-state', 'data-testid': 'compare-state' }, 'single'),
  alertCount: h('span', { class: 'pill', id: 'alert-count' }, '0 alerts'),
};

const topbar = h(
  'header',
  { class: 'topbar' },
  h('div', { class: 'brand' }, h('strong', {}, 'UVMS console'), ' ', h('span', { class: 'muted' }, 'hover ROV + 4-joint arm')),
  h('div', { class: 'stat' }, h('label', {}, 'link'), el.link, el.linkStats),
  h('div', { class: 'stat' }, h('label', {}, 'sim t'), el.simTime, el.runState),
  h('div', { class: 'stat' }, h('label', {}, 'scale'), el.timeScale, h('label', {}, 'RTF'), el.rtf),
  h('div', { class: 'stat' }, h('label', {}, 'depth ctl'), el.modeDepth, h('label', {}, 'heading ctl'), el.modeHeading, el.compareBadge),
  h('div', { class: 'stat' }, h('label', {}, 'scenario'), el.scenario),
  h('div', { class: 'stat' }, el.alertCount),
);

function errorSlot(name: string): HTMLElement {
  return h('div', { class: 'cmd-error', 'data-error-for': name, role: 'status', 'aria-live': 'polite' });
}
function panel(title: string, id: string, ...children: (Node | string)[]): HTMLElement {
  return h('section', { class: 'panel ctl-panel', id }, h('header', {}, h('h3', {}, title)), ...children);
}

// --- simulation controls
const btnRun = h('button', { class: 'btn primary', id: 'btn-run', 'data-testid': 'btn-run', title: 'Space' }, 'Pause');
const btnReset = h('button', { class: 'btn danger', id: 'btn-reset', 'data-testid': 'btn-reset' }, 'Reset');
const btnStep = h('button', { class: 'btn', id: 'btn-step', title: 'advance 100 physics steps while paused' }, 'Step');
const selScale = h('select', { id: 'sel-time-scale', 'data-testid': 'time-scale' });
for (const [v, label] of [['0.5', '0.5×'], ['1', '1×'], ['2', '2×'], ['5', '5×'], ['10', '10×'], ['20', '20×'], ['max', 'max']])
  selScale.append(h('option', { value: v }, label));
selScale.value = '1';
const selScenario = h('select', { id: 'sel-scenario', 'data-testid': 'scenario' });
const btnLoad = h('button', { class: 'btn', id: 'btn-load-scenario' }, 'Load');
const simPanel = panel(
  'Simulation',
  'panel-sim',
  h('div', { class: 'row' }, btnRun, btnStep, btnReset),
  h('div', { class: 'row' }, h('label', { for: 'sel-time-scale' }, 'time scale'), selScale),
  h('div', { class: 'row' }, h('label', { for: 'sel-scenario' }, 'scenario'), selScenario, btnLoad),
  h('div', { class: 'hint', id: 'scenario-desc' }),
  errorSlot('sim'),
);

// --- setpoints
interface SpField {
  key: keyof Setpoints;
  input: HTMLInputElement;
  range: HTMLElement;
  step: number;
  dirty: boolean;
}
function spRow(key: keyof Setpoints, label: string, unit: string, step: number): [HTMLElement, SpField] {
  const input = h('input', {
    type: 'number', id: `sp-${key}`, 'data-testid': `sp-${key}`, step, inputmode: 'decimal', 'aria-label': label,
  }); // prettier-ignore
  const range = h('span', { class: 'range', id: `sp-${key}-range` });
  const f: SpField = { key, input, range, step, dirty: false };
  const minus = h('button', { class: 'btn stepper', 'aria-label': `${label} minus`, 'data-testid': `sp-${key}-minus` }, '−');
  const plus = h('button', { class: 'btn stepper', 'aria-label': `${label} plus`, 'data-testid': `sp-${key}-plus` }, '+');
  const apply = h('button', { class: 'btn', 'data-testid': `sp-${key}-apply` }, 'Set');
  minus.addEventListener('click', () => nudge(f, -1));
  plus.addEventListener('click', () => nudge(f, +1));
  apply.addEventListener('click', () => applySetpoint(f));
  input.addEventListener('input', () => (f.dirty = true));
  input.addEventListener('keydown', (e) => {
    if (e.key === 'Enter') {
      e.preventDefault();
      applySetpoint(f);
    } else if (e.key === 'Escape') {
      f.dirty = false;
      input.blur();
      syncSetpointInputs(true);
    }
  });
  const row = h(
    'div',
    { class: 'sp-row' },
    h('label', { for: `sp-${key}` }, label, h('span', { class: 'unit' }, ` ${unit}`)),
    h('div', { class: 'sp-input' }, minus, input, plus, apply),
    range,
  );
  return [row, f];
}
const [depthRow, spDepth] = spRow('depth', 'Depth', 'm', 0.1);
const [headingRow, spHeading] = spRow('heading_deg', 'Heading', 'deg', 5);
const [surgeRow, spSurge] = spRow('surge', 'Surge', 'm/s', 0.05);
const spFields = [spDepth, spHeading, spSurge];
const spPanel = panel(
  'Setpoints',
  'panel-setpoints',
  depthRow,
  headingRow,
  surgeRow,
  errorSlot('setpoints'),
  h('div', { class: 'hint' }, 'keys: W/S or ↑/↓ depth ∓0.1 m · A/D or ←/→ heading ∓5° · Q/E surge ∓0.05 · Space pause · 1/2/3 PID/ASMC/NDO-ASMC · C compare'),
);

// --- controllers
function modeButtons(channel: 'depth' | 'heading'): HTMLElement {
  const group = h('div', { class: 'seg', role: 'radiogroup', 'aria-label': `${channel} controller`, id: `modes-${channel}` });
  for (const m of MODES) {
    const b = h('button', { class: 'seg-btn', 'data-mode': m, 'data-testid': `mode-${channel}-${m}`, style: `--mode-color:${modeColor(m)}` }, modeName(m));
    b.addEventListener('click', () => setMode(channel, m));
    group.append(b);
  }
  return group;
}
const chkCompare = h('input', { type: 'checkbox', id: 'chk-compare', 'data-testid': 'compare-toggle' });
const ctlPanel = panel(
  'Controllers',
  'panel-controllers',
  h('div', { class: 'row' }, h('label', {}, 'depth'), modeButtons('depth')),
  h('div', { class: 'row' }, h('label', {}, 'heading'), modeButtons('heading')),
  h(
    'div',
    { class: 'row' },
    h('label', { class: 'check' }, chkCompare, ' compare mode: PID, ASMC and NDO-ASMC side by side'),
  ),
  h(
    'div',
    { class: 'legend-row' },
    ...MODES.map((m) => h('span', { class: 'legend-item' }, h('i', { style: `background:${modeColor(m)}` }), modeName(m))),
  ),
  errorSlot('controllers'),
);

// --- disturbances
const presetBox = h('div', { class: 'preset-grid' });
for (const p of PRESETS) {
  const b = h('button', { class: 'btn preset', title: p.hint, 'data-preset': p.id, 'data-testid': `preset-${p.id}` }, p.label);
  b.addEventListener('click', () => addDisturbance(p.body, p.label));
  presetBox.append(b);
}
const selKind = h('select', { id: 'dist-kind', 'data-testid': 'dist-kind' });
for (const k of Object.keys(KINDS)) selKind.append(h('option', { value: k }, k));
const customFields = h('div', { class: 'custom-fields', id: 'dist-fields' });
const btnAddCustom = h('button', { class: 'btn primary', id: 'dist-add', 'data-testid': 'dist-add' }, 'Add');
const distList = h('ul', { class: 'dist-list', id: 'dist-list', 'data-testid': 'dist-list' });
const btnClearAll = h('button', { class: 'btn danger', id: 'dist-clear', 'data-testid': 'dist-clear' }, 'Clear all');
const distPanel = panel(
  'Disturbances',
  'panel-disturbances',
  presetBox,
  errorSlot('dist-preset'),
  h(
    'details',
    { class: 'custom', id: 'dist-custom' },
    h('summary', {}, 'Custom disturbance'),
    h('div', { class: 'row' }, h('label', { for: 'dist-kind' }, 'kind'), selKind),
    customFields,
    h('div', { class: 'row' }, btnAddCustom),
    errorSlot('dist-custom'),
  ),
  h('div', { class: 'row spread' }, h('h4', {}, 'Active and pending'), btnClearAll),
  distList,
  errorSlot('dist-list'),
);

// --- arm
const armSliders: { input: HTMLInputElement; value: HTMLElement; actual: HTMLElement }[] = [];
const armRows = h('div', { class: 'arm-rows' });
const armPresets = h('div', { class: 'row' });
const btnArmSend = h('button', { class: 'btn primary', id: 'arm-send', 'data-testid': 'arm-send' }, 'Move arm');
const armPanel = panel('Manipulator', 'panel-arm', armRows, h('div', { class: 'row' }, btnArmSend, armPresets), errorSlot('arm'));

function buildArm(): void {
  armRows.textContent = '';
  armSliders.length = 0;
  arm.joints.forEach((name, i) => {
    const lo = arm.lower_deg[i] ?? -180;
    const hi = arm.upper_deg[i] ?? 180;
    const input = h('input', {
      type: 'range', min: lo.toFixed(1), max: hi.toFixed(1), step: '1', id: `arm-q${i + 1}`, 'data-testid': `arm-q${i + 1}`,
      'aria-label': `joint ${i + 1} target`,
    }); // prettier-ignore
    input.value = String(arm.target_deg[i] ?? 0);
    const value = h('span', { class: 'arm-val' }, `${Number(input.value).toFixed(0)}°`);
    const actual = h('span', { class: 'arm-act muted' }, '');
    input.addEventListener('input', () => setText(value, `${Number(input.value).toFixed(0)}°`));
    input.addEventListener('change', () => sendArm());
    armSliders.push({ input, value, actual });
    armRows.append(
      h(
        'div',
        { class: 'arm-row' },
        h('label', { for: `arm-q${i + 1}` }, `q${i + 1} ${name}`),
        h('span', { class: 'range' }, `${lo.toFixed(0)}…${hi.toFixed(0)}°`),
        input,
        value,
        actual,
      ),
    );
  });
  armPresets.textContent = '';
  for (const name of Object.keys(arm.presets)) {
    const b = h('button', { class: 'btn', 'data-testid': `arm-preset-${name}`, title: arm.presets[name].join(', ') + '°' }, name);
    b.addEventListener('click', () => armPreset(name));
    armPresets.append(b);
  }
}

// --- HUD, alerts, 3D view
const hud = h('div', { class: 'hud', id: 'hud', 'data-testid': 'hud' });
const hudCells: Record<string, { value: HTMLElement; sp: HTMLElement; extra: HTMLElement }> = {};
for (const [key, label, unit] of [
  ['depth', 'Depth', 'm'],
  ['heading', 'Heading', '°'],
  ['pitch', 'Pitch', '°'],
  ['roll', 'Roll', '°'],
]) {
  const value = h('div', { class: 'hud-value', id: `hud-${key}`, 'data-testid': `hud-${key}` }, '—');
  const sp = h('div', { class: 'hud-sp', id: `hud-${key}-sp` }, '');
  const extra = h('div', { class: 'hud-extra', id: `hud-${key}-plants` }, '');
  hudCells[key] = { value, sp, extra };
  hud.append(h('div', { class: 'hud-cell' }, h('div', { class: 'hud-label' }, `${label} (${unit})`), value, sp, extra));
}
const alertActive = h('ul', { class: 'alert-list', id: 'alerts-active', 'data-testid': 'alerts-active' });
const alertHistory = h('ul', { class: 'alert-list history', id: 'alerts-history' });
const alertPanel = h(
  'section',
  { class: 'panel', id: 'panel-alerts' },
  h('header', {}, h('h3', {}, 'Alerts')),
  alertActive,
  h('details', {}, h('summary', {}, 'History'), alertHistory),
);
const viewerBody = h('div', { class: 'viewer-body', id: 'viewer-body' }, h('div', { class: 'muted' }, 'looking for the 3D view…'));
const viewerPop = h('a', { class: 'btn', id: 'viewer-pop', target: '_blank', rel: 'noopener', href: '#' }, 'Pop out ↗');
const viewerPanel = h(
  'section',
  { class: 'panel', id: 'panel-viewer' },
  h('header', {}, h('h3', {}, '3D view'), viewerPop),
  viewerBody,
);

// --- plot toolbar
const selWindow = h('select', { id: 'plot-window', 'data-testid': 'plot-window' });
for (const s of [10, 20, 30, 60, 120]) selWindow.append(h('option', { value: String(s) }, `${s} s`));
selWindow.value = '30';
const btnFreeze = h('button', { class: 'btn', id: 'plot-freeze', 'data-testid': 'plot-freeze' }, 'Freeze plots');
const scrollback = h('input', { type: 'range', id: 'plot-scroll', min: '0', max: '1000', value: '1000', 'aria-label': 'scroll back' });
const scrollLabel = h('span', { class: 'muted', id: 'plot-scroll-label' }, 'live');
const plotToolbar = h(
  'div',
  { class: 'plot-toolbar' },
  h('label', { for: 'plot-window' }, 'window'),
  selWindow,
  btnFreeze,
  h('label', { for: 'plot-scroll' }, 'scroll back'),
  scrollback,
  scrollLabel,
);
const plotGrid = h('div', { class: 'plot-grid', id: 'plots' });

app.append(
  topbar,
  h(
    'div',
    { class: 'layout' },
    h('aside', { class: 'controls' }, simPanel, spPanel, ctlPanel, distPanel, armPanel),
    h(
      'main',
      { class: 'main' },
      h('div', { class: 'top-row' }, h('div', { class: 'hud-wrap' }, hud, alertPanel), viewerPanel),
      plotToolbar,
      plotGrid,
    ),
  ),
);

// ---------------------------------------------------------------- commands
function slot(name: string): HTMLElement {
  return $(`[data-error-for="${name}"]`);
}
function showError(name: string, msg: string): void {
  const s = slot(name);
  s.textContent = msg;
  s.classList.toggle('visible', !!msg);
}

/** Run a command; a rejection shows the server's message next to the control that sent it. */
async function command<T>(name: string, what: string, fn: () => Promise<T>, button?: HTMLElement): Promise<T | undefined> {
  showError(name, '');
  button?.setAttribute('aria-busy', 'true');
  try {
    const r = await fn();
    return r;
  } catch (e) {
    const msg = e instanceof ApiError ? e.message : String(e);
    showError(name, msg);
    alerts.note('info', `${what} rejected: ${msg}`);
    renderAlerts();
    return undefined;
  } finally {
    button?.removeAttribute('aria-busy');
    void refreshState();
  }
}

function nudge(f: SpField, dir: number): void {
  const cur = Number(f.input.value);
  const base = Number.isFinite(cur) ? cur : 0;
  const v = Math.round((base + dir * f.step) * 1000) / 1000;
  const [lo, hi] = ranges[f.key];
  f.input.value = String(Math.min(hi, Math.max(lo, v)));
  applySetpoint(f);
}

function applySetpoint(f: SpField): void {
  const raw = f.input.value.trim();
  // sent as typed (the server validates and explains); only an empty field is refused here
  if (raw === '') {
    showError('setpoints', `${f.key}: enter a number`);
    return;
  }
  const v = Number(raw);
  void command('setpoints', `setpoint ${f.key}`, async () => {
    const r = await api.setSetpoints({ [f.key]: v });
    f.dirty = false;
    if (session) (session.setpoints as Record<string, number>)[f.key] = v;
    return r;
  });
}

function setMode(channel: 'depth' | 'heading', mode: string): Promise<unknown> {
  return command('controllers', `${channel} controller`, () => api.setController(channel, mode));
}

async function addDisturbance(body: DisturbanceBody, label: string, errName = 'dist-preset'): Promise<void> {
  const large = isLarge(body);
  if (large && !(await confirmAction('Large disturbance', `Inject ${large}? (${describeBody(body)})`, 'Inject'))) return;
  const ack = await command(errName, `disturbance ${label}`, () => api.addDisturbance(body));
  if (ack) {
    const id = (ack.result as { id?: string } | undefined)?.id ?? (ack as unknown as { id?: string }).id ?? label;
    plots?.addMarker(ack.applied_at_sim_time ?? latestFrame?.sim_time ?? 0, `+ ${id}`, '#f25f5c');
    alerts.note('info', `Disturbance ${id}: ${describeBody(body)}`, latestFrame?.sim_time);
    renderAlerts();
  }
}

function renderCustomFields(): void {
  customFields.textContent = '';
  for (const f of fieldsFor(selKind.value)) {
    let input: HTMLInputElement | HTMLSelectElement;
    if (f.type === 'axis' || f.type === 'frame' || f.type === 'bool') {
      const opts = f.type === 'axis' ? ['X', 'Y', 'Z', 'K', 'M', 'N'] : f.type === 'frame' ? ['body', 'ned'] : ['false', 'true'];
      input = h('select', { name: f.name, id: `dist-f-${f.name}`, 'data-testid': `dist-f-${f.name}` });
      for (const o of opts) input.append(h('option', { value: o }, o));
    } else {
      input = h('input', {
        type: 'text', name: f.name, id: `dist-f-${f.name}`, 'data-testid': `dist-f-${f.name}`,
        inputmode: f.type === 'number' ? 'decimal' : undefined, spellcheck: 'false',
      }); // prettier-ignore
    }
    input.value = f.value;
    customFields.append(
      h('label', { class: 'field', for: `dist-f-${f.name}` }, h('span', {}, f.label), input, f.unit ? h('span', { class: 'unit' }, f.unit) : ''),
    );
  }
}
selKind.addEventListener('change', renderCustomFields);
btnAddCustom.addEventListener('click', () => {
  const values: Record<string, string> = {};
  customFields.querySelectorAll<HTMLInputElement | HTMLSelectElement>('[name]').forEach((i) => (values[i.name] = i.value));
  void addDisturbance(bodyFromForm(selKind.value, values), selKind.value, 'dist-custom');
});
btnClearAll.addEventListener('click', async () => {
  if (!(await confirmAction('Remove all disturbances', 'Remove every active and pending disturbance?', 'Remove all'))) return;
  await command('dist-list', 'clear disturbances', () => api.clearDisturbances());
});

function sendArm(): void {
  const q = armSliders.map((s) => Number(s.input.value));
  void command('arm', 'arm target', () => api.setArm(q), btnArmSend);
}
btnArmSend.addEventListener('click', sendArm);
async function armPreset(name: string): Promise<void> {
  const ack = await command('arm', `arm preset ${name}`, () => api.armPreset(name));
  if (ack && arm.presets[name]) arm.presets[name].forEach((v, i) => armSliders[i] && (armSliders[i].input.value = String(v)));
  armSliders.forEach((s) => setText(s.value, `${Number(s.input.value).toFixed(0)}°`));
}

btnRun.addEventListener('click', () => toggleRun());
function toggleRun(): Promise<unknown> {
  return command('sim', latestRunning ? 'pause' : 'start', () => (latestRunning ? api.pause() : api.start()), btnRun);
}
btnReset.addEventListener('click', async () => {
  if (!(await confirmAction('Reset the simulation', 'Back to the scenario’s initial state at sim time 0? The plots restart.', 'Reset'))) return;
  await command('sim', 'reset', () => api.reset(), btnReset);
  for (const f of spFields) f.dirty = false;
  void loadSetpoints(); // reset drops the operator's setpoints (docs/api.md)
});
btnStep.addEventListener('click', () => command('sim', 'step', () => api.step(100), btnStep));
selScale.addEventListener('change', () => {
  const v = selScale.value === 'max' ? null : Number(selScale.value);
  void command('sim', 'time scale', () => api.setTimeScale(v));
});
btnLoad.addEventListener('click', async () => {
  const name = selScenario.value;
  if (!name) return;
  if (!(await confirmAction('Load scenario', `Load “${name}”? This resets the simulation.`, 'Load'))) return;
  await command('sim', `load ${name}`, () => api.loadScenario(name), btnLoad);
  for (const f of spFields) f.dirty = false;
  scenarioShown = '';
  void loadSetpoints();
});
selScenario.addEventListener('change', () => {
  const opt = selScenario.selectedOptions[0];
  setText($('#scenario-desc'), opt?.title ?? '');
});
chkCompare.addEventListener('change', async () => {
  const want = chkCompare.checked;
  chkCompare.checked = !want; // reflects the server until confirmed
  const text = want
    ? 'Run PID, ASMC and NDO-ASMC side by side? The run restarts at sim time 0 from the scenario’s initial state.'
    : 'Back to one plant? The run restarts at sim time 0.';
  if (!(await confirmAction(want ? 'Compare mode' : 'Leave compare mode', text, want ? 'Compare' : 'Single plant', false))) return;
  const ack = await command('controllers', 'compare mode', () => api.setCompare(want));
  if (ack) chkCompare.checked = want;
});

// plot toolbar
selWindow.addEventListener('change', () => {
  if (!plots) return;
  plots.view.windowS = Number(selWindow.value);
  plots.invalidate();
});
btnFreeze.addEventListener('click', () => setFrozen(plots?.view.follow ?? false));
function setFrozen(frozen: boolean): void {
  if (!plots) return;
  plots.view.follow = !frozen;
  if (!frozen) scrollback.value = '1000';
  btnFreeze.textContent = frozen ? 'Live' : 'Freeze plots';
  btnFreeze.classList.toggle('primary', frozen);
  setText(scrollLabel, frozen ? `t ≤ ${fmt(plots.view.endT, 1)} s` : 'live');
  plots.invalidate();
}
scrollback.addEventListener('input', () => {
  if (!plots) return;
  const [t0, t1] = plots.history();
  const f = Number(scrollback.value) / 1000;
  if (f >= 0.999) return setFrozen(false);
  plots.view.follow = false;
  plots.view.endT = Math.max(t0 + Math.min(plots.view.windowS, t1 - t0), t0 + f * (t1 - t0));
  btnFreeze.textContent = 'Live';
  btnFreeze.classList.add('primary');
  setText(scrollLabel, `t ≤ ${fmt(plots.view.endT, 1)} s`);
  plots.invalidate();
});

// keyboard shortcuts (not while typing in a field or with a dialog open)
document.addEventListener('keydown', (e) => {
  const t = e.target as HTMLElement;
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA' || t.isContentEditable)) return;
  if (document.querySelector('.dialog-backdrop')) return;
  const k = e.key;
  let handled = true;
  if (k === ' ') void toggleRun();
  else if (k === 'w' || k === 'W' || k === 'ArrowUp') nudge(spDepth, -1);
  else if (k === 's' || k === 'S' || k === 'ArrowDown') nudge(spDepth, +1);
  else if (k === 'a' || k === 'A' || k === 'ArrowLeft') nudge(spHeading, -1);
  else if (k === 'd' || k === 'D' || k === 'ArrowRight') nudge(spHeading, +1);
  else if (k === 'q' || k === 'Q') nudge(spSurge, -1);
  else if (k === 'e' || k === 'E') nudge(spSurge, +1);
  else if (k === '1' || k === '2' || k === '3') {
    const m = MODES[Number(k) - 1];
    void setMode('depth', m).then(() => setMode('heading', m));
  } else if (k === 'c' || k === 'C') chkCompare.click();
  else handled = false;
  if (handled) e.preventDefault();
});

// ---------------------------------------------------------------- server state
function syncSetpointInputs(force = false): void {
  if (!session?.setpoints) return;
  for (const f of spFields) {
    if (!force && (f.dirty || document.activeElement === f.input)) continue;
    const v = session.setpoints[f.key];
    if (typeof v === 'number' && String(v) !== f.input.value) f.input.value = String(Math.round(v * 1000) / 1000);
  }
}

function applyRanges(): void {
  for (const f of spFields) {
    const [lo, hi] = ranges[f.key];
    f.input.min = String(lo);
    f.input.max = String(hi);
    setText(f.range, `${lo} … ${hi}`);
  }
}
applyRanges();

async function loadSetpoints(): Promise<void> {
  try {
    const info = await api.setpoints();
    ranges = info.ranges;
    applyRanges();
    if (session) session.setpoints = info.setpoints;
    else for (const f of spFields) f.input.value = String(info.setpoints[f.key]);
    syncSetpointInputs(true);
  } catch {
    /* the link state shows outages */
  }
}

/** absolute sim time at which each pending disturbance starts (GET /api/disturbances) */
const distStarts = new Map<string, number>();
let stateInFlight = false;
async function refreshState(): Promise<void> {
  if (stateInFlight) return;
  stateInFlight = true;
  try {
    const st = await api.state();
    onSessionState(st);
    if ((st.disturbances ?? []).some((d) => !d.active)) {
      const list = await api.disturbances();
      distStarts.clear();
      for (const d of list) if (typeof d.t_on === 'number') distStarts.set(d.id, d.t_on);
    }
  } catch {
    /* shown by the link state */
  } finally {
    stateInFlight = false;
  }
}

let scenarioShown = '';
/** Show the loaded scenario in the picker (until the operator picks another one). */
function syncScenarioSelect(): void {
  const name = session?.scenario;
  if (!name || scenarioShown === name || document.activeElement === selScenario) return;
  if (!selScenario.querySelector(`option[value="${CSS.escape(name)}"]`)) return;
  selScenario.value = name;
  scenarioShown = name;
  setText($('#scenario-desc'), selScenario.selectedOptions[0]?.title ?? '');
}

function onSessionState(st: SessionState): void {
  const prevScenario = session?.scenario;
  session = { ...session, ...st } as SessionState;
  conn.setSessionState(session);
  if (st.scenario) {
    setText(el.scenario, st.scenario);
    if (st.scenario !== prevScenario) scenarioShown = '';
    syncScenarioSelect();
  }
  if (ENCODING === 'binary' || !latestFrame) {
    if (Array.isArray(st.disturbances)) latestDisturbances = st.disturbances;
  }
  if (latestTimeScale === undefined || ENCODING === 'binary') latestTimeScale = st.time_scale;
  if (chkCompare.checked !== !!st.compare && !document.querySelector('.dialog-backdrop')) chkCompare.checked = !!st.compare;
  const vu = (st as Record<string, unknown>).viewer_url;
  if (vu !== undefined && viewerUrl === undefined) setViewer(vu as string | null);
  syncSetpointInputs();
  hudDirty = true;
}

async function loadStatic(): Promise<void> {
  try {
    const list = await api.scenarios();
    selScenario.textContent = '';
    for (const s of list) selScenario.append(h('option', { value: s.name, title: s.description }, s.name));
    scenarioShown = '';
    syncScenarioSelect();
  } catch {
    /* retried on reconnect */
  }
  try {
    arm = await api.arm();
  } catch {
    /* defaults from docs stand */
  }
  buildArm();
  plots?.invalidate();
  await loadSetpoints();
  await refreshState();
  if (viewerUrl === undefined) {
    try {
      const u = await api.viewer();
      if (u !== undefined) setViewer(u);
    } catch {
      /* fall back below */
    }
    if (viewerUrl === undefined) setViewer(`${location.protocol}//${location.hostname}:8080`);
  }
}

function setViewer(url: string | null): void {
  viewerUrl = url;
  viewerBody.textContent = '';
  if (!url) {
    viewerBody.append(h('div', { class: 'muted' }, '3D view disabled on this server (UVMS_VIEWER_PORT=0).'));
    viewerPop.classList.add('disabled');
    viewerPop.removeAttribute('href');
    return;
  }
  viewerPop.classList.remove('disabled');
  viewerPop.setAttribute('href', url);
  const show = () => {
    viewerBody.textContent = '';
    viewerBody.append(h('iframe', { src: url, title: '3D view (viser)', id: 'viewer-frame', allow: 'fullscreen' }));
  };
  viewerBody.textContent = '';
  viewerBody.append(h('div', { class: 'muted' }, `looking for the 3D view at ${url}…`));
  // An iframe cannot tell "nothing listens there"; probe first (opaque no-cors request).
  fetch(url, { mode: 'no-cors', cache: 'no-store' }).then(show, () => {
    viewerBody.textContent = '';
    const retry = h('button', { class: 'btn small' }, 'retry');
    retry.addEventListener('click', () => setViewer(url));
    viewerBody.append(h('div', { class: 'muted viewer-msg' }, `No 3D view at ${url} (the server may run without it). `, retry));
  });
}

// ---------------------------------------------------------------- telemetry
function onHello(hl: Hello): void {
  hello = hl;
  channelIndex = new Map(hl.channels.map((c, i) => [c, i]));
  const wanted = plottedChannels(defs, HUD_CHANNELS).filter((c) => channelIndex.has(c));
  const cap = Math.max(1000, Math.ceil(HISTORY_S * Math.max(1, hl.rate_hz || 50)));
  if (!store || store.capacity !== cap || store.channels.join() !== wanted.join()) {
    store = new TelemetryStore(wanted, cap, 3);
    plotGrid.textContent = '';
    plots = new PlotManager(plotGrid, store, defs);
    plots.view.windowS = Number(selWindow.value);
    prevModes = '';
  }
  store.bindSource(hl.channels);
  alerts.resetCounters();
  if (alerts.clear('link')) alerts.note('info', 'Reconnected to telemetry');
  everConnected = true;
  renderAlerts();
  void loadStatic();
}

function onFrame(f: Frame): void {
  if (!store || !plots) return;
  latestFrame = f;
  const n = f.plants.length;
  if (plantVals.length !== n) plantVals = new Array(n);
  for (let p = 0; p < n; p++) {
    plantVals[p] = f.plants[p].values;
    let copy = latestValues[p];
    if (!copy || copy.length !== f.plants[p].values.length) copy = latestValues[p] = new Float64Array(f.plants[p].values.length);
    copy.set(f.plants[p].values);
    const meta = (latestMeta[p] ??= { label: '', modes: { depth: '', heading: '' } });
    meta.label = f.plants[p].label;
    meta.modes.depth = f.plants[p].modes.depth;
    meta.modes.heading = f.plants[p].modes.heading;
  }
  latestMeta.length = n;
  latestValues.length = n;
  const cleared = store.push(f.sim_time, plantVals);
  if (cleared) {
    plots.clearMarkers();
    prevModes = '';
  }
  // layout and mode switches (cheap check; rebuilds plots only on a change)
  let key = '';
  for (const m of latestMeta) key += `${m.label}:${m.modes.depth}:${m.modes.heading}|`;
  if (key !== prevModes) {
    const old = prevModes;
    prevModes = key;
    plots.setLayout({ plants: latestMeta.map((m) => ({ label: m.label, modes: { ...m.modes } })) });
    if (old && n === 1 && !cleared) {
      const [d, hd] = [latestMeta[0].modes.depth, latestMeta[0].modes.heading];
      plots.addMarker(f.sim_time, `→ ${modeName(d)}${hd !== d ? ' / ' + modeName(hd) : ''}`, modeColor(d));
      alerts.note('info', `Controllers: depth ${modeName(d)}, heading ${modeName(hd)}`, f.sim_time);
    }
  }
  latestRunning = f.running;
  latestCompare = f.compare;
  if (f.time_scale !== undefined) latestTimeScale = f.time_scale;
  if (f.disturbances) latestDisturbances = f.disturbances;
  alerts.evaluate(f, channelIndex);
  if (plots.view.follow || cleared) plots.invalidate(); // a frozen view does not redraw
  hudDirty = true;
}

function onLink(s: LinkStats): void {
  if (s.state === 'reconnecting' && everConnected) {
    alerts.raise('link', 'critical', `Connection lost — reconnecting (attempt ${s.attempt}, next in ${(s.retryInMs / 1000).toFixed(1)} s)`);
    renderAlerts();
  }
  renderLink();
}

const defs = plotDefs(
  () => arm.effort_Nm,
  () => thrustLimits,
);
const conn = new TelemetryConnection(() => telemetryUrl(location, ENCODING), {
  onHello,
  onFrame,
  onState: onSessionState,
  onLinkChange: onLink,
  onServerError: (m) => {
    alerts.note('warning', `Telemetry server: ${m}`);
    renderAlerts();
  },
});

// ---------------------------------------------------------------- rendering
function renderLink(): void {
  const s = conn.stats;
  const age = s.lastFrameAt ? performance.now() - s.lastFrameAt : NaN;
  const stale = s.state === 'open' && age > 2000;
  let label: string = s.state;
  if (s.state === 'open') label = stale ? 'stalled' : 'connected';
  else if (s.state === 'reconnecting') {
    const left = Math.max(0, s.retryInMs);
    label = `reconnecting (attempt ${s.attempt}, ${(left / 1000).toFixed(1)} s)`;
  }
  setText(el.link, label);
  el.link.className = `pill link-${s.state === 'open' ? (stale ? 'stale' : 'ok') : s.state === 'reconnecting' ? 'bad' : 'wait'}`;
  el.link.dataset.state = s.state === 'open' && !stale ? 'connected' : s.state;
  const dropped = s.gaps + (s.serverDropped ? ` (server ${s.serverDropped})` : '');
  setText(
    el.linkStats,
    s.state === 'open' || s.frames
      ? `age ${Number.isFinite(age) ? age.toFixed(0) : '—'} ms · latency ${Number.isFinite(s.latencyMs) ? s.latencyMs.toFixed(0) : '—'} ms · ${s.rateHz.toFixed(0)} Hz · lost ${dropped}${s.decodeErrors ? ` · decode errors ${s.decodeErrors}` : ''}`
      : '',
  );
}

function renderStatus(): void {
  const f = latestFrame;
  if (!f) return;
  setText(el.simTime, `${f.sim_time.toFixed(2)} s`);
  setText(el.runState, f.running ? 'running' : 'paused');
  el.runState.className = `pill ${f.running ? 'link-ok' : 'link-stale'}`;
  setText(btnRun, f.running ? 'Pause' : 'Resume');
  btnStep.toggleAttribute('disabled', f.running);
  const ts = latestTimeScale;
  setText(el.timeScale, ts === null ? 'max' : ts === undefined ? '—' : `${ts}×`);
  const want = ts === null ? 'max' : ts === undefined ? '' : String(ts);
  if (want && selScale.value !== want && document.activeElement !== selScale) {
    if (!selScale.querySelector(`option[value="${want}"]`)) selScale.append(h('option', { value: want }, `${want}×`));
    selScale.value = want;
  }
  const rtf = f.health?.real_time_factor;
  setText(el.rtf, rtf === undefined ? '—' : rtf.toFixed(2));
  const m0 = latestMeta[0];
  const compare = latestCompare || latestMeta.length > 1;
  const dm = compare ? 'compare' : (m0?.modes.depth ?? session?.modes.depth ?? '?');
  const hm = compare ? 'compare' : (m0?.modes.heading ?? session?.modes.heading ?? '?');
  setText(el.modeDepth, compare ? 'PID · ASMC · NDO-ASMC' : modeName(dm));
  setText(el.modeHeading, compare ? 'PID · ASMC · NDO-ASMC' : modeName(hm));
  el.modeDepth.style.setProperty('--mode-color', modeColor(dm));
  el.modeHeading.style.setProperty('--mode-color', modeColor(hm));
  el.modeDepth.dataset.mode = dm;
  el.modeHeading.dataset.mode = hm;
  setText(el.compareBadge, compare ? 'compare ×3' : 'single');
  el.compareBadge.classList.toggle('on', compare);
  for (const ch of ['depth', 'heading'] as const) {
    const cur = compare ? '' : ch === 'depth' ? dm : hm;
    document.querySelectorAll<HTMLElement>(`#modes-${ch} .seg-btn`).forEach((b) => {
      b.toggleAttribute('disabled', compare);
      b.title = compare ? 'controllers are fixed in compare mode' : '';
      b.classList.toggle('active', b.dataset.mode === cur);
      b.setAttribute('aria-checked', String(b.dataset.mode === cur));
    });
  }
}

function val(p: number, ch: string): number {
  const i = channelIndex.get(ch);
  const v = latestValues[p];
  return i === undefined || !v ? NaN : v[i];
}

function renderHud(): void {
  if (!latestValues.length) return;
  const sp = session?.setpoints;
  const cells: [string, string, string, number, number][] = [
    ['depth', 'depth_m', 'depth_setpoint_m', 3, sp?.depth ?? NaN],
    ['heading', 'heading_deg', 'heading_setpoint_deg', 1, sp?.heading_deg ?? NaN],
    ['pitch', 'pitch_deg', '', 2, 0],
    ['roll', 'roll_deg', '', 2, 0],
  ];
  for (const [key, ch, spCh, digits, spFallback] of cells) {
    const c = hudCells[key];
    setText(c.value, fmt(val(0, ch), digits));
    const spv = spCh ? val(0, spCh) : NaN;
    setText(c.sp, spCh ? `setpoint ${fmt(Number.isFinite(spv) ? spv : spFallback, digits)}` : 'setpoint 0 (passive)');
    c.value.dataset.value = String(val(0, ch));
    if (latestMeta.length > 1) {
      let s = '';
      for (let p = 0; p < latestMeta.length; p++) s += `${modeName(latestMeta[p].label)} ${fmt(val(p, ch), digits)}   `;
      setText(c.extra, s.trim());
      c.extra.style.display = '';
    } else if (c.extra.textContent) {
      c.extra.textContent = '';
    }
  }
  // arm actuals next to the sliders
  armSliders.forEach((s, i) => {
    const q = val(0, `joint_${i + 1}_deg`);
    const tau = val(0, `joint_torque_${i + 1}_Nm`);
    const lim = arm.effort_Nm[i] ?? NaN;
    setText(s.actual, `${fmt(q, 0)}° ${fmt(tau, 1)}/${fmt(lim, 0)} N·m`);
    s.actual.classList.toggle('warn', Math.abs(tau) >= 0.95 * lim);
  });
}

const distRows = new Map<string, { li: HTMLElement; state: HTMLElement; rem: HTMLElement }>();
const distEmpty = h('li', { class: 'muted empty' }, 'none');
/** Keyed update: rows (and their remove buttons) stay put while their text changes. */
function renderDisturbances(): void {
  const list = latestDisturbances;
  const seen = new Set<string>();
  for (const d of list) {
    seen.add(d.id);
    let row = distRows.get(d.id);
    if (!row) {
      const rm = h('button', { class: 'btn small', 'aria-label': `remove ${d.id}`, 'data-testid': `dist-remove-${d.id}`, title: 'remove' }, '✕');
      rm.addEventListener('click', () => command('dist-list', `remove ${d.id}`, () => api.removeDisturbance(d.id)));
      const state = h('span', { class: 'dist-state' });
      const rem = h('span', { class: 'dist-rem' });
      const li = h(
        'li',
        { 'data-dist-id': d.id },
        h('span', { class: 'dist-name' }, h('span', { class: 'dist-id', title: d.id }, d.id), h('span', { class: 'dist-kind' }, d.kind)),
        state,
        rem,
        rm,
      );
      row = { li, state, rem };
      distRows.set(d.id, row);
    }
    const ended = !d.active && d.remaining_s !== null && d.remaining_s <= 0;
    const st = d.active ? 'active' : ended ? 'ended' : 'pending';
    row.li.className = st;
    setText(row.state, st);
    const startsAt = distStarts.get(d.id);
    const simNow = latestFrame?.sim_time ?? NaN;
    let rem: string;
    if (st === 'pending' && startsAt !== undefined && startsAt > simNow) rem = `starts in ${(startsAt - simNow).toFixed(0)} s`;
    else if (d.remaining_s == null) rem = d.active ? 'open-ended' : '—';
    else rem = `${Math.max(0, d.remaining_s).toFixed(0)} s left`;
    setText(row.rem, rem);
  }
  for (const [id, row] of distRows)
    if (!seen.has(id)) {
      row.li.remove();
      distRows.delete(id);
    }
  // keep server order
  let prev: Element | null = null;
  for (const d of list) {
    const li = distRows.get(d.id)!.li;
    if ((prev ? prev.nextElementSibling : distList.firstElementChild) !== li) {
      if (prev) prev.after(li);
      else distList.prepend(li);
    }
    prev = li;
  }
  if (!list.length && !distEmpty.isConnected) distList.append(distEmpty);
  else if (list.length && distEmpty.isConnected) distEmpty.remove();
}

let alertsVersion = -1;
function alertItem(a: Alert, history: boolean): HTMLElement {
  const when = new Date(a.firstAt).toLocaleTimeString();
  const simT = Number.isFinite(a.simTime) ? ` · t=${a.simTime.toFixed(1)} s` : '';
  const ack =
    !history && (a.key === 'overruns' || a.key === 'dropped' || a.key === 'resyncs')
      ? h('button', { class: 'btn small', onclick: () => (alerts.acknowledge(a.key), renderAlerts()) }, 'ack')
      : '';
  return h(
    'li',
    { class: `alert sev-${a.severity}${a.active ? ' on' : ''}`, 'data-alert': a.key },
    h('span', { class: 'sev' }, a.severity),
    h('span', { class: 'msg' }, a.message + (a.count > 1 ? ` ×${a.count}` : '')),
    h('span', { class: 'when muted' }, when + simT),
    ack,
  );
}
function renderAlerts(): void {
  if (alerts.version === alertsVersion) return;
  alertsVersion = alerts.version;
  const act = alerts.active;
  alertActive.textContent = '';
  if (!act.length) alertActive.append(h('li', { class: 'muted empty' }, 'no active alerts'));
  for (const a of act) alertActive.append(alertItem(a, false));
  alertHistory.textContent = '';
  for (const a of alerts.history.slice(0, 60)) alertHistory.append(alertItem(a, true));
  const crit = act.some((a) => a.severity === 'critical');
  setText(el.alertCount, `${act.length} alert${act.length === 1 ? '' : 's'}`);
  el.alertCount.className = `pill ${crit ? 'link-bad' : act.length ? 'link-stale' : ''}`;
}

let lastSlow = 0;
const perf = { renders: 0, renderMsAvg: 0, renderMsMax: 0 };
function frameLoop(now: number): void {
  const t0 = performance.now();
  if (plots?.render()) {
    // uPlot draws in a microtask queued by setData; ours runs after it
    queueMicrotask(() => {
      const dt = performance.now() - t0;
      perf.renders++;
      perf.renderMsAvg += (dt - perf.renderMsAvg) * (perf.renders < 20 ? 1 / perf.renders : 0.05);
      perf.renderMsMax = Math.max(perf.renderMsMax, dt);
    });
  }
  if (hudDirty) {
    hudDirty = false;
    renderStatus();
    renderHud();
  }
  if (now - lastSlow > 200) {
    lastSlow = now;
    conn.measureRate();
    renderLink();
    renderDisturbances();
    renderAlerts();
    if (plots && !plots.view.follow) setText(scrollLabel, `t ≤ ${fmt(plots.view.endT, 1)} s`);
  }
  requestAnimationFrame(frameLoop);
}

// ---------------------------------------------------------------- debug hook (read-only)
function channelsOf(p: number): Record<string, number> | null {
  if (!hello || !latestValues[p]) return null;
  const out: Record<string, number> = {};
  hello.channels.forEach((c, i) => (out[c] = latestValues[p][i]));
  return out;
}
const hook = {
  get connected(): boolean {
    return conn.stats.state === 'open';
  },
  get link(): LinkStats {
    return { ...conn.stats };
  },
  get hello(): Hello | null {
    return hello ? structuredClone(hello) : null;
  },
  get state(): SessionState | null {
    return session ? structuredClone(session) : null;
  },
  get simTime(): number {
    return latestFrame?.sim_time ?? NaN;
  },
  get running(): boolean {
    return latestRunning;
  },
  get plants(): { label: string; modes: { depth: string; heading: string } }[] {
    return latestMeta.map((m) => ({ label: m.label, modes: { ...m.modes } }));
  },
  /** newest channel values of plant p (default 0) */
  latest(p = 0): Record<string, number> | null {
    return channelsOf(p);
  },
  get disturbances(): DisturbanceInfo[] {
    return structuredClone(latestDisturbances);
  },
  plots() {
    return plots?.describe() ?? [];
  },
  get xRange(): [number, number] {
    return plots ? plots.xRange : [0, 0];
  },
  alerts() {
    return alerts.active.map((a) => ({ key: a.key, severity: a.severity, message: a.message }));
  },
  get viewerUrl(): string | null | undefined {
    return viewerUrl;
  },
  /** plot redraw cost: count, moving average and max (ms) */
  get perf() {
    return { ...perf };
  },
  get bufferedSamples(): number {
    return store?.length ?? 0;
  },
};
Object.defineProperty(window, '__uvms', { value: Object.freeze(hook), writable: false, configurable: false });

// ---------------------------------------------------------------- start
renderCustomFields();
buildArm();
renderDisturbances();
renderAlerts();
conn.start();
requestAnimationFrame(frameLoop);
setInterval(() => void refreshState(), 2000);
void refreshState();
