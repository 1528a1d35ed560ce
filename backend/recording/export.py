"""Exports of a recorded session: CSV, Parquet, MCAP, MATLAB .mat. Each streams chunk by chunk
from the store (a one-hour session is never in memory twice), over one segment or all, cut to a
sim-time range `[t_from, t_to]` (seconds of `t_s`, applied within each segment).

Tables (CSV, Parquet, .mat) have one row per plant per control tick and one column per signal
(`segment`, `plant`, `depth_mode`, `heading_mode`, then `sim.uvms.simulation.RECORD_COLUMNS`,
whose names carry their units: `_m`, `_deg`, `_N`, ...). Parquet adds two text columns,
`marker` (the notes of the operator markers) and `event` (`kind: summary` of every other event),
filled on the first plant's row at or just after each one's time (the last row if later). The
CSV's markers and events are a CSV of their own, `events` (`<id>.events.csv`, one row each), so
that every column of the data CSV is filled on every row (see export_csv).
Parquet also carries the session, segments (scenario, parameters, gains, seeds, version) and the
full event list as JSON in its key-value metadata (`uvms.session`, `uvms.segments`,
`uvms.events`, `uvms.units`: each signal's unit from the catalogue).

MCAP: one channel per signal group per plant (`/<plant>/<group>`, `jsonschema` schemas from
`backend.recording.schema`, JSON messages with a `timestamp` {sec, nsec}), `/events` (shaped as
`foxglove.Log`) and `/markers`, and metadata records `uvms.session` and `uvms.segment.<i>`. Log
time = the wall time at which each sample was taken (its `wall_s`) or each event happened;
recordings made before rows kept it: the segment's `base_ns` + `t_s`. Topics, schemas
and messages are those of the Foxglove live server (`backend.recording.channels`); blocks of
`MCAP_BLOCK_ROWS` rows become messages at once and `backend.recording.mcapfile` writes them
(zstd chunks of `MCAP_CHUNK_BYTES`, compressed on a second thread).

.mat: a MATLAB v5 file, one top-level variable per column (`t_s`, `depth_m`, ...; `plant`,
`depth_mode`, `heading_mode` are 1-based indices into the cell arrays `plant_names` and
`mode_names`), the structs `markers`, `events`, `metadata` and `units`. MAT v5 writes each variable
whole, so the export makes passes over the chunks, each collecting as many columns as fit in
`MAT_BUDGET_BYTES` (64 MB: 23 columns of a one-hour single-plant session), and appends them:
peak memory is about twice that budget, whatever the session's length, and an hour at 100 Hz
takes four passes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from backend.recording.schema import GROUPS, MODE_BY_CODE, SIGNALS, UNITS, WALL_COLUMN
from backend.recording.store import RecordingError, Segment, Store

FORMATS = ("csv", "events", "parquet", "mcap", "mat")
SUFFIX = {"csv": ".csv", "events": ".events.csv", "parquet": ".parquet", "mcap": ".mcap",
          "mat": ".mat"}  # fmt: skip
MAT_BUDGET_BYTES = 64 * 1024 * 1024
PARQUET_ROW_GROUP = 50_000
BLOCK_ROWS = 16_384
MCAP_CHUNK_BYTES = 4 * 1024 * 1024  # uncompressed bytes per MCAP chunk
MCAP_BLOCK_ROWS = 8_192  # rows turned into messages at once (bounds the peak)
SEGMENT_MAX = 2**31 - 1  # a segment index SQLite and Arrow hold (one past: a 422, not a 500)


@cache
def _modes() -> pa.Array:
    """The mode names by code as an Arrow array."""
    return pa.array(MODE_BY_CODE)


@dataclass(frozen=True, slots=True)
class Selection:
    """What to export: a session, optionally one segment, a sim-time range."""

    session: str
    segment: int | None = None
    t_from: float | None = None
    t_to: float | None = None

    def __post_init__(self) -> None:
        if self.segment is not None and not 0 <= self.segment <= SEGMENT_MAX:
            raise RecordingError(422, f"segment: an index from 0 to {SEGMENT_MAX}")
        for name in ("t_from", "t_to"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise RecordingError(422, f"{name}: must be a finite number of seconds")
        if self.t_from is not None and self.t_to is not None and self.t_to < self.t_from:
            raise RecordingError(422, f"to: {self.t_to} is before from {self.t_from}")


# shared: batches with their segment's end flagged, and events assigned to rows --------------
def _batches(
    store: Store, sel: Selection, min_rows: int | None = None
) -> Iterator[tuple[Segment, pa.RecordBatch, bool]]:
    """(segment, batch, last batch of its segment) in order; the stored chunks (half a second
    each) are joined into blocks of at least `min_rows` rows within a segment, so that the
    per-call costs of the Arrow kernels and writers are spread over many rows."""
    min_rows = BLOCK_ROWS if min_rows is None else min_rows
    block: list[pa.RecordBatch] = []
    rows = 0
    seg: Segment | None = None

    def joined() -> pa.RecordBatch:
        if len(block) == 1:
            return block[0]
        return pa.Table.from_batches(block).combine_chunks().to_batches()[0]

    for s, batch in store.batches(sel.session, sel.segment, sel.t_from, sel.t_to):
        if seg is not None and s.idx != seg.idx:
            yield seg, joined(), True
            block, rows = [], 0
        elif rows >= min_rows:
            yield seg, joined(), False  # type: ignore[misc]
            block, rows = [], 0
        seg = s
        block.append(batch)
        rows += batch.num_rows
    if seg is not None:
        yield seg, joined(), True


class _Annotator:
    """Places each event on a row: the first plant's first row at or after its time."""

    def __init__(self, events: list[dict[str, Any]]) -> None:
        self.by_seg: dict[int, list[dict[str, Any]]] = {}
        for e in events:
            self.by_seg.setdefault(e["segment"], []).append(e)

    def take(self, seg: int, t_last: float, last: bool) -> list[dict[str, Any]]:
        """The segment's pending events up to `t_last` (all of them at the segment's end)."""
        pending = self.by_seg.get(seg, [])
        n = len(pending) if last else sum(1 for e in pending if e["sim_time"] <= t_last)
        out, self.by_seg[seg] = pending[:n], pending[n:]
        return out

    def columns(self, seg: int, batch: pa.RecordBatch, last: bool) -> tuple[pa.Array, pa.Array]:
        n = batch.num_rows
        t = batch.column("t_s").to_numpy()
        first = np.flatnonzero(batch.column("plant").to_numpy() == 0)
        marker: list[str | None] = [None] * n
        other: list[str | None] = [None] * n
        for e in self.take(seg, float(t[-1]), last):
            k = int(np.searchsorted(t[first], e["sim_time"], "left"))
            row = int(first[min(k, len(first) - 1)])
            text = e["summary"] if e["kind"] == "marker" else f"{e['kind']}: {e['summary']}"
            col = marker if e["kind"] == "marker" else other
            col[row] = text if col[row] is None else f"{col[row]}; {text}"
        return pa.array(marker, pa.string()), pa.array(other, pa.string())


