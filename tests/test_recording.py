"""Recorded sessions: storage, crash recovery, and every export read back with the format's own
library (pandas, pyarrow, the mcap reader, scipy.io.loadmat) and compared with the rows fed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from backend.recording.export import Selection, export
from backend.recording.schema import GROUPS, SIGNALS
from backend.recording.store import RecordingError, Store
from backend.recording.synthetic import COMPARE_LABELS, write_segment
from backend.recording.writer import Recorder
from sim.uvms.signals import CATALOGUE

REPO = Path(__file__).resolve().parents[1]
MARKERS_0 = [(1.234, "first marker"), (2.5, "second, with a comma")]
MARKERS_1 = [(0.75, "in compare")]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A finished session: a single-plant segment (3 s) and a compare segment (2 s)."""
    root = tmp_path_factory.mktemp("rec")
    rec = Recorder(root)
    sid = rec.start_session(name="test run", version="test")
    seg0 = write_segment(rec, 3.0, markers=MARKERS_0)
    seg1 = write_segment(rec, 2.0, compare=True, reason="compare", markers=MARKERS_1)
    rec.close()
    assert rec.error is None
    return root, sid, [np.array(seg0), np.array(seg1)]


def expected_table(fed: list[np.ndarray], t_from=None, t_to=None) -> np.ndarray:
    """Rows fed, as the exports order them: segment, tick, plant; cut to the range."""
    out = []
    for arr in fed:
        t = arr[:, 0, 0]
        keep = np.ones(len(t), bool)
        if t_from is not None:
            keep &= t >= t_from
        if t_to is not None:
            keep &= t <= t_to
        out.append(arr[keep].reshape(-1, arr.shape[2]))
    return np.concatenate(out)


def plant_labels(fed: list[np.ndarray]) -> list[str]:
    out = []
    for arr, labels in zip(fed, (["vehicle"], list(COMPARE_LABELS)), strict=True):
        out += labels * arr.shape[0]
    return out


def test_signal_groups_partition_the_recorded_columns():
    cols = [c for g in GROUPS.values() for c in g]
    assert sorted(cols) == sorted(SIGNALS[1:])
    assert len(cols) == len(set(cols))


def test_index_lists_the_session_with_its_segments_markers_and_controllers(recorded):
    root, sid, _ = recorded
    with Store(root) as st:
        (s,) = st.sessions()
        assert s["id"] == sid and s["name"] == "test run" and s["status"] == "complete"
        assert s["segments"] == 2 and s["markers"] == 3 and s["rows"] == 300 + 200 * 3
        assert s["controllers"] == ["asmc", "ndo-asmc", "pid"] and s["bytes"] > 0
        assert st.sessions(controller="pid")[0]["id"] == sid
        assert st.sessions(scenario="sea") == []
        assert st.sessions(since=time.time() + 60) == []
        assert st.resolve("latest") == sid == st.resolve(sid[:12])
        with pytest.raises(RecordingError, match="no recording"):
            st.resolve("nope")
        segs = st.segments(sid)
        assert [g.reason for g in segs] == ["start", "compare"]
        assert segs[1].plants == list(COMPARE_LABELS) and segs[0].plants == ["vehicle"]
        assert segs[1].base_ns > segs[0].base_ns + 2.99e9  # exports' time axis is monotonic
        kinds = [e["kind"] for e in st.events(sid, segment=0)]
        assert kinds.count("marker") == 2 and "rejected" in kinds and "command" in kinds


def test_csv_round_trips_through_pandas(recorded, tmp_path):
    import pandas as pd

    root, _, fed = recorded
    with Store(root) as st:
        path = export(st, "csv", Selection("latest"), tmp_path / "s.csv")
        events = export(st, "events", Selection("latest"), tmp_path)
    assert events.name.endswith(".events.csv")
    df = pd.read_csv(path)
    assert list(df.columns) == ["segment", "plant", "depth_mode", "heading_mode", *SIGNALS]
    np.testing.assert_array_equal(df[list(SIGNALS)].to_numpy(), expected_table(fed))
    assert df["plant"].tolist() == plant_labels(fed)
    ev = pd.read_csv(events)
    assert list(ev.columns) == ["segment", "t_s", "wall_time", "kind", "summary", "data"]
    marks = ev[ev["kind"] == "marker"]
    assert sorted(marks["summary"]) == sorted(n for _, n in MARKERS_0 + MARKERS_1)
    for seg, markers in ((0, MARKERS_0), (1, MARKERS_1)):
        for t, note in markers:
            row = marks[marks["summary"] == note].iloc[0]
            assert row["segment"] == seg and t <= row["t_s"] < t + 0.011
    rejected = ev[ev["kind"] == "rejected"]
    assert len(rejected) == 2 and rejected["summary"].str.contains("setpoints").all()
    assert json.loads(rejected["data"].iloc[0]) == {"status": 422}


