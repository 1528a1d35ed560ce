"""The recordings directory: a SQLite index and one append-only series file per segment.

Layout (`recordings_dir()`; setting `UVMS_RECORDINGS_DIR`, default
`$XDG_DATA_HOME/uvms-console/recordings`, i.e. `~/.local/share/uvms-console/recordings`, so
`uvms sessions` finds the same recordings from any working directory):

    index.sqlite3                 sessions, segments, chunks, events (WAL: readable while written)
    <session id>/writer.lock      held (flock) by the live writer
    <session id>/seg-0000.arrows  segment 0's rows: an Arrow IPC stream, zstd-compressed buffers

Write order, per flush (at least once a second): the flush's chunk (one or more record batches)
is appended to the segment's file and written out (`write(2)`: a process killed with SIGKILL
loses nothing the kernel has), then its byte range, row count and time span are committed to
`chunks` in one transaction with the events of the same interval. Whatever is in `chunks` is
complete on disk, so a reader (an export of the live session, the CLI) only ever reads indexed
byte ranges, one record batch at a time.

Recovery: a session whose status is `recording` but whose `writer.lock` is free had its writer
die. Opening the store (`recover()`) truncates each of its files to the end of the last indexed
chunk (a torn or unindexed tail: at most one flush interval), and marks it `cut_short`; it stays
readable. Concurrency: one writer per session, any number of readers.

Layouts: a file written before a column was added to `RECORD_COLUMNS` (its columns a subset of
today's, same types) is read in today's layout with the missing columns NaN (not recorded);
any other layout is refused (500).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import sqlite3
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from backend.recording.schema import ARROW_SCHEMA

ENV_DIR = "UVMS_RECORDINGS_DIR"
DB_NAME = "index.sqlite3"
LOCK_NAME = "writer.lock"

_SCHEMA_SQL = """
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    notes TEXT NOT NULL DEFAULT '',
    started REAL NOT NULL,           -- Unix time
    updated REAL NOT NULL,           -- last flush
    ended REAL,                      -- clean close or recovery
    status TEXT NOT NULL,            -- recording | complete | cut_short
    version TEXT NOT NULL DEFAULT '',
    meta TEXT NOT NULL DEFAULT '{}'
);
CREATE TABLE IF NOT EXISTS segments (
    session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    started REAL NOT NULL,           -- Unix time of the segment's first row
    base_ns INTEGER NOT NULL,        -- exports' absolute time: base_ns + t_s (monotonic)
    reason TEXT NOT NULL,            -- start | reset | load_scenario | compare | restore | time
    scenario TEXT NOT NULL,
    compare INTEGER NOT NULL,
    plants TEXT NOT NULL,            -- JSON list of slot names
    controllers TEXT NOT NULL DEFAULT ',',  -- ",asmc,ndo-asmc," every mode seen
    file TEXT NOT NULL,
    rows INTEGER NOT NULL DEFAULT 0,
    t_first REAL,
    t_last REAL,
    bytes INTEGER NOT NULL DEFAULT 0,
    meta TEXT NOT NULL DEFAULT '{}', -- scenario, parameters, gains, seed, modes
    PRIMARY KEY (session, idx)
);
CREATE TABLE IF NOT EXISTS chunks (
    session TEXT NOT NULL,
    segment INTEGER NOT NULL,
    offset INTEGER NOT NULL,
    length INTEGER NOT NULL,
    rows INTEGER NOT NULL,
    t_first REAL NOT NULL,
    t_last REAL NOT NULL,
    PRIMARY KEY (session, segment, offset)
);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    session TEXT NOT NULL,
    segment INTEGER NOT NULL,
    sim_time REAL NOT NULL,
    wall_time REAL NOT NULL,
    kind TEXT NOT NULL,  -- command | rejected | disturbance | controller | alert | marker
    summary TEXT NOT NULL,
    data TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX IF NOT EXISTS events_by_time ON events (session, segment, sim_time);
"""

STATUSES = ("recording", "complete", "cut_short")


def recordings_dir(env: dict[str, str] | None = None) -> Path:
    """Where recordings live: `UVMS_RECORDINGS_DIR`, else the XDG data directory."""
    env = dict(os.environ) if env is None else env
    if env.get(ENV_DIR):
        return Path(env[ENV_DIR]).expanduser()
    base = env.get("XDG_DATA_HOME") or str(Path("~/.local/share").expanduser())
    return Path(base) / "uvms-console" / "recordings"


class RecordingError(Exception):
    """A recording that does not exist or cannot be read: HTTP-like status and one line."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status, self.message = status, message


