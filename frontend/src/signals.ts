// The page's view of the signal catalogue (generated from the server's sim/uvms/signals.py into
// ./generated/signals.ts): names checked against it, per-thruster and per-joint names, units.

import { JOINTS, SIGNAL_NAMES, SIGNALS, THRUSTERS, type SignalName } from './generated/signals';

export { JOINTS, SIGNAL_NAMES, SIGNALS, THRUSTERS, type SignalName };

const KNOWN = new Set<string>(SIGNAL_NAMES);
export const isSignalName = (name: string): name is SignalName => KNOWN.has(name);

/** A name built at run time (`thrust_${i}_N`), checked against the catalogue: a typo throws
 *  where the page is built instead of plotting nothing. */
export function signal(name: string): SignalName {
  if (!isSignalName(name)) throw new Error(`no signal ${name} in the catalogue`);
  return name;
}

/** 1..n */
const ordinals = (n: number): number[] => Array.from({ length: n }, (_, k) => k + 1);
/** thruster numbers 1..THRUSTERS and joint numbers 1..JOINTS, as the signal names count them */
export const THRUSTER_NUMBERS: readonly number[] = ordinals(THRUSTERS);
export const JOINT_NUMBERS: readonly number[] = ordinals(JOINTS);
export const perThruster = (name: (i: number) => string): SignalName[] => THRUSTER_NUMBERS.map((i) => signal(name(i)));
export const perJoint = (name: (i: number) => string): SignalName[] => JOINT_NUMBERS.map((i) => signal(name(i)));

const DISPLAY: Record<string, string> = { deg: '°', 'deg/s': '°/s', 'N*m': 'N·m', '1': '' };
/** A unit as the page shows it ('' for dimensionless). */
export const displayUnit = (u: string): string => DISPLAY[u] ?? u;
const UNITS = new Map<string, string>(SIGNALS.map((s) => [s.name, displayUnit(s.unit)]));
/** The display unit of a signal (the catalogue's), '' for dimensionless ones and unknown names. */
export const signalUnit = (name: string): string => UNITS.get(name) ?? '';
