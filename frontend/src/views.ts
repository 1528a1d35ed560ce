// The page's separate views and the replay, wired once (main.ts stays short): the recording
// switch, the Recordings and Campaigns overlays in the top bar, and the replay bar over the
// plots with its player (the plots show a recorded session in place of live telemetry).

import type { AlertManager } from './alerts';
import type { ApiClient } from './api';
import type { Run } from './commands';
import { h } from './dom';
import type { Live } from './live';
import { campaignsView } from './panels/campaigns';
import { recordingSwitch } from './panels/recording';
import { recordingsView } from './panels/recordings';
import { replayBar } from './panels/replaybar';
import { ReplayPlayer } from './replay';
import type { PageStore } from './state';

export interface Views {
  player: ReplayPlayer;
  /** the polled part: the recording switch's state */
  poll(): Promise<void>;
}

/** `bar`: the top bar; `plotsBar`: the plot toolbar (the replay bar goes above it); `viewer`:
 *  the 3D view's panel (it says it stays live during a replay); `mayCommand`: this page holds control. */
export function mountViews(
  o: { store: PageStore; api: ApiClient; run: Run; alerts: AlertManager; live: Live; bar: HTMLElement; plotsBar: HTMLElement; viewer: HTMLElement; mayCommand: () => boolean },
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
  const note = h('span', { class: 'viewer-live-note', 'data-testid': 'viewer-live-note', hidden: true }, 'live, not the replay (the 3D scene is shared by all clients)');
  o.viewer.querySelector('header h3')?.after(note);
  store.subscribe(['replay'], (s) => (note.hidden = !s.replay));
  return { player, poll: rec.poll };
}
