import { describe, expect, it } from 'vitest';
import { plotDefs } from '../src/plotdefs';
import { MODE_COLORS, modeColor, modeName } from '../src/modes';
import { isSignalName, JOINTS, perJoint, perThruster, signal, SIGNALS, signalUnit, THRUSTERS } from '../src/signals';

describe('the page signal catalogue (generated from the server)', () => {
  it('checks names built at run time against the catalogue', () => {
    expect(signal('thrust_2_N')).toBe('thrust_2_N');
    expect(() => signal('thrust_9_N')).toThrow(/no signal thrust_9_N/);
    expect(perThruster((i) => `sat_${i}`)).toHaveLength(THRUSTERS);
    expect(perJoint((i) => `joint_${i}_deg`)).toHaveLength(JOINTS);
  });

  it("every plotted key is a catalogue signal, the thruster and joint panels one series per the vehicle's", () => {
    const defs = plotDefs(() => [], () => null);
    for (const d of defs) for (const s of d.signals) expect(isSignalName(s.key), s.key).toBe(true);
    const byId = Object.fromEntries(defs.map((d) => [d.id, d]));
    expect(byId.thrusters.signals.filter((s) => !s.singleOnly)).toHaveLength(THRUSTERS);
    expect(byId.torques.signals).toHaveLength(JOINTS);
  });

  it("shows the catalogue's units", () => {
    expect(SIGNALS.find((s) => s.name === 'tau_n_Nm')?.unit).toBe('N*m');
    expect(['depth_m', 'heading_deg', 'r_dps', 'tau_n_Nm', 'sigma_heading', 'sat_1'].map(signalUnit)).toEqual(['m', '°', '°/s', 'N·m', 'rad/s', '']);
  });

  it('takes mode colours and labels from the generated module', () => {
    expect(modeColor('asmc')).toBe(MODE_COLORS.asmc);
    expect(modeName('ndo-asmc')).toBe('NDO-ASMC');
    expect(modeColor('main')).toBe('#c8d0da');
  });
});