def _table(seg: Segment, batch: pa.RecordBatch, ann: _Annotator | None, last: bool) -> pa.Table:
    """A stored batch as the export table: codes to names, events as text columns (none
    without an annotator: the CSV's, whose events are the `events` export)."""
    n = batch.num_rows
    plants = pa.array(seg.plants)
    cols = {
        "segment": pa.array(np.full(n, seg.idx, dtype=np.int16)),
        "plant": plants.take(batch.column("plant")),
        "depth_mode": _modes().take(batch.column("depth_mode")),
        "heading_mode": _modes().take(batch.column("heading_mode")),
    }
    cols.update({c: batch.column(c) for c in SIGNALS})
    if ann is not None:
        cols["marker"], cols["event"] = ann.columns(seg.idx, batch, last)
    return pa.table(cols)


def _metadata(store: Store, sel: Selection) -> dict[str, Any]:
    session = store.session(sel.session)
    segs = [s.to_dict() for s in store.segments(session["id"])]
    if sel.segment is not None:
        segs = [s for s in segs if s["idx"] == sel.segment]
    return {
        "session": session,
        "segments": segs,
        "range": {"segment": sel.segment, "from": sel.t_from, "to": sel.t_to},
    }


def _events(store: Store, sel: Selection) -> list[dict[str, Any]]:
    return store.events(sel.session, sel.segment, sel.t_from, sel.t_to)


