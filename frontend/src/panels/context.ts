// What every panel is built with: the page's store, the REST client, the command runner, the
// alert manager and a few page-level actions.

import type { AlertManager } from '../alerts';
import type { ApiClient } from '../api';
import type { Run } from '../commands';
import type { PageStore } from '../state';

export interface PanelContext {
  store: PageStore;
  api: ApiClient;
  run: Run;
  alerts: AlertManager;
  /** put a labelled vertical marker on every plot at sim time t */
  marker(t: number, text: string, color: string): void;
}
