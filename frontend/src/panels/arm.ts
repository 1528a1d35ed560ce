// Manipulator panel: one slider per joint within the server's joint limits, the server's arm
// presets, and each joint's angle and torque (against its effort limit) for the plant shown.

import { errorSlot, fmt, h, panel, setText } from '../dom';
import { shownPlant, value, type PageState } from '../state';
import type { PanelContext } from './context';

interface Slider {
  input: HTMLInputElement;
  value: HTMLElement;
  actual: HTMLElement;
  effort: number;
}

export interface ArmPanel {
  el: HTMLElement;
}

export function armPanel(ctx: PanelContext): ArmPanel {
  const { store, api, run } = ctx;
  const slot = errorSlot('arm');
  const rowsBox = h('div', { class: 'arm-rows' });
  const presetsBox = h('div', { class: 'row' });
  const btnSend = h('button', { class: 'btn primary', id: 'arm-send', 'data-testid': 'arm-send' }, 'Move arm');
  const el = panel('Manipulator', 'panel-arm', rowsBox, h('div', { class: 'row' }, btnSend, presetsBox), slot);
  let sliders: Slider[] = [];
  let built = '';

  const showValue = (s: Slider) => setText(s.value, `${Number(s.input.value).toFixed(0)}°`);
  const send = () => {
    const q = sliders.map((s) => Number(s.input.value));
    void run(slot, 'arm target', () => api.setArm(q), btnSend);
  };
  btnSend.addEventListener('click', send);
  const preset = async (name: string) => {
    const ack = await run(slot, `arm preset ${name}`, () => api.armPreset(name));
    if (!ack) return;
    try {
      store.set({ arm: await api.arm() }); // the preset's targets, as the server set them
    } catch {
      /* the link state shows outages */
    }
  };

  const build = (s: Readonly<PageState>) => {
    const joints = s.caps?.joints ?? [];
    const key = JSON.stringify([joints, s.caps?.arm_presets, s.arm?.presets]);
    if (key !== built) {
      built = key;
      rowsBox.textContent = '';
      sliders = joints.map((j, i) => {
        const input = h('input', {
          type: 'range', min: j.lower_deg.toFixed(1), max: j.upper_deg.toFixed(1), step: '1', id: `arm-q${i + 1}`,
          'data-testid': `arm-q${i + 1}`, 'aria-label': `joint ${i + 1} target`,
        }); // prettier-ignore
        const sl: Slider = { input, value: h('span', { class: 'arm-val' }), actual: h('span', { class: 'arm-act muted' }, ''), effort: j.effort_Nm };
        input.addEventListener('input', () => showValue(sl));
        input.addEventListener('change', send);
        rowsBox.append(
          h(
            'div',
            { class: 'arm-row' },
            h('label', { for: `arm-q${i + 1}` }, `q${i + 1} ${j.name}`),
            h('span', { class: 'range' }, `${j.lower_deg.toFixed(0)}…${j.upper_deg.toFixed(0)}°`),
            input,
            sl.value,
            sl.actual,
          ),
        );
        return sl;
      });
      presetsBox.textContent = '';
      for (const name of s.caps?.arm_presets ?? []) {
        const angles = s.arm?.presets[name];
        const b = h('button', { class: 'btn', 'data-testid': `arm-preset-${name}`, title: angles ? angles.join(', ') + '°' : name }, name);
        b.addEventListener('click', () => void preset(name));
        presetsBox.append(b);
      }
    }
    const target = s.arm?.target_deg.length ? s.arm.target_deg : (s.session?.arm?.target_deg ?? []);
    sliders.forEach((sl, i) => {
      if (target[i] !== undefined && document.activeElement !== sl.input) sl.input.value = String(target[i]);
      showValue(sl);
    });
  };
  store.subscribe(['caps', 'arm'], build);

  store.subscribe(['latest', 'hudPlant', 'plants'], (s) => {
    const p = shownPlant(s);
    sliders.forEach((sl, i) => {
      const tau = value(s, p, `joint_torque_${i + 1}_Nm`);
      setText(sl.actual, `${fmt(value(s, p, `joint_${i + 1}_deg`), 0)}° ${fmt(tau, 1)}/${fmt(sl.effort, 0)} N·m`);
      sl.actual.classList.toggle('warn', Math.abs(tau) >= 0.95 * sl.effort);
    });
  });
  return { el };
}