# CSV -----------------------------------------------------------------------------------------
# The data CSV has no text columns beside the plant and mode names, which every row fills: a
# column of notes empty on all rows but a few makes pandas' chunked reader (low_memory, chunks
# of 2^k rows) type the empty chunks float and the others text, and warn (DtypeWarning); a
# quoted empty cell reads as empty too. Markers and events are their own CSV (`events`).
def export_csv(store: Store, sel: Selection, out: Path) -> int:
    rows = 0
    writer: pacsv.CSVWriter | None = None
    with open(out, "wb") as f:
        for seg, batch, last in _batches(store, sel):
            table = _table(seg, batch, None, last)
            if writer is None:
                writer = pacsv.CSVWriter(f, table.schema)
            writer.write_table(table)
            rows += table.num_rows
        if writer is None:
            raise RecordingError(404, "range: no recorded rows in the selection")
        writer.close()
    return rows


def export_events(store: Store, sel: Selection, out: Path) -> int:
    """The CSV's companion: one row per marker or event in the selection, in time order,
    `segment, t_s, wall_time, kind, summary, data` (summary: a marker's note; data: the
    event's parameters as JSON). Joins the data CSV on `segment` and `t_s`."""
    events = _events(store, sel)
    table = pa.table({
        "segment": pa.array([e["segment"] for e in events], pa.int16()),
        "t_s": pa.array([e["sim_time"] for e in events], pa.float64()),
        "wall_time": pa.array([e["wall_time"] for e in events], pa.float64()),
        "kind": pa.array([e["kind"] for e in events], pa.string()),
        "summary": pa.array([e["summary"] for e in events], pa.string()),
        "data": pa.array([json.dumps(e["data"]) for e in events], pa.string()),
    })  # fmt: skip
    pacsv.write_csv(table, out)
    return len(events)


# Parquet -------------------------------------------------------------------------------------
def export_parquet(store: Store, sel: Selection, out: Path) -> int:
    ann = _Annotator(events := _events(store, sel))
    meta = _metadata(store, sel)
    kv = {
        "uvms.session": json.dumps(meta["session"]),
        "uvms.segments": json.dumps(meta["segments"]),
        "uvms.range": json.dumps(meta["range"]),
        "uvms.events": json.dumps(events),
        "uvms.units": json.dumps(UNITS),
    }
    writer: pq.ParquetWriter | None = None
    pending: list[pa.Table] = []
    rows = pend = 0
    for seg, batch, last in _batches(store, sel):
        table = _table(seg, batch, ann, last)
        if writer is None:
            schema = table.schema.with_metadata(kv)
            writer = pq.ParquetWriter(out, schema, compression="zstd")
        pending.append(table.replace_schema_metadata(kv))
        pend += table.num_rows
        if pend >= PARQUET_ROW_GROUP:
            writer.write_table(pa.concat_tables(pending), row_group_size=pend)
            rows, pending, pend = rows + pend, [], 0
    if writer is None:
        raise RecordingError(404, "range: no recorded rows in the selection")
    if pending:
        writer.write_table(pa.concat_tables(pending), row_group_size=pend)
        rows += pend
    writer.close()
    return rows


