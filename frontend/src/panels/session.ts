// Simulation panel: run/pause, step, reset, time scale, scenario picker; markers: a note field
// and a Marker button (key M puts the cursor in the field; Enter drops it, Escape leaves).

import { showError } from '../commands';
import { confirmAction } from '../dialog';
import { $, errorSlot, h, panel, setText } from '../dom';
import type { PanelContext } from './context';

const SCALES: [string, string][] = [['0.5', '0.5×'], ['1', '1×'], ['2', '2×'], ['5', '5×'], ['10', '10×'], ['20', '20×'], ['max', 'max']]; // prettier-ignore

export interface SessionPanel {
  el: HTMLElement;
  toggleRun(): Promise<unknown>;
  /** key M: the cursor into the marker's note field (Enter then drops the marker) */
  dropMarker(): Promise<void>;
}

/** `onRestart` runs after a reset or a scenario load (both drop the operator's setpoints). */
export function sessionPanel(ctx: PanelContext, onRestart: () => void): SessionPanel {
  const { store, api, run } = ctx;
  const btnRun = h('button', { class: 'btn primary', id: 'btn-run', 'data-testid': 'btn-run', title: 'Space' }, 'Pause');
  const btnReset = h('button', { class: 'btn danger', id: 'btn-reset', 'data-testid': 'btn-reset' }, 'Reset');
  const btnStep = h('button', { class: 'btn', id: 'btn-step', title: 'advance 100 physics steps while paused' }, 'Step');
  const selScale = h('select', { id: 'sel-time-scale', 'data-testid': 'time-scale' });
  for (const [v, label] of SCALES) selScale.append(h('option', { value: v }, label));
  selScale.value = '1';
  const selScenario = h('select', { id: 'sel-scenario', 'data-testid': 'scenario' });
  const btnLoad = h('button', { class: 'btn', id: 'btn-load-scenario' }, 'Load');
  const desc = h('div', { class: 'hint', id: 'scenario-desc' });
  const slot = errorSlot('sim');
  const inMarker = h('input', { type: 'text', id: 'marker-note', 'data-testid': 'marker-note', maxlength: 500, autocomplete: 'off', placeholder: 'marker note (optional)', 'aria-label': 'marker note' });
  const btnMarker = h('button', { class: 'btn', type: 'submit', 'data-testid': 'marker-drop', title: 'a marker at the current sim time in the recorded session (key M)' }, 'Marker');
  const markerForm = h('form', { class: 'row marker-row', 'data-testid': 'marker-form' }, inMarker, btnMarker);
  const el = panel(
    'Simulation',
    'panel-sim',
    h('div', { class: 'row' }, btnRun, btnStep, btnReset),
    h('div', { class: 'row' }, h('label', { for: 'sel-time-scale' }, 'time scale'), selScale),
    h('div', { class: 'row' }, h('label', { for: 'sel-scenario' }, 'scenario'), selScenario, btnLoad),
    desc,
    markerForm,
    slot,
  );
  let scenarioShown = '';

  const toggleRun = () => {
    const running = store.state.running;
    return run(slot, running ? 'pause' : 'start', () => (running ? api.pause() : api.start()), btnRun);
  };
  btnRun.addEventListener('click', () => void toggleRun());
  btnStep.addEventListener('click', () => void run(slot, 'step', () => api.step(100), btnStep));
  btnReset.addEventListener('click', async () => {
    if (!(await confirmAction('Reset the simulation', 'Back to the scenario’s initial state at sim time 0? The plots restart.', 'Reset'))) return showError(slot, '');
    await run(slot, 'reset', () => api.reset(), btnReset);
    onRestart(); // reset drops the operator's setpoints (docs/api.md)
  });
  selScale.addEventListener('change', () => {
    const v = selScale.value === 'max' ? null : Number(selScale.value);
    void run(slot, 'time scale', () => api.setTimeScale(v));
  });
  btnLoad.addEventListener('click', async () => {
    const name = selScenario.value;
    if (!name) return;
    if (!(await confirmAction('Load scenario', `Load “${name}”? This resets the simulation.`, 'Load'))) return showError(slot, '');
    await run(slot, `load ${name}`, () => api.loadScenario(name), btnLoad);
    scenarioShown = '';
    onRestart();
  });
  selScenario.addEventListener('change', () => setText(desc, selScenario.selectedOptions[0]?.title ?? ''));

  store.subscribe(['running', 'simTime'], (s) => {
    setText(btnRun, s.running ? 'Pause' : 'Resume');
    btnStep.toggleAttribute('disabled', s.running);
  });
  store.subscribe(['timeScale'], (s) => {
    const want = s.timeScale === null ? 'max' : s.timeScale === undefined ? '' : String(s.timeScale);
    if (!want || selScale.value === want || document.activeElement === selScale) return;
    if (!selScale.querySelector(`option[value="${want}"]`)) selScale.append(h('option', { value: want }, `${want}×`));
    selScale.value = want;
  });
  store.subscribe(['scenarios'], (s) => {
    selScenario.textContent = '';
    for (const sc of s.scenarios) selScenario.append(h('option', { value: sc.name, title: sc.description }, sc.name));
    scenarioShown = '';
  });
  /** Show the loaded scenario in the picker (until the operator picks another one). */
  store.subscribe(['session', 'scenarios'], (s) => {
    const name = s.session?.scenario;
    if (!name || scenarioShown === name || document.activeElement === selScenario) return;
    if (!selScenario.querySelector(`option[value="${CSS.escape(name)}"]`)) return;
    selScenario.value = name;
    scenarioShown = name;
    setText($('#scenario-desc', el), selScenario.selectedOptions[0]?.title ?? '');
  });
  const submitMarker = async () => {
    const note = inMarker.value.trim();
    const r = await run(slot, 'marker', () => api.call('post', '/api/recording/markers', { note }), btnMarker);
    if (!r) return;
    inMarker.value = '';
    inMarker.blur(); // back to the keys

    const t = Number((r as Record<string, unknown>).sim_time);
    ctx.marker(t, note || 'marker', '#d9a400');
    ctx.alerts.note('info', `marker at ${t.toFixed(2)} s${note ? `: ${note}` : ''}`);
  };
  markerForm.addEventListener('submit', (e) => {
    e.preventDefault();
    void submitMarker();
  });
  inMarker.addEventListener('keydown', (e) => {
    if (e.key === 'Escape') inMarker.blur();
  });
  const dropMarker = async () => {
    inMarker.focus();
    inMarker.select();
  };
  return { el, toggleRun, dropMarker };
}
