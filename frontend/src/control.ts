// The page's command authority, wired once (main.ts stays short): the credentials (token from
// the URL or storage, the lease this page holds), the REST client that sends them, the Control
// panel, and the telemetry handlers of the `authority` and `status` messages.

import type { AlertManager } from './alerts';
import { ApiClient } from './api';
import { authHeaders, readToken, type Credentials } from './auth';
import type { ConnectionEvents } from './connection';
import { authorityPanel, type AuthorityMessage, type AuthorityPanel } from './panels/authority';
import { pilotName, pilotNameField } from './pilotname';
import { readOnlyPage } from './readonly';

export interface PageAuthority {
  api: ApiClient;
  creds: Credentials;
  authority: AuthorityPanel;
  events: Pick<ConnectionEvents, 'onAuthority' | 'onStatus' | 'onRecording'>;
}

export function pageAuthority(alerts: AlertManager): PageAuthority {
  const creds: Credentials = { token: readToken(location, sessionStorage, (u) => history.replaceState(null, '', u)), lease: null };
  const api = new ApiClient('', undefined, () => authHeaders(creds));
  // a viewer's page: read-only once the layout is there (main.ts builds it after this)
  const viewerPage = () => {
    const panels = [...document.querySelectorAll<HTMLElement>('aside.controls')];
    if (!panels.length) return void setTimeout(viewerPage, 50);
    readOnlyPage(document, panels, [...document.querySelectorAll<HTMLElement>('#keyboard-toggle, [data-testid=rec-toggle]')]);
  };
  const name = pilotName(localStorage); // the lease's name: the pilot's own (pilotname.ts)
  const authority = authorityPanel(api, creds, alerts, name, () => location.reload(), undefined, viewerPage);
  authority.el.append(pilotNameField(localStorage, name, () => creds.lease !== null, () => location.reload()));
  Object.defineProperty(window, '__uvmsRequest', { value: (m: string, p: string, b?: unknown) => api.request(m, p, b) }); // browser tests
  void authority.start();
  return {
    api,
    creds,
    authority,
    events: {
      onAuthority: (m) => authority.update(m as unknown as AuthorityMessage),
      onStatus(m) {
        if (m.physics === 'ok') {
          if (alerts.clear('physics')) alerts.note('info', `Physics process back (restarts: ${m.restarts})`);
        } else alerts.raise('physics', 'critical', `Physics process ${m.physics}: ${m.reason ?? ''}`);
      },
      onRecording(m) {
        if (m.error) alerts.raise('recording', 'warning', `Not recording: ${m.error}`);
        else alerts.clear('recording');
      },
    },
  };
}
