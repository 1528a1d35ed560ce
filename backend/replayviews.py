"""Replay 3D views: the console's 3D scene (`backend.viewer.Viewer`, the same code as live)
drawing a recorded session at the position a page's replay player is at.

Why a viser server per view: viser has one scene per server, seen by all its clients, so the
live view cannot show a replay to one page without showing it to all; and two operators
replaying different sessions (or one session at different places) each need their own scene.
So each replaying page opens a view (`ReplayViews.open`): a `RecordedScene` of the session
and a `Viewer` on a free port of the viewer host (or the first free one of
`Settings.replay_view_ports`, for a container's port mapping), polling the view's `frame()`.

The page's replay player is the clock: `move(position, speed, playing)` says where it is (the
page sends it on every seek, play, pause and speed change, and while playing at most
`frontend/src/replayscene.ts`'s rate); the view draws that position, never a guess ahead of
it, so the 3D scene shows what the plots show. `frame()` builds a new `ViewState` only when the
position changed (a paused view costs its thread a comparison per tick).

Bounded: at most `max_views` at a time (`Settings.replay_views`, 4 by default: each is a viser
server and a 30 Hz thread; 503 when all are in use), at most half of them one client's (its
role and address, `backend.routes.deps.client_key`; 429 beyond), and each client's opens,
moves and closes are rate-limited (`backend.auth.VIEWER_ACTION_RATE_HZ`); a view that nobody
moved or read for `idle_s` (`IDLE_CLOSE_S`) is closed by `reap()`, which the app runs every few
seconds, so a page that closes without saying so leaves nothing behind. Ids are random (a viewer
token is shared: knowing a view's id is what lets a page move it).
"""

from __future__ import annotations

import logging
import math
import secrets
import threading
import time
from collections.abc import Callable
from typing import Any

from backend.errors import CODES
from backend.recording.scene import RecordedScene
from backend.recording.store import RecordingError, Store
from backend.session import CommandError
from backend.view import ViewState
from backend.viewer import Viewer

log = logging.getLogger(__name__)

IDLE_CLOSE_S = 45.0
"""A view not moved or read for this long is closed, s (a page moves it at least every
`KEEPALIVE_S` while it replays, also when paused)."""
KEEPALIVE_S = 10.0
"""How often a page touches its view while paused (docs/api.md)."""
REAP_EVERY_S = 5.0
"""How often the app looks for idle views, s."""


class ReplayView:
    """One page's replay scene: a recorded session, a position on its timeline, a viewer."""

    def __init__(
        self,
        view_id: str,
        scene: RecordedScene,
        host: str,
        now: float,
        viewer_factory: Callable[..., Viewer] = Viewer,
        port: int = 0,
        client: str = "",
    ) -> None:
        self.id = view_id
        self.client = client  # who opened it (`per_client` are one client's at most)
        self.port = port  # asked for (0: any free port)
        self.scene = scene
        self.position = 0.0
        self.speed = 1.0
        self.playing = False
        self.touched = now
        self._drawn: float | None = None
        banner = f"**REPLAY** {scene.session} (not live) · "
        self.viewer = viewer_factory(host, port, self.frame, banner=banner)

    def frame(self) -> ViewState | None:
        """The scene at the current position; None when it is the one already drawn (or
        failed to read: tried again at the next move, not 30 times a second)."""
        pos = self.position
        if pos == self._drawn:
            return None
        self._drawn = pos
        return self.scene.view_at(pos)

    def move(self, position: float, speed: float, playing: bool, now: float) -> None:
        """Where the page's player is; beyond the end clamps to the end (a session still
        being recorded is re-read first: its timeline grows)."""
        if not (math.isfinite(position) and position >= 0):
            raise CommandError(422, "validation_error", "position: a finite number >= 0")
        if position > self.scene.length:
            self.scene.refresh()
        self.position = min(float(position), self.scene.length)
        self.speed, self.playing, self.touched = float(speed), bool(playing), now

    def public(self, idle_s: float) -> dict[str, Any]:
        segment, sim_time = self.scene.place(self.position)
        return {
            "id": self.id,
            "session": self.scene.session,
            "url": self.viewer.url,
            "position": self.position,
            "length": self.scene.length,
            "segment": segment,
            "sim_time": sim_time,
            "speed": self.speed,
            "playing": self.playing,
            "idle_close_s": idle_s,
        }

    def close(self) -> None:
        try:
            self.viewer.stop()
        finally:
            self.scene.close()