@dataclass(frozen=True, slots=True)
class Segment:
    session: str
    idx: int
    started: float
    base_ns: int
    reason: str
    scenario: str
    compare: bool
    plants: list[str]
    controllers: list[str]
    file: str
    rows: int
    t_first: float | None
    t_last: float | None
    bytes: int
    meta: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        return {
            "idx": self.idx, "started": self.started, "base_ns": self.base_ns,
            "reason": self.reason, "scenario": self.scenario, "compare": self.compare,
            "plants": self.plants, "controllers": self.controllers, "rows": self.rows,
            "t_first": self.t_first, "t_last": self.t_last, "bytes": self.bytes,
            "meta": self.meta,
        }  # fmt: skip


def connect(db: Path) -> sqlite3.Connection:
    conn = sqlite3.connect(db, timeout=10.0, isolation_level=None, check_same_thread=False)
    conn.row_factory = sqlite3.Row
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=NORMAL")
    conn.execute("PRAGMA foreign_keys=ON")
    return conn


def _lock_free(path: Path) -> bool:
    """True when no process holds `path`'s flock (its writer is gone)."""
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    finally:
        os.close(fd)  # closing drops a lock we took
    return True


class Store:
    """The index and files of one recordings directory (thread-safe for reads: one SQLite
    connection per call site is cheap; `Store` keeps one, guarded by SQLite itself)."""

    def __init__(self, root: Path | str | None = None, recover: bool = True) -> None:
        self.root = Path(root) if root is not None else recordings_dir()
        self.root.mkdir(parents=True, exist_ok=True)
        self.db = connect(self.root / DB_NAME)
        self.db.executescript(_SCHEMA_SQL)
        if recover:
            self.recover()

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # crash recovery ----------------------------------------------------------------------
    def recover(self) -> list[str]:
        """Sessions whose writer died: truncate torn tails, mark `cut_short`. Returns ids."""
        out = []
        rows = self.db.execute("SELECT id FROM sessions WHERE status = 'recording'").fetchall()
        for (sid,) in rows:
            if not _lock_free(self.root / sid / LOCK_NAME):
                continue  # a live writer
            self._truncate_tails(sid)
            self.db.execute(
                "UPDATE sessions SET status = 'cut_short', ended = updated WHERE id = ?", (sid,)
            )
            out.append(sid)
        return out

    def _truncate_tails(self, sid: str) -> None:
        for seg in self.segments(sid):
            path = self.root / sid / seg.file
            end = self.db.execute(
                "SELECT COALESCE(MAX(offset + length), 0) FROM chunks "
                "WHERE session = ? AND segment = ?",
                (sid, seg.idx),
            ).fetchone()[0]
            if path.exists() and path.stat().st_size > end:
                with open(path, "r+b") as f:
                    f.truncate(end)

    # queries -----------------------------------------------------------------------------
    def resolve(self, session: str) -> str:
        """A session id from an id, a unique id prefix, or `latest`."""
        if session == "latest":
            row = self.db.execute("SELECT id FROM sessions ORDER BY started DESC LIMIT 1")
            found = row.fetchone()
            if found is None:
                raise RecordingError(404, "session: there are no recordings yet")
            return found[0]
        rows = self.db.execute(
            "SELECT id FROM sessions WHERE substr(id, 1, length(?)) = ? ORDER BY id",
            (session, session),
        ).fetchall()
        exact = [r[0] for r in rows if r[0] == session]
        if exact:
            return exact[0]
        if len(rows) == 1:
            return rows[0][0]
        if not rows:
            raise RecordingError(404, f"session: no recording {session!r} (try `latest`)")
        raise RecordingError(409, f"session: {session!r} matches {len(rows)} recordings")

    def session(self, session: str) -> dict[str, Any]:
        sid = self.resolve(session)
        row = self.db.execute("SELECT * FROM sessions WHERE id = ?", (sid,)).fetchone()
        return self._session_dict(row)

    def _session_dict(self, row: sqlite3.Row) -> dict[str, Any]:
        sid = row["id"]
        segs = self.segments(sid)
        agg = self.db.execute(
            "SELECT COUNT(*) FROM events WHERE session = ? AND kind = 'marker'", (sid,)
        ).fetchone()
        controllers = sorted({c for s in segs for c in s.controllers})
        return {
            "id": sid,
            "name": row["name"],
            "notes": row["notes"],
            "started": row["started"],
            "updated": row["updated"],
            "ended": row["ended"],
            "status": row["status"],
            "version": row["version"],
            "meta": json.loads(row["meta"]),
            "segments": len(segs),
            "rows": sum(s.rows for s in segs),
            "duration_s": sum((s.t_last or 0.0) - (s.t_first or 0.0) for s in segs),
            "scenarios": sorted({s.scenario for s in segs}),
            "controllers": controllers,
            "markers": agg[0],
            "bytes": self.disk_use(sid),
        }

    def sessions(
        self,
        since: float | None = None,
        until: float | None = None,
        scenario: str | None = None,
        controller: str | None = None,
    ) -> list[dict[str, Any]]:
        """Sessions, newest first, filtered by start time, scenario and controller."""
        in_segment = "EXISTS (SELECT 1 FROM segments g WHERE g.session = s.id AND {} ?)"
        sql, args = _where("SELECT * FROM sessions s WHERE 1", [], (
            ("started >= ?", since), ("started < ?", until),
            (in_segment.format("scenario ="), scenario),
            (in_segment.format("controllers LIKE"), controller and f"%,{controller},%"),
        ))  # fmt: skip
        rows = self.db.execute(sql + " ORDER BY started DESC", args).fetchall()
        return [self._session_dict(r) for r in rows]

    def segments(self, sid: str) -> list[Segment]:
        rows = self.db.execute(
            "SELECT * FROM segments WHERE session = ? ORDER BY idx", (sid,)
        ).fetchall()
        return [
            Segment(
                r["session"],
                r["idx"],
                r["started"],
                r["base_ns"],
                r["reason"],
                r["scenario"],
                bool(r["compare"]),
                json.loads(r["plants"]),
                [c for c in r["controllers"].split(",") if c],
                r["file"],
                r["rows"],
                r["t_first"],
                r["t_last"],
                r["bytes"],
                json.loads(r["meta"]),
            )
            for r in rows
        ]

    def events(
        self,
        sid: str,
        segment: int | None = None,
        t_from: float | None = None,
        t_to: float | None = None,
        kind: str | None = None,
    ) -> list[dict[str, Any]]:
        """Events (markers included) in time order, optionally of one segment, time range or
        kind."""
        sql, args = _where("SELECT * FROM events WHERE session = ?", [sid], (
            ("segment = ?", segment), ("sim_time >= ?", t_from), ("sim_time <= ?", t_to),
            ("kind = ?", kind),
        ))  # fmt: skip
        rows = self.db.execute(sql + " ORDER BY segment, sim_time, id", args).fetchall()
        return [
            {
                "id": r["id"],
                "segment": r["segment"],
                "sim_time": r["sim_time"],
                "wall_time": r["wall_time"],
                "kind": r["kind"],
                "summary": r["summary"],
                "data": json.loads(r["data"]),
            }
            for r in rows
        ]

    def disk_use(self, sid: str | None = None) -> int:
        """Bytes on disk of one session's directory, or of the whole store."""
        path = self.root / sid if sid is not None else self.root
        if not path.exists():
            return 0
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())

    # edits -------------------------------------------------------------------------------
    def update(self, session: str, name: str | None = None, notes: str | None = None) -> dict:
        sid = self.resolve(session)
        if name is not None:
            self.db.execute("UPDATE sessions SET name = ? WHERE id = ?", (name, sid))
        if notes is not None:
            self.db.execute("UPDATE sessions SET notes = ? WHERE id = ?", (notes, sid))
        return self.session(sid)

    def delete(self, session: str) -> str:
        """Delete a finished session (its files and index rows); 409 while it is recording."""
        sid = self.resolve(session)
        row = self.db.execute("SELECT status FROM sessions WHERE id = ?", (sid,)).fetchone()
        if row["status"] == "recording" and not _lock_free(self.root / sid / LOCK_NAME):
            raise RecordingError(409, f"session: {sid} is being recorded; stop recording first")
        with self.db:
            self.db.execute("BEGIN")
            for table, col in (("events", "session"), ("chunks", "session"),
                               ("segments", "session"), ("sessions", "id")):  # fmt: skip
                self.db.execute(f"DELETE FROM {table} WHERE {col} = ?", (sid,))
        shutil.rmtree(self.root / sid, ignore_errors=True)
        return sid

    # reading the series ------------------------------------------------------------------
    def batches(
        self,
        sid: str,
        segment: int | None = None,
        t_from: float | None = None,
        t_to: float | None = None,
    ) -> Iterator[tuple[Segment, pa.RecordBatch]]:
        """The stored record batches in order (segment, then time), cut to [t_from, t_to] of
        sim time; only the chunks that overlap the range are read."""
        for seg in self.segments(sid):
            if segment is not None and seg.idx != segment:
                continue
            sql, args = _where(
                "SELECT offset, length FROM chunks WHERE session = ? AND segment = ?",
                [sid, seg.idx], (("t_last >= ?", t_from), ("t_first <= ?", t_to)),
            )  # fmt: skip
            chunks = self.db.execute(sql + " ORDER BY offset", args).fetchall()
            if not chunks:
                continue
            path = self.root / sid / seg.file
            with open(path, "rb") as f:
                schema = _read_schema(f)
            with pa.OSFile(str(path)) as f:
                for offset, length in chunks:
                    for batch in _decode(f, offset, length, schema):
                        cut = _cut(batch, t_from, t_to)
                        if cut.num_rows:
                            yield seg, cut

    def row_count(
        self, sid: str, segment: int | None, t_from: float | None, t_to: float | None
    ) -> int:
        """An upper bound of the rows `batches` yields (whole chunks), from the index."""
        sql, args = _where(
            "SELECT COALESCE(SUM(rows), 0) FROM chunks WHERE session = ?", [sid],
            (("segment = ?", segment), ("t_last >= ?", t_from), ("t_first <= ?", t_to)),
        )  # fmt: skip
        return int(self.db.execute(sql, args).fetchone()[0])


