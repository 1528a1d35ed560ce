"""The recorder as the web process runs it: on by default, switched on and off over REST, fed
the physics process's 100 Hz rows and the engine's events, and the place REST reads sessions
from. Nothing here runs in the physics process.

Feeding: `on_rows(plants)` with one control tick of every plant (label, modes, row);
`on_segment(...)` when the physics session restarts sim time (reset, scenario load, compare
on/off), with the segment's metadata (`backend.recording.meta.segment_meta`); `on_event(...)`
for every logged command, applied or rejected, and every disturbance, controller switch or alert.
Each is a queue put; the writer thread does the rest.

Deleting a session takes two steps: `delete(id)` without a token answers with a one-time token
(valid `TOKEN_TTL_S`), `delete(id, token)` deletes. REST maps this to `DELETE
/api/sessions/{id}` and `DELETE /api/sessions/{id}?confirm=TOKEN`.
"""

from __future__ import annotations

import json
import logging
import secrets
import sqlite3
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from backend.recording.export import Selection, export
from backend.recording.meta import software_version
from backend.recording.store import RecordingError, Store
from backend.recording.writer import FLUSH_S, PlantRows, Recorder

log = logging.getLogger("uvms.recording")

TOKEN_TTL_S = 120.0
ENV_ENABLED = "UVMS_RECORD"  # "0" starts the server with recording off


_KINDS = {
    "controller": "controller",
    "add_disturbance": "disturbance",
    "remove_disturbance": "disturbance",
    "clear_disturbances": "disturbance",
}


def describe(event: dict[str, Any]) -> tuple[str, str]:
    """(kind, one-line summary) of an event-log entry: rejected commands are `rejected`,
    controller switches `controller`, disturbance commands `disturbance`, the rest `command`."""
    name = event.get("command", "?")
    if not event.get("ok", True):
        return "rejected", f"{name}: {event.get('message', '')}"[:300]
    params = event.get("params")
    text = json.dumps(params, separators=(",", ":"), default=str) if params else ""
    return _KINDS.get(name, "command"), f"{name} {text}".strip()[:300]