def test_csv_of_a_long_session_with_sparse_markers_reads_in_pandas_without_warning(tmp_path):
    """pandas reads a CSV in chunks of rows (low_memory): a text column empty on all rows but
    a few was typed float in its empty chunks and text in the others (DtypeWarning, issue
    23.12). The data CSV has no such column; its markers and events are the `events` CSV."""
    import warnings

    import pandas as pd

    rec = Recorder(tmp_path / "rec")
    sid = rec.start_session(name="long", version="test")
    write_segment(rec, 250.0, markers=[(1.0, "early"), (240.0, "late")], nonfinite=False)
    rec.close()
    assert rec.error is None
    with Store(tmp_path / "rec") as st:
        paths = [export(st, fmt, Selection(sid), tmp_path) for fmt in ("csv", "events")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        df, ev = (pd.read_csv(p) for p in paths)
        np.genfromtxt(paths[0], delimiter=",", names=True, dtype=None, encoding="utf-8",
                      max_rows=10)  # fmt: skip
    assert len(df) == 25_000 and df.notna().all().all()
    assert ev[ev["kind"] == "marker"]["summary"].tolist() == ["early", "late"]


def _check_markers_in_table(df, fed) -> None:
    notes = df["marker"].dropna()
    got = sorted(notes.tolist())
    assert got == sorted(n for _, n in MARKERS_0 + MARKERS_1)
    for seg, markers in ((0, MARKERS_0), (1, MARKERS_1)):
        for t, note in markers:
            row = df[(df["marker"] == note)].iloc[0]
            assert row["segment"] == seg and t <= row["t_s"] < t + 0.011
    assert df["event"].dropna().str.contains("rejected: setpoints").sum() == 2


def test_parquet_round_trips_with_its_metadata(recorded, tmp_path):
    import pyarrow.parquet as pq

    root, sid, fed = recorded
    with Store(root) as st:
        path = export(st, "parquet", Selection(sid), tmp_path / "s.parquet")
    table = pq.read_table(path)
    got = np.column_stack([table.column(c).to_numpy() for c in SIGNALS])
    np.testing.assert_array_equal(got, expected_table(fed))
    meta = table.schema.metadata
    session = json.loads(meta[b"uvms.session"])
    segments = json.loads(meta[b"uvms.segments"])
    events = json.loads(meta[b"uvms.events"])
    assert session["id"] == sid and session["version"] == "test"
    assert segments[0]["meta"] == {"scenario": "pool-depth", "seed": 7}
    assert sum(e["kind"] == "marker" for e in events) == 3
    assert json.loads(meta[b"uvms.units"]) == {s.name: s.unit for s in CATALOGUE}
    _check_markers_in_table(table.to_pandas(), fed)


@pytest.mark.parametrize("small", [False, True], ids=["default", "small-chunks"])
def test_mcap_round_trips_through_the_mcap_reader(recorded, tmp_path, monkeypatch, small):
    from mcap.reader import make_reader
    from test_mcap_export import _check_indexes

    from backend.recording import export as export_module

    if small:  # many blocks (compare rows split by plant) and chunks, events between them
        monkeypatch.setattr(export_module, "MCAP_BLOCK_ROWS", 64)
        monkeypatch.setattr(export_module, "MCAP_CHUNK_BYTES", 20_000)
    root, sid, fed = recorded
    with Store(root) as st:
        path = export(st, "mcap", Selection(sid), tmp_path / "s.mcap")
        segs = st.segments(sid)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        for ch in summary.channels.values():
            assert ch.message_encoding == "json"
            assert schemas[ch.schema_id].encoding == "jsonschema"
            _viewer_parses(json.loads(schemas[ch.schema_id].data), ch.topic)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["uvms.session"]["id"] == sid and "uvms.segment.1" in meta
        rows: dict[tuple[int, str, float], dict] = {}
        markers = []
        times = []
        if small:
            assert len(summary.chunk_indexes) > 50
        _check_indexes(path.read_bytes(), summary)
        for _, ch, msg in reader.iter_messages(log_time_order=False):
            body = json.loads(msg.data)
            ts = body["timestamp"]
            assert ts["sec"] * 1_000_000_000 + ts["nsec"] == msg.log_time
            if ch.topic == "/markers":
                markers.append((body["segment"], body["t_s"], body["note"]))
                continue
            if ch.topic == "/events":
                continue
            plant, group = ch.topic.strip("/").split("/")
            assert body["plant"] == plant
            base = segs[body["segment"]].base_ns
            assert msg.log_time == base + round(body["t_s"] * 1e9)
            times.append(msg.log_time)
            key = (body["segment"], plant, body["t_s"])
            rows.setdefault(key, {}).update({c: body[c] for c in GROUPS[group]})
    expected = expected_table(fed)
    labels = plant_labels(fed)
    segments = [0] * (len(fed[0])) + [1] * (len(fed[1]) * 3)
    got = np.array(
        [
            [t] + [np.nan if (v := rows[(s, p, t)][c]) is None else v for c in SIGNALS[1:]]
            for s, p, t in zip(segments, labels, expected[:, 0], strict=True)
        ]
    )
    nonfinite = ~np.isfinite(expected)  # JSON null: NaN and inf both read back as NaN
    np.testing.assert_array_equal(got[~nonfinite], expected[~nonfinite])
    assert np.isnan(got[nonfinite]).all() and nonfinite.sum() == 4  # 2 per segment
    assert sorted(markers) == sorted(
        [(0, t, n) for t, n in MARKERS_0] + [(1, t, n) for t, n in MARKERS_1]
    )


VIEWER_TYPES = {"boolean", "string", "number", "integer", "object", "array"}


def _viewer_parses(schema: dict, where: str) -> None:
    """The JSON Schema subset Foxglove-compatible viewers turn into datatypes: an object whose
    every property has one plain `type` (a list of types, or none, fails to open)."""
    assert schema.get("type") == "object", where
    for name, prop in schema["properties"].items():
        assert prop.get("type") in VIEWER_TYPES, f"{where}.{name}: type {prop.get('type')!r}"
        if prop["type"] == "object":
            _viewer_parses(prop, f"{where}.{name}")
        if prop["type"] == "array":
            assert prop["items"].get("type") in VIEWER_TYPES


def test_mat_round_trips_through_loadmat(recorded, tmp_path):
    from scipy.io import loadmat

    root, sid, fed = recorded
    with Store(root) as st:
        path = export(st, "mat", Selection(sid), tmp_path / "s.mat")
    m = loadmat(path, squeeze_me=True)
    got = np.column_stack([m[c] for c in SIGNALS])
    np.testing.assert_array_equal(got, expected_table(fed))
    names = list(m["plant_names"])
    assert [names[i - 1] for i in m["plant"]] == plant_labels(fed)
    assert list(m["mode_names"][m["depth_mode"][:3] - 1]) == ["ndo-asmc"] * 3
    mk = m["markers"]
    assert sorted(mk["note"].item()) == sorted(n for _, n in MARKERS_0 + MARKERS_1)
    assert json.loads(str(m["metadata"]["session"].item()))["id"] == sid
    assert {c: str(m["units"][c].item()) for c in SIGNALS} == {s.name: s.unit for s in CATALOGUE}


def test_mat_export_in_several_passes_matches_one_pass(recorded, tmp_path):
    from scipy.io import loadmat

    from backend.recording.export import export_mat

    root, sid, fed = recorded
    with Store(root) as st:
        export_mat(st, Selection(sid), tmp_path / "small.mat", budget_bytes=1)  # 1 column a pass
    m = loadmat(tmp_path / "small.mat", squeeze_me=True)
    np.testing.assert_array_equal(np.column_stack([m[c] for c in SIGNALS]), expected_table(fed))


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mat"])
def test_a_time_range_exports_just_that_range(recorded, tmp_path, fmt):
    import pyarrow.parquet as pq
    from scipy.io import loadmat

    root, sid, fed = recorded
    sel = Selection(sid, t_from=0.5, t_to=1.255)
    with Store(root) as st:
        path = export(st, fmt, sel, tmp_path / f"r.{fmt}")
    if fmt == "csv":
        import pandas as pd

        got = pd.read_csv(path)[list(SIGNALS)].to_numpy()
    elif fmt == "parquet":
        t = pq.read_table(path)
        got = np.column_stack([t.column(c).to_numpy() for c in SIGNALS])
    else:
        m = loadmat(path, squeeze_me=True)
        got = np.column_stack([m[c] for c in SIGNALS])
    want = expected_table(fed, 0.5, 1.255)
    assert got[:, 0].min() >= 0.5 and got[:, 0].max() <= 1.255
    np.testing.assert_array_equal(got, want)


def test_a_bad_range_or_format_is_a_clear_error(recorded, tmp_path):
    root, sid, _ = recorded
    with Store(root) as st:
        with pytest.raises(RecordingError, match="before from"):
            export(st, "csv", Selection(sid, t_from=2.0, t_to=1.0), tmp_path / "x.csv")
        with pytest.raises(RecordingError, match="format: choose"):
            export(st, "xlsx", Selection(sid), tmp_path / "x.xlsx")
        with pytest.raises(RecordingError, match="no recorded rows"):
            export(st, "parquet", Selection(sid, t_from=100.0), tmp_path / "x.parquet")
        assert not (tmp_path / "x.parquet").exists()


def test_rename_notes_and_delete(tmp_path):
    rec = Recorder(tmp_path)
    sid = rec.start_session()
    write_segment(rec, 0.5)
    assert rec.sync()
    with Store(tmp_path) as st:
        with pytest.raises(RecordingError, match="being recorded"):
            st.delete(sid)
        assert st.update(sid, name="dive 3", notes="jets on")["name"] == "dive 3"
        rec.close()
        assert st.session(sid)["notes"] == "jets on"
        st.delete(sid)
        assert st.sessions() == [] and not (tmp_path / sid).exists()


def test_the_live_session_is_readable_while_it_is_written(tmp_path):
    rec = Recorder(tmp_path, flush_s=0.05)
    sid = rec.start_session()
    fed = write_segment(rec, 1.0, nonfinite=False)
    assert rec.sync()
    with Store(tmp_path) as st:
        assert st.session(sid)["status"] == "recording"
        assert st.recover() == []  # a live writer is not "cut short"
        rows = sum(b.num_rows for _, b in st.batches(sid))
        assert rows == len(fed)
        path = export(st, "parquet", Selection(sid), tmp_path / "live.parquet")
        assert path.stat().st_size > 0
    rec.close()


WRITER = textwrap.dedent(
    """
    import sys, time
    from backend.recording.synthetic import row_values
    from backend.recording.writer import Recorder
    rec = Recorder(sys.argv[1])
    rec.start_session()
    rec.begin_segment("pool-depth", ["asmc"], False)
    start = time.monotonic()
    k = 0
    while True:  # 100 Hz of sim time at 1x, until killed
        t = k / 100.0
        rec.rows([("asmc", {"depth": "asmc", "heading": "asmc"}, row_values(t, 0))])
        print(t, flush=True)
        k += 1
        time.sleep(max(0.0, start + k / 100.0 - time.monotonic()))
    """
)


def test_a_writer_killed_with_sigkill_leaves_a_readable_session_missing_under_a_second(
    tmp_path,
):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(tmp_path)], stdout=subprocess.PIPE, env=env, text=True
    )
    last = 0.0
    try:
        for line in proc.stdout:
            last = float(line)
            if last >= 2.37:
                break
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        for line in proc.stdout.read().split():  # printed before the kill, not yet read
            last = float(line)
    finally:
        proc.kill()
    with Store(tmp_path) as st:
        (s,) = st.sessions()
        assert s["status"] == "cut_short"
        t = np.concatenate([b.column("t_s").to_numpy() for _, b in st.batches(s["id"])])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert last - t[-1] <= 1.0, f"lost {last - t[-1]:.2f} s of {last:.2f} s"
    np.testing.assert_allclose(np.diff(t), 0.01)  # nothing missing before the cut


