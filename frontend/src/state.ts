// The page's state: one typed object in one Store (store.ts). Telemetry, the server's state and
// the operator's view choices all land here; panels render from it and change it through
// commands to the server or `store.set`.

import type { Arm, Range, Scenario, Setpoints } from './api';
import type { Capabilities } from './capabilities';
import type { RecordingStatus } from './recordings';
import { Store } from './store';
import type { DisturbanceInfo, Hello, Modes, SessionState } from './telemetry';

export interface PlantMeta {
  label: string;
  modes: Modes;
}

export interface PageState {
  /** GET /api/capabilities; null until loaded */
  caps: Capabilities | null;
  /** GET /api/state merged with the socket's state messages */
  session: SessionState | null;
  /** allowed setpoint ranges (capabilities, else GET /api/setpoints) */
  ranges: Partial<Record<keyof Setpoints, Range>>;
  arm: Arm | null;
  scenarios: Scenario[];
  hello: Hello | null;
  channels: ReadonlyMap<string, number>;
  simTime: number;
  running: boolean;
  compare: boolean;
  /** null: as fast as possible; undefined: not known yet */
  timeScale: number | null | undefined;
  rtf: number | undefined;
  plants: PlantMeta[];
  /** copies of each plant's newest values, in the hello's channel order */
  latest: Float64Array[];
  disturbances: DisturbanceInfo[];
  /** absolute sim time at which each pending disturbance starts */
  distStarts: Record<string, number>;
  /** the 3D view's address; null: disabled on the server; undefined: not known yet */
  viewerUrl: string | null | undefined;
  /** the plant the big readouts show (index into plants) */
  hudPlant: number;
  /** keyboard shortcuts and gamepad act only while the operator has switched this on (off on load) */
  manualControl: boolean;
  /** age (ms, rounded to 0.1 s) of the newest data while it is stale (stale.ts); null: live */
  staleMs: number | null;
  /** the gamepad pilot (gamepad.ts) */
  pad: { state: 'none' | 'connected' | 'disabled' | 'piloting'; detail: string };
  /** GET /api/recording, with the recorded session's size on disk; null until loaded */
  recording: (RecordingStatus & { bytes: number | null }) | null;
  /** the replay the plots show (replay.ts); null: the plots are live */
  replay: ReplayView | null;
  /** this page's 3D view of the replayed session (replayscene.ts); null: the 3D view is live */
  replayScene: ReplaySceneView | null;
}

/** The replay's own 3D view on the server: `url` once opened; `error` why there is none. */
export interface ReplaySceneView {
  session: string;
  id: string | null;
  url: string | null;
  error: string | null;
}

/** A marker or event on the replay timeline. */
export interface TimelineMark {
  pos: number;
  kind: string;
  summary: string;
  segment: number;
  simTime: number;
}

/** What the replay bar shows. Positions are timeline seconds (segments laid end to end). */
export interface ReplayView {
  session: string;
  name: string;
  /** the session is still being recorded (its timeline grows) */
  recording: boolean;
  length: number;
  position: number;
  segment: number;
  simTime: number;
  speed: number;
  playing: boolean;
  status: 'loading' | 'playing' | 'paused' | 'ended' | 'waiting' | 'error';
  error: string | null;
  marks: TimelineMark[];
  boundaries: number[];
  /** telemetry frames received since the replay was opened */
  frames: number;
}

export type PageStore = Store<PageState>;

export function initialState(): PageState {
  return {
    caps: null,
    session: null,
    ranges: {},
    arm: null,
    scenarios: [],
    hello: null,
    channels: new Map(),
    simTime: NaN,
    running: false,
    compare: false,
    timeScale: undefined,
    rtf: undefined,
    plants: [],
    latest: [],
    disturbances: [],
    distStarts: {},
    viewerUrl: undefined,
    hudPlant: 0,
    manualControl: false,
    staleMs: null,
    pad: { state: 'none', detail: 'no gamepad' },
    recording: null,
    replay: null,
    replayScene: null,
  };
}

export function createPageStore(): PageStore {
  return new Store(initialState());
}

/** Newest value of a channel for plant p (NaN when unknown). */
export function value(s: Readonly<PageState>, p: number, ch: string): number {
  const i = s.channels.get(ch);
  const v = s.latest[p];
  return i === undefined || !v ? NaN : v[i];
}

/** The plant the readouts show: the selected one while it exists, else the first. */
export function shownPlant(s: Readonly<PageState>): number {
  return s.hudPlant >= 0 && s.hudPlant < s.plants.length ? s.hudPlant : 0;
}

export function isCompare(s: Readonly<PageState>): boolean {
  return s.compare || s.plants.length > 1;
}