class RecordingService:
    def __init__(self, root: Path | str | None = None, flush_s: float = FLUSH_S) -> None:
        self.recorder = Recorder(root, flush_s)
        self.root = self.recorder.root
        self._lock = threading.Lock()
        self._tokens: dict[str, tuple[str, float]] = {}
        self.sim_time = 0.0
        # called with (note, sim_time) for every marker dropped (the Foxglove live server)
        self.marker_listeners: list[Callable[[str, float], None]] = []

    # recording on / off ------------------------------------------------------------------
    @property
    def enabled(self) -> bool:
        return self.recorder.active

    @property
    def error(self) -> str | None:
        """Why the server does not record although it should: the folder cannot be written,
        or the writer stopped (a full disk); None when recording is fine or switched off."""
        r = self.recorder
        return r.unavailable or r.error

    def status(self) -> dict[str, Any]:
        r = self.recorder
        return {
            "enabled": self.enabled,
            "session": r.session_id if self.enabled else None,
            "segment": r.segment if self.enabled else None,
            "rows_written": r.rows_written,
            "error": self.error,
            "dir": str(self.root),
        }

    def message(self) -> dict[str, Any]:
        """The `recording` message every telemetry client gets when recording stops by itself
        (and on connecting while it is stopped so): the page raises an alert."""
        return {"type": "recording", "enabled": self.enabled, "error": self.error}

    def start(self, name: str | None = None) -> dict[str, Any]:
        """Start a new recorded session; its first segment starts with the next `on_segment`
        (the physics process sends one when asked for rows)."""
        with self._lock:
            if not self.enabled:
                self.recorder.start_session(name, software_version(), wait_segment=True)
        return self.status()

    def stop(self) -> dict[str, Any]:
        with self._lock:
            self.recorder.close()
        return self.status()

    def close(self) -> None:
        self.stop()

    # feeding (web process threads) -------------------------------------------------------
    def on_segment(
        self, scenario: str, labels: Sequence[str], compare: bool, reason: str, meta: dict
    ) -> None:
        if self.enabled:
            self.recorder.begin_segment(scenario, labels, compare, reason, meta)

    def on_rows(self, plants: PlantRows) -> None:
        self.sim_time = float(plants[0][2][0])
        if self.enabled:
            self.recorder.rows(plants)

    def on_event(self, kind: str, sim_time: float, summary: str, data: dict | None = None):
        if self.enabled:
            self.recorder.event(kind, sim_time, summary, data)

    def on_command(self, event: dict[str, Any]) -> None:
        """One entry of the engine's event log (`seq`, `command`, `ok`, `sim_time`,
        `wall_time`, and `params`/`result` or `status`/`error`/`message`)."""
        if not self.enabled:
            return
        kind, summary = describe(event)
        self.recorder.event(kind, event["sim_time"], summary, event, event.get("wall_time"))

    def marker(self, note: str, sim_time: float | None = None) -> dict[str, Any]:
        if not self.enabled:
            raise RecordingError(409, "recording: off; turn it on to drop markers")
        t = self.sim_time if sim_time is None else sim_time
        out = self.recorder.marker(note, t)
        for listener in self.marker_listeners:
            try:
                listener(note, t)
            except Exception:  # a live viewer's failure never loses the recorded marker
                log.exception("marker listener failed")
        return out

    # sessions ----------------------------------------------------------------------------
    def store(self) -> Store:
        """A new read connection (the caller closes it); recovery is the writer's at start.
        A folder that cannot be read: 503 saying so."""
        try:
            return Store(self.root, recover=False)
        except (OSError, sqlite3.Error) as exc:
            raise RecordingError(503, f"recordings: cannot read {self.root} ({exc})") from None

    def sessions(self, **filters: Any) -> list[dict[str, Any]]:
        with self.store() as st:
            return st.sessions(**filters)

    def session(self, sid: str) -> dict[str, Any]:
        with self.store() as st:
            out = st.session(sid)
            out["segment_list"] = [s.to_dict() for s in st.segments(out["id"])]
            out["markers_list"] = st.events(out["id"], kind="marker")
            return out

    def update(self, sid: str, name: str | None = None, notes: str | None = None) -> dict:
        with self.store() as st:
            return st.update(sid, name, notes)

    def events(self, sid: str, kind: str | None = None) -> list[dict[str, Any]]:
        with self.store() as st:
            return st.events(st.resolve(sid), kind=kind)

    def delete(self, sid: str, token: str | None = None) -> dict[str, Any]:
        """Step 1 (no token): a confirmation token. Step 2 (its token): delete."""
        with self.store() as st:
            sid = st.resolve(sid)
            if sid == self.recorder.session_id and self.enabled:
                raise RecordingError(409, f"session: {sid} is being recorded; stop recording")
            now = time.monotonic()
            self._tokens = {k: v for k, v in self._tokens.items() if v[1] > now}
            if token is None:
                token = secrets.token_urlsafe(12)
                self._tokens[token] = (sid, now + TOKEN_TTL_S)
                info = st.session(sid)
                return {"deleted": False, "confirm": token, "expires_in_s": TOKEN_TTL_S,
                        "session": sid, "bytes": info["bytes"], "name": info["name"]}  # fmt: skip
            held = self._tokens.pop(token, None)
            if held is None or held[0] != sid:
                raise RecordingError(
                    409, "confirm: not a valid token for this session (ask again without it)"
                )
            st.delete(sid)
            return {"deleted": True, "session": sid}

    def sync_if_live(self, sid: str) -> None:
        """Everything queued for `sid` on disk, if it is the session being recorded."""
        if sid == self.recorder.session_id and self.enabled:
            self.recorder.sync()

    def prepare_read(self, sel: Selection) -> Selection:
        """`sel` with its session resolved (404/409 as the store says), and everything queued
        for it on disk if it is the session being recorded."""
        with self.store() as st:
            sid = st.resolve(sel.session)
        self.sync_if_live(sid)
        return Selection(sid, sel.segment, sel.t_from, sel.t_to)

    def export_file(
        self,
        sid: str,
        fmt: str,
        out_dir: Path,
        t_from: float | None = None,
        t_to: float | None = None,
        segment: int | None = None,
    ) -> Path:
        """Export to a file in `out_dir` (the live session: everything queued so far)."""
        with self.store() as st:
            sid = st.resolve(sid)
            self.sync_if_live(sid)
            return export(st, fmt, Selection(sid, segment, t_from, t_to), out_dir)
