// Alerts panel (active list and history) and the alert count in the top bar, drawn from the
// AlertManager whenever its version moved.

import { alertCategory, type Alert, type AlertManager } from '../alerts';
import { h, setText } from '../dom';

export interface AlertsPanel {
  el: HTMLElement;
  count: HTMLElement;
  /** redraw when an alert changed since the last call (cheap otherwise: call it every frame) */
  render(): void;
}

const ACKABLE: ReadonlySet<string> = new Set(['resyncs']);

export function alertsPanel(alerts: AlertManager): AlertsPanel {
  const active = h('ul', { class: 'alert-list', id: 'alerts-active', 'data-testid': 'alerts-active' });
  const history = h('ul', { class: 'alert-list history', id: 'alerts-history' });
  const count = h('span', { class: 'pill', id: 'alert-count' }, '0 alerts');
  const el = h(
    'section',
    { class: 'panel', id: 'panel-alerts' },
    h('header', {}, h('h3', {}, 'Alerts')),
    active,
    h('details', {}, h('summary', {}, 'History'), history),
  );
  let version = -1;

  const item = (a: Alert, inHistory: boolean) => {
    const when = new Date(a.firstAt).toLocaleTimeString();
    const simT = Number.isFinite(a.simTime) ? ` · t=${a.simTime.toFixed(1)} s` : '';
    const ack =
      !inHistory && ACKABLE.has(a.key)
        ? h('button', { class: 'btn small', onclick: () => (alerts.acknowledge(a.key), render()) }, 'ack')
        : '';
    return h(
      'li',
      { class: `alert sev-${a.severity}${a.active ? ' on' : ''} cat-${alertCategory(a.key.replace(/^group-/, ''))}`, 'data-alert': a.key, 'data-category': alertCategory(a.key.replace(/^group-/, '')) },
      h('span', { class: 'sev' }, a.severity),
      h('span', { class: 'cat muted' }, alertCategory(a.key.replace(/^group-/, ''))),
      h('span', { class: 'msg' }, a.message + (a.count > 1 ? ` ×${a.count}` : '')),
      h('span', { class: 'when muted' }, when + simT),
      ack,
    );
  };
  const render = () => {
    if (alerts.version === version) return;
    version = alerts.version;
    const act = alerts.active;
    active.textContent = '';
    if (!act.length) active.append(h('li', { class: 'muted empty' }, 'no active alerts'));
    for (const a of act) active.append(item(a, false));
    history.textContent = '';
    for (const a of alerts.history.slice(0, 60)) history.append(item(a, true));
    const crit = act.some((a) => a.severity === 'critical');
    setText(count, `${act.length} alert${act.length === 1 ? '' : 's'}`);
    count.className = `pill ${crit ? 'link-bad' : act.length ? 'link-stale' : ''}`;
  };
  render();
  return { el, count, render };
}