def test_segment_metadata_from_a_live_session():
    from backend.recording.meta import segment_meta, software_version
    from backend.session import Session

    s = Session("pool-depth")
    meta = segment_meta(s)
    json.dumps(meta, allow_nan=False)
    assert meta["seed"] == 7 and meta["scenario"] == "pool-depth"
    assert set(meta["gains"]) == {"depth", "heading"} and "k1" in meta["gains"]["depth"]
    assert meta["scenario_config"]["disturbances"][0]["id"] == "jet-horizontal"
    assert software_version().startswith("uvms-console ")


def test_cli_lists_and_exports_the_latest_session(recorded, tmp_path, capsys):
    import pandas as pd

    from cli.main import main

    root, sid, _ = recorded
    assert main(["sessions", "--dir", str(root), "--controller", "asmc"]) == 0
    out = capsys.readouterr().out
    assert sid in out and "complete" in out and "1 session(s) shown" in out
    assert main(["sessions", "--dir", str(root), "--scenario", "sea"]) == 0
    assert sid not in capsys.readouterr().out
    args = ["export", "latest", "--dir", str(root), "--format", "csv", "--segment", "1"]
    assert main([*args, "--from", "1", "--out", str(tmp_path)]) == 0
    df = pd.read_csv(tmp_path / f"{sid}.csv")
    assert set(df["segment"]) == {1} and df["t_s"].min() == 1.0 and len(df) == 100 * 3
    assert main(["export", "nope", "--dir", str(root), "--format", "mat"]) == 2
    assert "no recording 'nope'" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["csv", "mat"])