def _where(sql: str, args: list[Any], conds: Iterable[tuple[str, Any]]) -> tuple[str, list[Any]]:
    """`sql` and `args` with ` AND cond` for each (cond, value) whose value is not None."""
    for cond, val in conds:
        if val is not None:
            sql += f" AND {cond}"
            args = [*args, val]
    return sql, args


def _read_schema(f: Any) -> pa.Schema:
    reader = pa.ipc.MessageReader.open_stream(pa.PythonFile(f, mode="r"))
    msg = reader.read_next_message()
    if msg.type != "schema":  # pragma: no cover - a file not written by the recorder
        raise RecordingError(500, f"recording: {f.name} does not start with an Arrow schema")
    schema = pa.ipc.read_schema(msg)
    if schema != ARROW_SCHEMA:
        known = {c.name: c for c in ARROW_SCHEMA}
        if any(known.get(c.name) != c for c in schema):
            raise RecordingError(500, f"recording: {f.name} has another column layout")
    return schema


def _decode(
    f: pa.NativeFile, offset: int, length: int, schema: pa.Schema
) -> Iterator[pa.RecordBatch]:
    """The record batches of the chunk at `offset`, read one IPC message at a time (a chunk
    written while the writer was behind can hold many: only one is in memory at once)."""
    f.seek(offset)
    while f.tell() < offset + length:
        msg = pa.ipc.read_message(f)
        if msg.type == "record batch":
            yield _conform(pa.ipc.read_record_batch(msg, schema))


def _conform(batch: pa.RecordBatch) -> pa.RecordBatch:
    """A batch of an older layout (a subset of today's columns: written before a column was
    added) in today's layout, the columns it lacks NaN (not recorded)."""
    if batch.schema == ARROW_SCHEMA:
        return batch
    have = set(batch.schema.names)
    nan = pa.array(np.full(batch.num_rows, np.nan))
    cols = [batch.column(c.name) if c.name in have else nan for c in ARROW_SCHEMA]
    return pa.RecordBatch.from_arrays(cols, schema=ARROW_SCHEMA)


def _cut(batch: pa.RecordBatch, t_from: float | None, t_to: float | None) -> pa.RecordBatch:
    if t_from is None and t_to is None:
        return batch
    t = batch.column("t_s").to_numpy()
    lo = 0 if t_from is None else int(np.searchsorted(t, t_from, "left"))
    hi = len(t) if t_to is None else int(np.searchsorted(t, t_to, "right"))
    return batch.slice(lo, max(0, hi - lo))


def now() -> float:
    return time.time()


@contextlib.contextmanager
def opened(root: Path | str | None = None, recover: bool = True) -> Iterator[Store]:
    store = Store(root, recover)
    try:
        yield store
    finally:
        store.close()
