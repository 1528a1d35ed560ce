// The replay bar, over the plots while a recorded session is replayed: a "REPLAY <session>"
// banner (so nobody takes it for live) with "Back to live", and the timeline: play/pause,
// speed (0.1x-10x), position, and a track to click or drag to seek, with the session's markers
// and events drawn on it (hovering one shows its note) and the segment boundaries. Renders from
// the store's `replay`; acts through the ReplayPlayer.

import { fmt, h, setText } from '../dom';
import { clock, percent, posAt, SPEEDS } from '../recordings';
import type { ReplayPlayer } from '../replay';
import type { PageStore, ReplayView, TimelineMark } from '../state';

export interface ReplayBar {
  el: HTMLElement;
}

const STATUS: Record<ReplayView['status'], string> = {
  loading: 'loading…', playing: 'playing', paused: 'paused', ended: 'at the end', waiting: 'at the live edge: waiting for more', error: 'stopped',
}; // prettier-ignore

function markTitle(m: TimelineMark): string {
  return `${m.kind === 'marker' ? 'marker' : m.kind} at ${clock(m.pos)} (segment ${m.segment}, sim ${fmt(m.simTime, 2)} s)${m.summary ? `: ${m.summary}` : ''}`;
}

export function replayBar(store: PageStore, player: ReplayPlayer): ReplayBar {
  const title = h('strong', { class: 'replay-title', 'data-testid': 'replay-title' }, '');
  const info = h('span', { class: 'replay-info', 'data-testid': 'replay-info' }, '');
  const btnLive = h('button', { class: 'btn primary', 'data-testid': 'replay-back-live', title: 'stop the replay; the plots show live telemetry again' }, 'Back to live');
  const note = h('span', { class: 'hint replay-note', title: 'The plots and the 3D view show the replay. The readouts and alerts stay live, and the live session keeps running.' }, 'plots, 3D · readouts, alerts: live');
  const btnPlay = h('button', { class: 'btn', 'data-testid': 'replay-play', 'aria-label': 'play' }, '▶');
  const selSpeed = h('select', { 'data-testid': 'replay-speed', 'aria-label': 'replay speed' });
  for (const s of SPEEDS) selSpeed.append(h('option', { value: String(s) }, `${s}×`));
  selSpeed.value = '1';
  const fill = h('div', { class: 'replay-fill' });
  const cursor = h('div', { class: 'replay-cursor', 'data-testid': 'replay-cursor' });
  const ghost = h('div', { class: 'replay-ghost', hidden: true });
  const marks = h('div', { class: 'replay-marks' });
  const tip = h('div', { class: 'replay-tip', role: 'tooltip', 'data-testid': 'replay-tip', hidden: true });
  const track = h(
    'div',
    { class: 'replay-track', 'data-testid': 'replay-track', role: 'slider', tabindex: 0, 'aria-label': 'replay position', 'aria-valuemin': 0 },
    fill, marks, cursor, ghost, tip,
  ); // prettier-ignore
  const time = h('span', { class: 'replay-time', 'data-testid': 'replay-time' }, '');
  const err = h('div', { class: 'cmd-error', 'data-error-for': 'replay', role: 'status' });
  const el = h(
    'section',
    { class: 'replay-bar', id: 'replay-bar', 'data-testid': 'replay-bar', hidden: true, 'aria-label': 'Replay' },
    h('div', { class: 'replay-banner' }, h('span', { class: 'replay-badge' }, 'REPLAY'), title, info, note, btnLive),
    h('div', { class: 'replay-controls' }, btnPlay, selSpeed, track, time),
    err,
  );

  btnLive.addEventListener('click', () => player.close());
  btnPlay.addEventListener('click', () => player.toggle());
  selSpeed.addEventListener('change', () => player.setSpeed(Number(selSpeed.value)));

  // seek: click or drag on the track; the stream restarts once, where the pointer is let go
  const length = () => store.state.replay?.length ?? 0;
  const at = (e: PointerEvent | MouseEvent) => {
    const r = track.getBoundingClientRect();
    return posAt(e.clientX - r.left, r.width, length());
  };
  let dragging = false; // the gesture in progress (DOM-local, not page state)
  const showGhost = (pos: number) => {
    ghost.hidden = false;
    ghost.style.left = `${percent(pos, length())}%`;
    setText(time, `${clock(pos)} / ${clock(length())}`);
  };
  track.addEventListener('pointerdown', (e) => {
    if (e.button !== 0 || !length()) return;
    dragging = true;
    track.setPointerCapture?.(e.pointerId);
    showGhost(at(e));
  });
  track.addEventListener('pointermove', (e) => {
    if (dragging) showGhost(at(e));
  });
  const release = (e: PointerEvent, seek: boolean) => {
    if (!dragging) return;
    dragging = false;
    ghost.hidden = true;
    if (seek) player.seek(at(e));
  };
  track.addEventListener('pointerup', (e) => release(e, true));
  track.addEventListener('pointercancel', (e) => release(e, false));
  track.addEventListener('keydown', (e) => {
    const v = store.state.replay;
    if (!v) return;
    const step = e.shiftKey ? 30 : 5;
    const to = e.key === 'ArrowLeft' ? v.position - step : e.key === 'ArrowRight' ? v.position + step : e.key === 'Home' ? 0 : e.key === 'End' ? v.length : null;
    if (to === null) return;
    e.preventDefault();
    e.stopPropagation(); // not the page's shortcuts
    player.seek(to);
  });

  // hover on a mark: its note
  marks.addEventListener('pointerover', (e) => {
    const m = (e.target as HTMLElement).closest<HTMLElement>('.replay-mark');
    if (!m) return;
    tip.textContent = m.title;
    tip.style.left = m.style.left;
    tip.hidden = false;
  });
  marks.addEventListener('pointerout', () => (tip.hidden = true));

  let marksKey = ''; // what the marks layer shows (a cache of the DOM, not page state)
  store.subscribe(['replay'], (s) => {
    const v = s.replay;
    el.hidden = !v;
    document.body.classList.toggle('replaying', !!v);
    if (!v) {
      marksKey = '';
      return;
    }
    setText(title, v.name === v.session ? v.session : `${v.name} (${v.session})`);
    const where = Number.isFinite(v.simTime) ? ` · segment ${v.segment}, sim ${fmt(v.simTime, 2)} s` : '';
    setText(info, `${STATUS[v.status]}${v.recording ? ' · still being recorded' : ''}${where} · ${v.frames} frames`);
    el.dataset.status = v.status;
    el.dataset.session = v.session;
    setText(btnPlay, v.playing ? '❚❚' : '▶');
    btnPlay.setAttribute('aria-label', v.playing ? 'pause' : 'play');
    btnPlay.dataset.playing = String(v.playing);
    if (document.activeElement !== selSpeed) selSpeed.value = String(v.speed);
    const p = `${percent(v.position, v.length)}%`;
    fill.style.width = p;
    cursor.style.left = p;
    track.setAttribute('aria-valuemax', String(v.length));
    track.setAttribute('aria-valuenow', String(v.position));
    track.dataset.position = String(v.position);
    track.dataset.length = String(v.length);
    if (!dragging) setText(time, `${clock(v.position)} / ${clock(v.length)}`);
    err.textContent = v.error ?? '';
    err.classList.toggle('visible', !!v.error);
    const key = `${v.session}|${v.length}|${v.marks.length}|${v.boundaries.join()}`;
    if (key === marksKey) return;
    marksKey = key;
    marks.textContent = '';
    for (const b of v.boundaries) marks.append(h('span', { class: 'replay-boundary', style: `left: ${percent(b, v.length)}%`, title: `segment starts at ${clock(b)}` }));
    for (const m of v.marks)
      marks.append(
        h('span', {
          class: `replay-mark kind-${m.kind}`, style: `left: ${percent(m.pos, v.length)}%`, title: markTitle(m),
          'data-testid': m.kind === 'marker' ? 'replay-marker' : 'replay-event', 'data-note': m.summary, 'data-pos': m.pos,
        }),
      ); // prettier-ignore
  });
  return { el };
}
