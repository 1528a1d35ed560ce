// The live plot panels: what each shows (signals of the generated catalogue, by name), apart
// from the plotting mechanism (plots.ts). The signal names are typed by src/generated/signals.ts.

import { isSignalName, JOINT_NUMBERS, perThruster, signal, THRUSTER_NUMBERS, type SignalName } from './signals';

const SETPOINT = '#e6e6e6';

export interface Signal {
  /** a signal of the catalogue (src/generated/signals.ts: a typo does not compile) */
  key: SignalName;
  label: string;
  scale?: 'y' | 'y2';
  dash?: number[];
  width?: number;
  /** colour in single-plant mode; default: the controller colour of `modeChannel` */
  color?: string;
  /** colour by the controller of this channel (single mode) */
  modeChannel?: 'depth' | 'heading';
  /** one series per plant in compare mode (default); false: only plant 0's (setpoints) */
  perPlant?: boolean;
  /** hide in compare mode */
  singleOnly?: boolean;
}

export interface PlotDef {
  id: string;
  title: string;
  y: string;
  y2?: string;
  signals: Signal[];
  /** horizontal limit lines: value, colour, label */
  limits?: () => { value: number; color: string; label?: string }[];
  /** draw saturation marks from these 0/1 channels */
  satKeys?: SignalName[];
  height?: number;
  /** hover help for the panel's title (the glossary) */
  help?: string;
}

/** One colour per thruster and per joint (the same four: T1 and q1 share the first). */
const SERIES_COLORS = ['#f25f5c', '#ffe066', '#4dd0e1', '#b388ff'];
const JOINT_COLORS = SERIES_COLORS;
export const THRUST_COLORS = SERIES_COLORS;

/** The depth channel's and the heading channel's colours where a panel shows both. */
const DEPTH_COLOR = '#4da3ff';
const HEADING_COLOR = '#ffe066';

/** One quantity of both channels: depth on the left axis (solid), heading on the right
 * (dashed). `keys` and `labels`: (depth, heading). */
function bothChannels(
  def: Omit<PlotDef, 'signals' | 'y2'> & { y2: string },
  keys: [SignalName, SignalName],
  labels: [string, string],
): PlotDef {
  return {
    ...def,
    signals: [
      { key: keys[0], label: labels[0], color: DEPTH_COLOR, width: 1.5 },
      { key: keys[1], label: labels[1], scale: 'y2', color: HEADING_COLOR, dash: [5, 3], width: 1.5 },
    ],
  };
}

/** A channel's panel: the measured value in the controller's colour, its setpoint and the
 * shaped reference it tracks (both dashed, once for all plants). */
function tracking(channel: 'depth' | 'heading', title: string, y: string, unit: 'm' | 'deg'): PlotDef {
  return {
    id: channel,
    title,
    y,
    signals: [
      { key: signal(`${channel}_${unit}`), label: channel, modeChannel: channel, width: 2 },
      { key: signal(`${channel}_setpoint_${unit}`), label: 'setpoint', color: SETPOINT, dash: [6, 4], perPlant: false },
      { key: signal(`${channel}_ref_${unit}`), label: 'reference', color: '#8a94a3', dash: [2, 3], perPlant: false },
    ],
  };
}

/** The observer's estimate k̂ of a channel's lumped disturbance against the true k. */
function observer(
  id: string,
  title: string,
  help: string,
  y: string,
  keys: [SignalName, SignalName],
  name: string,
  color: string,
): PlotDef {
  return {
    id,
    title,
    help,
    y,
    signals: [
      { key: keys[0], label: `k̂ ${name}`, color, width: 2 },
      { key: keys[1], label: `k ${name} (true)`, color: SETPOINT, dash: [6, 4], width: 1.5 },
    ],
  };
}