# MCAP ----------------------------------------------------------------------------------------
def _log_ns(wall: float | None, base_ns: int, sim_time: float) -> int:
    """An event's log time: the wall time it happened, or (recorded without one) the
    segment's base + its sim time."""
    if wall is not None and math.isfinite(wall):
        return round(wall * 1e9)
    return base_ns + round(sim_time * 1e9)


def export_mcap(store: Store, sel: Selection, out: Path) -> int:
    from backend.recording import channels as ch
    from backend.recording.mcapfile import McapFile

    meta = _metadata(store, sel)
    bases = {s["idx"]: s["base_ns"] for s in meta["segments"]}
    ann = _Annotator(_events(store, sel))
    rows = 0
    with McapFile(out, MCAP_CHUNK_BYTES) as f:
        f.metadata("uvms.session", _str_dict(meta["session"]))
        for s in meta["segments"]:
            f.metadata(f"uvms.segment.{s['idx']}", _str_dict(s))
        # every channel before the first message (the chunks are written on another thread)
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        topics = [(ch.EVENTS_TOPIC, ch.EVENT_SCHEMA), (ch.MARKERS_TOPIC, ch.MARKER_SCHEMA)]
        for plant in dict.fromkeys(p for s in meta["segments"] for p in s["plants"]):
            topics += [(ch.plant_topic(plant, g), ch.GROUP_SCHEMAS[g]) for g in GROUPS]
        for topic, (name, data) in topics:
            if name not in schema_ids:
                schema_ids[name] = f.schema(name, ch.SCHEMA_ENCODING, data)
            channel_ids[topic] = f.channel(topic, schema_ids[name], ch.MESSAGE_ENCODING)

        def events(seg: int, t_last: float, last: bool) -> None:
            for e in ann.take(seg, t_last, last):
                ns = _log_ns(e.get("wall_time"), bases[seg], e["sim_time"])
                for topic, msg in ch.event_messages(e, ns):
                    f.messages(channel_ids[topic], np.array([ns]), [msg])

        for seg, joined, last in _batches(store, sel, MCAP_BLOCK_ROWS):
            t_last = float(joined.column("t_s")[-1].as_py())
            events(seg.idx, t_last, False)
            for lo in range(0, joined.num_rows, MCAP_BLOCK_ROWS):  # a stored chunk may be long
                batch = joined.slice(lo, MCAP_BLOCK_ROWS)
                codes = batch.column("plant").to_numpy()
                for k, plant in enumerate(seg.plants):
                    part = batch if len(seg.plants) == 1 else batch.filter(pa.array(codes == k))
                    if not part.num_rows:
                        continue
                    t = part.column("t_s").to_numpy()
                    wall = part.column(WALL_COLUMN).to_numpy()
                    ns = np.where(  # int64 sums: a float64 of Unix ns is not exact
                        np.isfinite(wall),
                        np.round(np.nan_to_num(wall) * 1e9).astype(np.int64),
                        seg.base_ns + np.round(t * 1e9).astype(np.int64),
                    )
                    msgs = ch.group_parts(
                        seg.idx, plant, ns, _modes().take(part.column("depth_mode")),
                        _modes().take(part.column("heading_mode")),
                        {c: part.column(c) for c in SIGNALS},
                    )  # fmt: skip
                    for group, parts in msgs.items():
                        f.messages(channel_ids[ch.plant_topic(plant, group)], ns, parts)
            rows += joined.num_rows
            if last:
                events(seg.idx, t_last, True)
    if not rows:
        raise RecordingError(404, "range: no recorded rows in the selection")
    return rows


def _str_dict(d: dict[str, Any]) -> dict[str, str]:
    """MCAP metadata values are strings: JSON for anything that is not one."""
    return {k: v if isinstance(v, str) else json.dumps(v) for k, v in d.items()}