def test_exports_do_not_depend_on_how_chunks_are_joined(tmp_path, monkeypatch, fmt):
    """Blocks of 64 rows (chunks joined, segment ends and events across block edges) give the
    same file as one block per segment."""
    from backend.recording import export as ex

    root = tmp_path / "rec"
    rec = Recorder(root)
    sid = rec.start_session()
    write_segment(rec, 1.0, markers=MARKERS_0[:1], sync_every=10)
    write_segment(rec, 0.5, compare=True, markers=MARKERS_1, sync_every=7)
    rec.close()
    with Store(root) as st:
        assert st.db.execute("SELECT COUNT(*) FROM chunks").fetchone()[0] > 15
        whole = export(st, fmt, Selection(sid), tmp_path / f"whole.{fmt}").read_bytes()
        monkeypatch.setattr(ex, "BLOCK_ROWS", 64)
        small = export(st, fmt, Selection(sid), tmp_path / f"small.{fmt}").read_bytes()
    if fmt == "mat":  # the header carries the creation time
        whole, small = whole[128:], small[128:]
    assert whole == small


def test_a_long_flush_is_stored_and_read_back_as_bounded_batches(tmp_path, monkeypatch):
    """A flush that found many rows queued (the writer behind) writes one chunk of several
    record batches; the reader yields them one by one, every row once and in order."""
    from backend.recording import writer as writer_module

    monkeypatch.setattr(writer_module, "BATCH_ROWS", 16)
    root = tmp_path / "rec"
    rec = Recorder(root, flush_s=600.0)  # no timed flush: one per `sync`
    sid = rec.start_session()
    fed = np.array(write_segment(rec, 1.0, sync_every=50))  # flushes of 50 rows
    rec.close()
    with Store(root) as st:
        chunks = st.db.execute("SELECT rows FROM chunks").fetchall()
        assert [r[0] for r in chunks] == [50, 50]
        batches = [b for _, b in st.batches(sid)]
        cut = [b for _, b in st.batches(sid, t_from=0.2, t_to=0.7)]
    assert [b.num_rows for b in batches] == [16, 16, 16, 2] * 2
    got = np.concatenate([b.column("t_s").to_numpy() for b in batches])
    np.testing.assert_array_equal(got, fed[:, 0, 0])
    t_cut = np.concatenate([b.column("t_s").to_numpy() for b in cut])
    np.testing.assert_array_equal(t_cut, fed[20:71, 0, 0])


