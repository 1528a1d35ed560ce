"""The recorder: takes the 100 Hz rows of every plant and the session's events, and writes them
to the store from its own thread, never from the physics loop.

Callers (the web process, fed by the physics process) only enqueue: `rows()`, `event()`,
`marker()`, `begin_segment()` cost a `SimpleQueue.put` each. The writer thread buffers rows and
flushes every `flush_s` (default 0.25 s, so a SIGKILL loses at most ~0.25 s plus what was
still in the queue): zstd-compressed Arrow record batches (at most `BATCH_ROWS` rows each)
appended to the segment's file as one chunk, then the chunk's index row, the interval's events
and the segment's totals in one SQLite transaction (see `backend.recording.store` for the write
order and the recovery rules).

Segments: a reset, a scenario load or compare on/off restarts sim time at 0 and starts a new
segment of the same session (`begin_segment`, with its own scenario, plants and metadata); a
row whose time goes backwards without one starts a segment too (reason `time`). A session is
one recording from `start_session` to `close` (one server run, or one recording switched on and
off over REST).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import math
import os
import queue
import secrets
import shutil
import sqlite3
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from backend.recording.schema import ARROW_SCHEMA, CODE_COLUMNS, MODE_BY_CODE, SIGNALS, slot_names
from backend.recording.store import (
    DB_NAME,
    LOCK_NAME,
    RecordingError,
    Store,
    connect,
    recordings_dir,
)

log = logging.getLogger("uvms.recording")

# 0.25 s, not 0.5: a server SIGKILLed on a loaded 2-core machine lost 1.31 s with 0.5 (the
# flush plus the rows in flight, each late when 4 processes share 2 cores); the price is each
# flush's Arrow batch metadata (~7 kB for 95 columns), measured +21 % bytes per row (689 -> 834
# on pool-depth at 1x)
FLUSH_S = 0.25
EVENT_KINDS = ("command", "rejected", "disturbance", "controller", "alert", "marker")
_MODE_CODE = {m: i for i, m in enumerate(MODE_BY_CODE)}
_IPC = pa.ipc.IpcWriteOptions(compression="zstd")
# A process's first `pa.array` imports pandas (pyarrow's pandas check, ~0.5 s, seconds on a
# loaded machine): done here, at import, so that it never lands in a recorder thread's first
# flush. There it held the server's event loop back long enough for a live client to lose
# frames (a clean-clone run of tests/test_backend_ws.py), and a writer killed in its first
# seconds lost them unwritten (tests/test_recording.py, SIGKILL).
pa.array([0.0])
# rows per record batch of a chunk: a flush that found more queued (the writer behind, or a
# generated session fed faster than real time) writes several, so readers decode a bounded
# batch at a time (at 1x a flush holds ~50 rows per plant)
BATCH_ROWS = 4_096
PlantRows = Sequence[tuple[str, dict[str, str], Sequence[float]]]


def new_session_id(wall: float) -> str:
    return time.strftime("%Y%m%d-%H%M%S", time.gmtime(wall)) + "-" + secrets.token_hex(2)


def _json(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), default=str, allow_nan=False)


def _jsonable(obj: Any) -> Any:
    """Metadata with non-finite floats as strings (JSON has none)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


@dataclass
class _Open:
    """The writer thread's state of the segment being written."""

    idx: int
    file: Any
    writer: pa.ipc.RecordBatchStreamWriter
    compare: bool
    reason: str = "start"
    t_last: float = -math.inf
    rows: list[tuple[int, int, int, Sequence[float]]] = field(default_factory=list)
    modes_seen: set[str] = field(default_factory=set)


RESTARTS = {"reset": "reset", "load_scenario": "load_scenario", "compare": "compare"}