export function plotDefs(effort: () => number[], thrustLimits: () => [number, number] | null): PlotDef[] {
  return [
    tracking('depth', 'Depth', 'depth m (down)', 'm'),
    tracking('heading', 'Heading', 'heading °', 'deg'),
    bothChannels(
      {
        id: 'error',
        title: 'Tracking error e (depth left, heading right)',
        help: 'e: actual − reference (the shaped setpoint the controllers track). Depth error in m (left axis, solid), heading error in ° (right axis, dashed); one colour per plant in compare mode.',
        y: 'depth error m',
        y2: 'heading error °',
      },
      ['depth_error_m', 'heading_error_deg'],
      ['e depth', 'e heading'],
    ),
    {
      id: 'attitude',
      title: 'Pitch and roll',
      y: 'angle °',
      signals: [
        { key: 'pitch_deg', label: 'pitch', color: '#4dd0e1', width: 1.5 },
        { key: 'roll_deg', label: 'roll', color: '#ff80ab', dash: [5, 3], width: 1.5 },
      ],
    },
    observer(
      'observer',
      'Observer, heave: estimate k̂ vs true k',
      "k̂: the nonlinear disturbance observer's estimate of the heave disturbance K, N; k: the true injected one. NDO-ASMC feeds k̂ forward.",
      'heave force N',
      ['k_hat_depth_N', 'k_true_depth_N'],
      'heave',
      DEPTH_COLOR,
    ),
    observer(
      'observer-yaw',
      'Observer, yaw: estimate k̂ vs true k',
      "k̂: the observer's estimate of the yaw disturbance moment, N·m; k: the true injected one.",
      'yaw moment N·m',
      ['k_hat_heading_Nm', 'k_true_heading_Nm'],
      'yaw',
      HEADING_COLOR,
    ),
    {
      id: 'thrusters',
      title: 'Thrusters: command (dashed) and thrust',
      y: 'thrust N',
      signals: THRUSTER_NUMBERS.flatMap((i): Signal[] => [
        { key: signal(`thrust_${i}_N`), label: `T${i}`, color: THRUST_COLORS[i - 1], width: 1.5, dash: i > 2 ? [1, 0] : undefined },
        { key: signal(`thrust_cmd_${i}_N`), label: `T${i} cmd`, color: THRUST_COLORS[i - 1], dash: [4, 3], width: 1, singleOnly: true },
      ]),
      satKeys: perThruster((i) => `sat_${i}`),
      limits: () => {
        const lim = thrustLimits();
        if (!lim) return [];
        const [fwd, rev] = lim;
        return [
          { value: fwd, color: '#f25f5c', label: `max ${fwd} N` },
          { value: -rev, color: '#f25f5c', label: `−${rev} N` },
        ];
      },
    },
    {
      id: 'joints',
      title: 'Arm joint angles (target dashed)',
      y: 'angle °',
      signals: JOINT_NUMBERS.flatMap((i): Signal[] => [
        { key: signal(`joint_${i}_deg`), label: `q${i}`, color: JOINT_COLORS[i - 1], width: 1.5 },
        { key: signal(`joint_target_${i}_deg`), label: `q${i} target`, color: JOINT_COLORS[i - 1], dash: [4, 3], width: 1, perPlant: false },
      ]),
    },
    {
      id: 'torques',
      title: 'Arm joint torques (effort limits)',
      y: 'torque N·m',
      signals: JOINT_NUMBERS.map((i): Signal => ({ key: signal(`joint_torque_${i}_Nm`), label: `τ${i}`, color: JOINT_COLORS[i - 1], width: 1.5 })),
      limits: () => {
        const e = effort();
        const out: { value: number; color: string; label?: string }[] = [];
        e.forEach((v, i) => {
          out.push({ value: v, color: JOINT_COLORS[i % JOINT_COLORS.length], label: i === 0 || v !== e[0] ? `±${v}` : undefined });
          out.push({ value: -v, color: JOINT_COLORS[i % JOINT_COLORS.length] });
        });
        return out;
      },
    },
    bothChannels(
      {
        id: 'sigma',
        title: 'Sliding variable σ',
        help: 'σ = S₂ + ∫(m₁|S₂|^a + m₂|S₂|^b) sat(S₂, Δ) dt, S₂ a velocity error: m/s for depth (left), rad/s for heading (right). ASMC drives it to zero.',
        y: 'σ depth m/s',
        y2: 'σ heading rad/s',
      },
      ['sigma_depth', 'sigma_heading'],
      ['σ depth', 'σ heading'],
    ),
    bothChannels(
      {
        id: 'gain',
        title: 'Adaptive term Ĵ',
        help: 'Ĵ: the adaptive term of ASMC, dĴ/dt = λσ; N for depth (left), N·m for heading (right).',
        y: 'Ĵ depth N',
        y2: 'Ĵ heading N·m',
      },
      ['j_hat_depth_N', 'j_hat_heading_Nm'],
      ['Ĵ depth', 'Ĵ heading'],
    ),
  ];
}

const CUSTOM_COLORS = [DEPTH_COLOR, HEADING_COLOR, '#f25f5c', '#4dd0e1', '#b388ff', '#ff80ab'];

/** The "custom" panel over channels the operator picked (plot chooser); units from the names. */
export function customDef(channels: string[], unit: (ch: string) => string): PlotDef {
  const units = [...new Set(channels.map((c) => unit(c) || '1'))];
  return {
    id: 'custom',
    title: 'Custom: chosen channels',
    help: 'channels picked in "Plots ▾"; one axis, so pick channels of one unit to compare them',
    y: units.join(', '),
    signals: channels.filter(isSignalName).map((key, i) => ({ key, label: `${key}${unit(key) ? ` (${unit(key)})` : ''}`, color: CUSTOM_COLORS[i % CUSTOM_COLORS.length], width: 1.5 })),
  };
}

/** Channels the plots (and the HUD) need stored. */
export function plottedChannels(defs: PlotDef[], extra: string[] = []): string[] {
  const set = new Set<string>(extra);
  for (const d of defs) {
    for (const s of d.signals) set.add(s.key);
    for (const k of d.satKeys ?? []) set.add(k);
  }
  set.delete('t_s');
  return [...set];
}