# MATLAB --------------------------------------------------------------------------------------
def export_mat(
    store: Store, sel: Selection, out: Path, budget_bytes: int = MAT_BUDGET_BYTES
) -> int:
    from scipy.io import savemat

    meta = _metadata(store, sel)
    names: list[str] = []
    for s in meta["segments"]:
        names += [p for p in s["plants"] if p not in names]
    slot_index = {s["idx"]: np.array([names.index(p) + 1 for p in s["plants"]], np.int16)
                  for s in meta["segments"]}  # fmt: skip
    n_rows = max(1, store.row_count(sel.session, sel.segment, sel.t_from, sel.t_to))
    per_pass = max(1, budget_bytes // (8 * n_rows))
    columns = ["segment", "plant", "depth_mode", "heading_mode", *SIGNALS]
    rows = 0
    with open(out, "wb") as f:
        # savemat on an open file writes the header only at offset 0: later calls append
        def put(variables: dict[str, Any]) -> None:
            savemat(f, variables, do_compression=False, oned_as="column")

        for start in range(0, len(columns), per_pass):
            part = columns[start : start + per_pass]
            got: dict[str, list[np.ndarray]] = {c: [] for c in part}
            for seg, batch, _ in _batches(store, sel):
                for c in part:
                    if c == "segment":
                        arr = np.full(batch.num_rows, seg.idx, np.int16)
                    elif c == "plant":
                        arr = slot_index[seg.idx][batch.column("plant").to_numpy()]
                    elif c in ("depth_mode", "heading_mode"):
                        arr = batch.column(c).to_numpy().astype(np.int8) + 1
                    else:
                        arr = batch.column(c).to_numpy()
                    got[c].append(arr)
            if not got[part[0]]:
                raise RecordingError(404, "range: no recorded rows in the selection")
            for c in part:
                arr = np.concatenate(got.pop(c))
                rows = len(arr)
                put({c: arr})
                del arr
        events = _events(store, sel)
        markers = [e for e in events if e["kind"] == "marker"]
        others = [e for e in events if e["kind"] != "marker"]
        put(
            {
                "plant_names": np.array(names, dtype=object),
                "mode_names": np.array(MODE_BY_CODE, dtype=object),
                "units": dict(UNITS),
                "markers": _mat_struct(markers, {"note": "summary"}),
                "events": _mat_struct(others, {"kind": "kind", "summary": "summary"}),
                "metadata": {k: json.dumps(v) for k, v in meta.items()},
            }
        )
    return rows


def _mat_struct(events: list[dict[str, Any]], text: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {
        "segment": np.array([e["segment"] for e in events], dtype=np.float64),
        "t_s": np.array([e["sim_time"] for e in events], dtype=np.float64),
    }
    for field, key in text.items():
        out[field] = np.array([e[key] for e in events], dtype=object)
    out["data"] = np.array([json.dumps(e["data"]) for e in events], dtype=object)
    return out


EXPORTERS: dict[str, Callable[[Store, Selection, Path], int]] = {
    "csv": export_csv,
    "events": export_events,
    "parquet": export_parquet,
    "mcap": export_mcap,
    "mat": export_mat,
}


def export(store: Store, fmt: str, sel: Selection, out: Path | str | None = None) -> Path:
    """Export `sel` to `out` (default `<session id>.<ext>` in the working directory)."""
    if fmt not in EXPORTERS:
        raise RecordingError(422, f"format: choose one of {', '.join(FORMATS)} (got {fmt!r})")
    sid = store.resolve(sel.session)
    sel = Selection(sid, sel.segment, sel.t_from, sel.t_to)
    path = Path(out) if out is not None else Path(f"{sid}{SUFFIX[fmt]}")
    if path.is_dir():
        path = path / f"{sid}{SUFFIX[fmt]}"
    tmp = path.with_name(path.name + ".part")
    try:
        EXPORTERS[fmt](store, sel, tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
