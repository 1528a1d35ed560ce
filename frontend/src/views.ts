// The page's separate views and the replay, wired once (main.ts stays short): the recording
// switch, the Recordings and Campaigns overlays in the top bar, and the replay bar over the
// plots with its player (the plots show a recorded session in place of live telemetry), and the
// replay's own 3D view (replayscene.ts; the 3D panel shows it during a replay).

import type { AlertManager } from './alerts';
import type { ApiClient } from './api';
import type { Run } from './commands';
import type { Live } from './live';
import { campaignsView } from './panels/campaigns';
import { recordingSwitch } from './panels/recording';
import { recordingsView } from './panels/recordings';
import { replayBar } from './panels/replaybar';
import { ReplayPlayer } from './replay';
import { ReplayScene } from './replayscene';
import type { PageStore } from './state';

export interface Views {
  player: ReplayPlayer;
  /** the polled part: the recording switch's state */
  poll(): Promise<void>;
}

/** `bar`: the top bar; `plotsBar`: the plot toolbar (the replay bar goes above it);
 *  `mayCommand`: this page holds control. */
export function mountViews(
  o: { store: PageStore; api: ApiClient; run: Run; alerts: AlertManager; live: Live; bar: HTMLElement; plotsBar: HTMLElement; mayCommand: () => boolean },
): Views {
  const { store, api, run, alerts, live } = o;
  const player = new ReplayPlayer(store, api, live, alerts);
  const rec = recordingSwitch(store, api, run, o.mayCommand);
  o.bar.append(rec.el);
  o.plotsBar.before(replayBar(store, player).el);
  const recordings = recordingsView(store, api, run, player);
  const campaigns = campaignsView({ api, run });
  recordings.mount(o.bar);
  campaigns.mount(o.bar); // overlays: the layout underneath is untouched; one open at a time
  recordings.button.addEventListener('click', () => campaigns.close());
  campaigns.button.addEventListener('click', () => recordings.close());
  const scene = new ReplayScene(store, api); // the replay's own 3D view (the panel shows it)
  addEventListener('pagehide', () => scene.unload());
  return { player, poll: rec.poll };
}