def _event_segment(open_: _Open | None, item: tuple, current: int) -> int:
    """The segment an event belongs to. The acknowledgement of a reset, scenario load or
    compare toggle comes over the command pipe, the segment start it caused over the output
    pipe: if the segment start came first, the command (stamped with the old segment's sim
    time, later than anything the new one has reached) belongs to the segment before."""
    if open_ is None:
        return max(current, 0)
    _, kind, sim_time, _, data, _ = item
    restart = RESTARTS.get(data.get("command", "")) if kind == "command" else None
    if restart == open_.reason and open_.idx > 0 and sim_time > open_.t_last + 1e-9:
        return open_.idx - 1
    return open_.idx


class Recorder:
    """One recording session at a time, written by a background thread."""

    def __init__(self, root: Path | str | None = None, flush_s: float = FLUSH_S) -> None:
        # the directory and tables, and recovery of dead writers; a folder that cannot be
        # written (read-only, a file in the way, a full disk) leaves the recorder unavailable
        # with the reason, never the server unable to start
        self.root = Path(root) if root is not None else recordings_dir()
        self.unavailable: str | None = None
        try:
            Store(self.root).close()
        except (OSError, sqlite3.Error) as exc:
            self.unavailable = f"recording: unavailable: cannot write {self.root} ({exc})"
            log.error("%s", self.unavailable)
        self.on_error: Callable[[str], None] | None = None  # told when the writer stops
        self.flush_s = float(flush_s)
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self.session_id: str | None = None
        self.segment: int = -1
        self.error: str | None = None
        self.rows_written = 0
        self.flushes = 0
        self._wait_segment = False

    # caller side (any thread) ------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start_session(
        self,
        name: str | None = None,
        version: str = "",
        meta: dict | None = None,
        wait_segment: bool = False,
    ) -> str:
        """Open a new session (closing the current one) and start the writer thread.
        `wait_segment`: rows before the first `begin_segment` are dropped (the feeder sends a
        segment start with the session's metadata; rows already in flight before it have
        none). A session whose `meta` is empty takes its first segment's."""
        if self.unavailable is not None:
            raise RecordingError(503, self.unavailable)
        if self.active:
            self.close()
        wall = time.time()
        sid = new_session_id(wall)
        d = self.root / sid
        lock = db = None
        try:
            d.mkdir(parents=True)
            lock = os.open(d / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
            fcntl.flock(lock, fcntl.LOCK_EX)
            db = connect(self.root / DB_NAME)
            db.execute(
                "INSERT INTO sessions (id, name, started, updated, status, version, meta)"
                " VALUES (?, ?, ?, ?, 'recording', ?, ?)",
                (sid, name or sid, wall, wall, version, _json(_jsonable(meta or {}))),
            )
        except (OSError, sqlite3.Error) as exc:  # a full disk, a read-only folder
            if db is not None:
                db.close()
            if lock is not None:
                os.close(lock)
            shutil.rmtree(d, ignore_errors=True)
            raise RecordingError(
                503, f"recording: cannot start a session in {self.root} ({exc})"
            ) from None
        self.session_id, self.segment, self.error = sid, -1, None
        self._wait_segment = wait_segment
        self._q = queue.SimpleQueue()
        self._thread = threading.Thread(
            target=self._run, args=(sid, db, lock), name="uvms-recorder", daemon=True
        )
        self._thread.start()
        return sid

    def begin_segment(
        self,
        scenario: str,
        labels: Sequence[str],
        compare: bool,
        reason: str = "start",
        meta: dict | None = None,
    ) -> int:
        """Start a new segment (sim time restarts); rows after this belong to it."""
        self._wait_segment = False
        self.segment += 1
        self._q.put(("segment", self.segment, scenario, list(labels), compare, reason,
                     _jsonable(meta or {}), time.time()))  # fmt: skip
        return self.segment

    def rows(self, plants: PlantRows) -> None:
        """One control tick of every plant: (label, modes, RECORD_COLUMNS row) each, the row
        optionally followed by the Unix time the sample was taken (`wall_s`; NaN without)."""
        if not self._wait_segment:
            self._q.put(("rows", plants))

    def event(
        self,
        kind: str,
        sim_time: float,
        summary: str,
        data: dict | None = None,
        wall_time: float | None = None,
    ) -> None:
        if kind not in EVENT_KINDS:
            raise ValueError(f"kind: unknown event kind {kind!r}; choose one of {EVENT_KINDS}")
        self._q.put(("event", kind, float(sim_time), summary, _jsonable(data or {}),
                     time.time() if wall_time is None else wall_time))  # fmt: skip

    def marker(self, note: str, sim_time: float) -> dict[str, Any]:
        """An operator marker: an event of kind `marker` whose summary is the note."""
        self.event("marker", sim_time, note, {"note": note})
        return {"session": self.session_id, "segment": self.segment, "sim_time": sim_time,
                "note": note}  # fmt: skip

    def sync(self, timeout: float = 5.0) -> bool:
        """Wait until everything queued so far is on disk and indexed."""
        if not self.active:
            return False
        done = threading.Event()
        self._q.put(("sync", done))
        return done.wait(timeout)

    def close(self, timeout: float = 10.0) -> None:
        """Flush, mark the session complete, stop the thread."""
        if self._thread is None:
            return
        self._q.put(("close",))
        self._thread.join(timeout)
        self._thread = None

    # writer thread -----------------------------------------------------------------------
    def _run(self, sid: str, db: sqlite3.Connection, lock: int) -> None:
        open_: _Open | None = None
        events: list[tuple] = []
        next_flush = time.monotonic() + self.flush_s
        closing = False
        try:
            while not closing:
                timeout = max(0.0, next_flush - time.monotonic())
                try:
                    item = self._q.get(timeout=timeout)
                except queue.Empty:
                    item = None
                syncs: list[threading.Event] = []
                while item is not None:
                    tag = item[0]
                    if tag == "rows":
                        open_ = self._add_rows(sid, db, open_, item[1], events)
                    elif tag == "event":
                        events.append((sid, _event_segment(open_, item, self.segment), *item[1:]))
                    elif tag == "segment":
                        if open_ is not None:
                            self._flush(sid, db, open_, events)
                            self._finish_file(open_)
                        open_ = self._open_segment(sid, db, *item[1:])
                    elif tag == "sync":
                        syncs.append(item[1])
                    elif tag == "close":
                        closing = True
                        break
                    try:
                        item = self._q.get_nowait()
                    except queue.Empty:
                        item = None
                if syncs or closing or time.monotonic() >= next_flush:
                    if open_ is not None or events:
                        self._flush(sid, db, open_, events)
                    next_flush = time.monotonic() + self.flush_s
                for ev in syncs:
                    ev.set()
            if open_ is not None:
                self._finish_file(open_)
            wall = time.time()
            db.execute(
                "UPDATE sessions SET status = 'complete', ended = ?, updated = ? WHERE id = ?",
                (wall, wall, sid),
            )
        except Exception as exc:  # the recording stops; the live session does not
            self.error = f"recording stopped: {exc!r}"
            log.exception("recorder failed")
            if self.on_error is not None:
                try:
                    self.on_error(self.error)
                except Exception:
                    log.exception("recorder: on_error failed")
        finally:
            db.close()
            os.close(lock)

    def _open_segment(
        self,
        sid: str,
        db: sqlite3.Connection,
        idx: int,
        scenario: str,
        labels: list[str],
        compare: bool,
        reason: str,
        meta: dict,
        wall: float,
    ) -> _Open:
        name = f"seg-{idx:04d}.arrows"
        prev = db.execute(
            "SELECT base_ns, t_last FROM segments WHERE session = ? ORDER BY idx DESC LIMIT 1",
            (sid,),
        ).fetchone()
        base = int(wall * 1e9)
        if prev is not None:  # exports' time axis stays monotonic (fast runs outpace the wall)
            base = max(base, prev[0] + round((prev[1] or 0.0) * 1e9) + 1_000_000)
        db.execute(
            "INSERT INTO segments (session, idx, started, base_ns, reason, scenario, compare,"
            " plants, file, meta) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (sid, idx, wall, base, reason, scenario, int(compare),
             _json(slot_names(labels, compare)), name, _json(meta)),
        )  # fmt: skip
        if meta:  # a session started without metadata has its first segment's
            db.execute(
                "UPDATE sessions SET meta = ? WHERE id = ? AND meta = '{}'", (_json(meta), sid)
            )
        f = open(self.root / sid / name, "wb")  # noqa: SIM115 - kept open for appends
        writer = pa.ipc.new_stream(f, ARROW_SCHEMA, options=_IPC)
        return _Open(idx, f, writer, compare, reason)

    def _add_rows(
        self,
        sid: str,
        db: sqlite3.Connection,
        open_: _Open | None,
        plants: PlantRows,
        events: list,
    ) -> _Open:
        t = float(plants[0][2][0])
        if open_ is None or t < open_.t_last:
            # rows without a segment, or sim time went back without `begin_segment`
            labels = [label for label, _, _ in plants]
            self.segment = (open_.idx if open_ is not None else self.segment) + 1
            if open_ is not None:
                self._flush(sid, db, open_, events)
                self._finish_file(open_)
            reason = "time" if open_ is not None else "start"
            open_ = self._open_segment(
                sid, db, self.segment, "", labels, len(plants) > 1, reason, {}, time.time()
            )
        open_.t_last = t
        n = len(SIGNALS)
        for slot, (_, modes, row) in enumerate(plants):
            dm, hm = modes["depth"], modes["heading"]
            open_.modes_seen.update((dm, hm))
            if len(row) == n:  # a feeder that does not say when the sample was taken
                row = [*row, math.nan]
            open_.rows.append((slot, _MODE_CODE[dm], _MODE_CODE[hm], row))
        return open_

    def _flush(self, sid: str, db: sqlite3.Connection, open_: _Open | None, events: list) -> None:
        wall = time.time()
        chunk = None
        if open_ is not None and open_.rows:
            codes = np.array([r[:3] for r in open_.rows], dtype=np.int8)
            values = np.array([r[3] for r in open_.rows], dtype=np.float64)
            arrays = [pa.array(codes[:, i]) for i in range(len(CODE_COLUMNS))]
            arrays += [pa.array(values[:, i]) for i in range(len(SIGNALS) + 1)]  # + wall_s
            batch = pa.RecordBatch.from_arrays(arrays, schema=ARROW_SCHEMA)
            start = open_.file.tell()
            open_.writer.write_table(pa.Table.from_batches([batch]), max_chunksize=BATCH_ROWS)
            open_.file.flush()  # in the kernel: survives the process being killed
            end = open_.file.tell()
            t = values[:, 0]
            chunk = (sid, open_.idx, start, end - start, len(values), float(t[0]), float(t[-1]))
            open_.rows = []
            self.rows_written += len(values)
        with db:
            db.execute("BEGIN")
            if chunk is not None:
                db.execute("INSERT INTO chunks VALUES (?, ?, ?, ?, ?, ?, ?)", chunk)
                seen = ",".join(sorted(open_.modes_seen))  # type: ignore[union-attr]
                db.execute(
                    "UPDATE segments SET rows = rows + ?, t_first = COALESCE(t_first, ?),"
                    " t_last = ?, bytes = ?, controllers = ? WHERE session = ? AND idx = ?",
                    (chunk[4], chunk[5], chunk[6], chunk[2] + chunk[3], f",{seen},", sid,
                     chunk[1]),
                )  # fmt: skip
            if events:
                db.executemany(
                    "INSERT INTO events (session, segment, kind, sim_time, summary, data,"
                    " wall_time) VALUES (?, ?, ?, ?, ?, ?, ?)",
                    [(*e[:5], _json(e[5]), e[6]) for e in events],
                )
                events.clear()
            db.execute("UPDATE sessions SET updated = ? WHERE id = ?", (wall, sid))
        self.flushes += 1

    @staticmethod
    def _finish_file(open_: _Open) -> None:
        with contextlib.suppress(Exception):
            open_.writer.close()  # the stream's end-of-stream marker
        open_.file.close()