class ReplayViews:
    """The pool of replay views of one app. Thread-safe (routes call it from worker threads)."""

    def __init__(
        self,
        host: str,
        open_store: Callable[[], Store],
        max_views: int,
        idle_s: float = IDLE_CLOSE_S,
        clock: Callable[[], float] = time.monotonic,
        viewer_factory: Callable[..., Viewer] = Viewer,
        ports: tuple[int, int] | None = None,
    ) -> None:
        """`ports`: (first, last) the views listen on, one each (a container maps them; the
        pool holds no more views than ports); None: any free port."""
        self.host = host
        self.ports = ports
        if ports is not None:
            max_views = min(int(max_views), ports[1] - ports[0] + 1)
        self.max_views = int(max_views)
        self.per_client = max(1, self.max_views // 2)
        self.idle_s = float(idle_s)
        self._open_store = open_store
        self._clock = clock
        self._viewer_factory = viewer_factory
        self._views: dict[str, ReplayView] = {}
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._views)

    def summary(self) -> dict[str, Any]:
        return {"open": len(self._views), "max": self.max_views, "idle_close_s": self.idle_s}

    def open(
        self,
        session: str,
        position: float = 0.0,
        speed: float = 1.0,
        playing: bool = False,
        client: str = "",
    ) -> ReplayView:
        """A new view of `session` (an id, a unique prefix or `latest`) at `position`: 404 for
        an unknown session, 409 for one without rows yet, 429 when `client` holds
        `per_client` views already (half the pool: one client cannot hold it all), 503 when
        the pool is full."""
        self.reap()
        with self._lock:
            mine = sum(1 for v in self._views.values() if v.client == client)
            if mine >= self.per_client:
                raise CommandError(
                    429, "rate_limited",
                    f"replay views: this client has {mine} open, the most one client may "
                    f"(of {self.max_views}); close one (DELETE /api/replay/views/ID)",
                )  # fmt: skip
            if len(self._views) >= self.max_views:
                raise CommandError(
                    503, "unavailable",
                    f"replay views: all {self.max_views} are in use (one closes "
                    f"{self.idle_s:g} s after its page stops using it); try again later",
                )  # fmt: skip
            store = self._open_store()
            try:
                scene = RecordedScene(store, session)
            except RecordingError as exc:
                store.close()
                raise CommandError(exc.status, _code(exc.status), exc.message) from None
            now = self._clock()
            view = ReplayView(secrets.token_urlsafe(12), scene, self.host, now,
                              self._viewer_factory, self._free_port(), client)  # fmt: skip
            try:
                view.move(position, speed, playing, now)
                view.viewer.start()
            except BaseException:
                view.close()
                raise
            self._views[view.id] = view
            log.info("replay view %s of %s on %s", view.id, scene.session, view.viewer.url)
            return view

    def _free_port(self) -> int:
        """The first port of the range no open view holds (0: any; the pool's size is the
        range's, so one is free whenever a place is)."""
        if self.ports is None:
            return 0
        held = {v.port for v in self._views.values()}
        return next(p for p in range(self.ports[0], self.ports[1] + 1) if p not in held)

    def get(self, view_id: str, touch: bool = False) -> ReplayView:
        with self._lock:
            view = self._views.get(view_id)
            if view is None:
                raise CommandError(404, "not_found", f"replay view: no view {view_id[:40]!r} "
                                   "(closed, or idle for too long: open a new one)")  # fmt: skip
            if touch:
                view.touched = self._clock()
            return view

    def move(self, view_id: str, position: float, speed: float, playing: bool) -> ReplayView:
        """Move a view; 404 for an unknown id, or when its session was deleted (the view is
        closed then)."""
        view = self.get(view_id)
        if not view.scene.exists():
            with self._lock:
                self._views.pop(view_id, None)
            view.close()
            raise CommandError(404, "not_found", f"replay view: session {view.scene.session} "
                               "was deleted; the view is closed")  # fmt: skip
        try:
            view.move(position, speed, playing, self._clock())
        except RecordingError as exc:
            raise CommandError(exc.status, _code(exc.status), exc.message) from None
        return view

    def close(self, view_id: str) -> None:
        with self._lock:
            view = self._views.pop(view_id, None)
        if view is None:
            raise CommandError(404, "not_found", f"replay view: no view {view_id[:40]!r}")
        view.close()

    def reap(self) -> list[str]:
        """Close the views idle for `idle_s`; their ids."""
        now = self._clock()
        with self._lock:
            idle = [v for v in self._views.values() if now - v.touched > self.idle_s]
            for v in idle:
                del self._views[v.id]
        for v in idle:
            log.info("replay view %s closed: idle for %.0f s", v.id, now - v.touched)
            try:
                v.close()
            except Exception:  # gone from the pool all the same
                log.exception("replay view %s did not close cleanly", v.id)
        return [v.id for v in idle]

    def close_all(self) -> None:
        with self._lock:
            views, self._views = list(self._views.values()), {}
        for v in views:
            try:
                v.close()
            except Exception:
                log.exception("replay view %s did not close cleanly", v.id)


def _code(status: int) -> str:
    return CODES.get(status, "error")