def test_service_switches_recording_marks_and_deletes_in_two_steps(tmp_path):
    from backend.recording.service import RecordingService

    svc = RecordingService(tmp_path, flush_s=0.05)
    with pytest.raises(RecordingError, match="recording: off"):
        svc.marker("too early")
    first = svc.start("dive")["session"]
    svc.on_segment("pool-depth", ["asmc"], False, "start", {"seed": 7})
    modes = {"depth": "asmc", "heading": "asmc"}
    for k in range(50):
        svc.on_rows([("asmc", modes, [k / 100.0] + [0.0] * (len(SIGNALS) - 1))])
    svc.marker("here")
    svc.on_event("rejected", 0.3, "setpoints: depth out of range", {"status": 422})
    with pytest.raises(RecordingError, match="being recorded"):
        svc.delete(first)
    path = svc.export_file(first, "events", tmp_path)  # the live session, flushed first
    assert "here" in path.read_text()
    svc.stop()
    assert svc.status()["enabled"] is False
    (s,) = svc.sessions()
    assert s["name"] == "dive" and s["markers"] == 1 and s["rows"] == 50
    assert svc.session(first)["segment_list"][0]["meta"] == {"seed": 7}
    ask = svc.delete(first)
    assert ask["deleted"] is False and ask["bytes"] > 0
    with pytest.raises(RecordingError, match="not a valid token"):
        svc.delete(first, "guess")
    assert svc.delete(first, ask["confirm"])["deleted"] is True
    assert svc.sessions() == []
    svc.close()


def test_event_log_entries_become_typed_events():
    from backend.recording.service import describe

    assert describe({"command": "controller", "ok": True, "params": {"mode": "asmc"}}) == (
        "controller", 'controller {"mode":"asmc"}')  # fmt: skip
    assert describe({"command": "add_disturbance", "ok": True})[0] == "disturbance"
    assert describe({"command": "setpoints", "ok": False, "message": "depth: too deep"}) == (
        "rejected", "setpoints: depth: too deep")  # fmt: skip
    assert describe({"command": "reset", "ok": True}) == ("command", "reset")


def test_a_restart_acknowledged_after_its_segment_start_stays_in_the_segment_it_ended(tmp_path):
    rec = Recorder(tmp_path)
    sid = rec.start_session()
    write_segment(rec, 0.5, nonfinite=False)
    write_segment(rec, 0.2, reason="reset", nonfinite=False)  # the segment start came first
    rec.event("command", 0.49, "reset", {"command": "reset", "ok": True})
    rec.event("command", 0.1, "setpoints", {"command": "setpoints", "ok": True})
    rec.close()
    with Store(tmp_path) as st:
        by = {e["summary"]: e["segment"] for e in st.events(sid) if e["kind"] == "command"}
    assert by["reset"] == 0 and by["setpoints"] == 1


def test_a_session_recorded_before_a_column_was_added_reads_with_that_column_nan(
    tmp_path, monkeypatch
):
    """A file of an older layout (today's columns less the current drag, added for the replay
    3D view) stays readable: the columns it lacks are NaN (not recorded), the rest as stored;
    another layout (a column of another type) is a clear 500."""
    import pyarrow as pa

    from backend.recording import writer
    from backend.recording.schema import ARROW_SCHEMA

    old_cols = tuple(c for c in SIGNALS if not c.startswith("current_drag_"))
    assert len(old_cols) == len(SIGNALS) - 3
    old = pa.schema([f for f in ARROW_SCHEMA if f.name not in set(SIGNALS) - set(old_cols)])
    monkeypatch.setattr(writer, "SIGNALS", old_cols)
    monkeypatch.setattr(writer, "ARROW_SCHEMA", old)
    rec = Recorder(tmp_path)
    sid = rec.start_session(name="old")
    rec.begin_segment("pool-depth", ["ndo-asmc"], False, "start", {})
    modes = {"depth": "ndo-asmc", "heading": "ndo-asmc"}
    for k in range(20):
        rec.rows([("ndo-asmc", modes, [k / 100, *(float(k + i) for i in range(1, len(old_cols)))])])
    rec.close()
    monkeypatch.undo()
    with Store(tmp_path) as st:
        table = pa.Table.from_batches([b for _, b in st.batches(sid)])
    assert table.schema == ARROW_SCHEMA and table.num_rows == 20
    assert np.isnan(table.column("current_drag_X_N").to_numpy()).all()
    assert table.column("depth_m").to_numpy()[5] == 5 + old_cols.index("depth_m")
    assert table.column("submerged_fraction").to_numpy()[7] == 7 + old_cols.index(
        "submerged_fraction"
    )
    # a column of another type is not a layout we can read
    bad = pa.schema([pa.field(f.name, pa.float32()) if f.name == "depth_m" else f for f in old])
    monkeypatch.setattr(writer, "SIGNALS", old_cols)
    monkeypatch.setattr(writer, "ARROW_SCHEMA", bad)
    rec = Recorder(tmp_path)
    sid = rec.start_session(name="bad")
    rec.begin_segment("pool-depth", ["ndo-asmc"], False, "start", {})
    rec.rows([("ndo-asmc", modes, [0.0, *(1.0 for _ in range(1, len(old_cols)))])])
    rec.close()
    monkeypatch.undo()
    with Store(tmp_path) as st, pytest.raises(RecordingError) as exc:
        list(st.batches(sid))
    assert exc.value.status == 500 and "another column layout" in exc.value.message
