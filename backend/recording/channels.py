"""The Foxglove channels of a session, shared by the MCAP export and the Foxglove live server,
so both have the same topics, schemas and messages: the definitions live here, the live
server logs through `backend.recording.foxglove_ws` (`SessionChannels`) and the export
writes them with `backend.recording.mcapfile` (`group_messages` builds a block's messages at
once).

Topics: `/<plant>/<group>` per signal group of `backend.recording.schema.GROUPS` per plant
(`vehicle` outside compare mode, the controller in compare mode), `/events` (shaped as
`foxglove.Log`, so a Log panel lists them) and `/markers`. Schemas: `jsonschema`; messages:
JSON with a `timestamp` {sec, nsec} equal to the log time (the wall time the sample was taken).
Numbers are written in their shortest round-tripping form (lossless); non-finite values are
`null` (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
import operator
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from backend.recording.schema import (
    EVENT_JSON_SCHEMA,
    GROUPS,
    MARKER_JSON_SCHEMA,
    MODE_BY_CODE,
    SIGNALS,
    group_json_schema,
    schema_bytes,
)

if TYPE_CHECKING:
    from backend.recording.foxglove_ws import FoxgloveServer

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
EVENTS_TOPIC = "/events"
MARKERS_TOPIC = "/markers"
# (schema name, schema data) of every channel kind
GROUP_SCHEMAS: dict[str, tuple[str, bytes]] = {
    g: (f"uvms.{g}", schema_bytes(group_json_schema(g))) for g in GROUPS
}
EVENT_SCHEMA = ("foxglove.Log", schema_bytes(EVENT_JSON_SCHEMA))
MARKER_SCHEMA = ("uvms.Marker", schema_bytes(MARKER_JSON_SCHEMA))


def plant_topic(plant: str, group: str) -> str:
    return f"/{plant}/{group}"


def timestamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def event_messages(event: dict[str, Any], ns: int) -> list[tuple[str, bytes]]:
    """(topic, message) of a stored event (`Store.events` shape): on /events, and a marker on
    /markers too."""
    ts = timestamp(ns)
    seg, t = event["segment"], event["sim_time"]
    out = []
    if event["kind"] == "marker":
        msg = {"timestamp": ts, "segment": seg, "t_s": t, "note": event["summary"]}
        out.append((MARKERS_TOPIC, json.dumps(msg).encode()))
    level = 3 if event["kind"] == "rejected" else 2
    msg = {"timestamp": ts, "level": level, "message": event["summary"],
           "name": event["kind"], "file": "", "line": 0, "segment": seg, "t_s": t,
           "data": json.dumps(event, default=str)}  # fmt: skip
    out.append((EVENTS_TOPIC, json.dumps(msg).encode()))
    return out


# one row at a time: the live server -----------------------------------------------------
_HEAD = ('{"timestamp":{"sec":%d,"nsec":%d},"segment":%d,"plant":"%s",'
         '"depth_mode":"%s","heading_mode":"%s","t_s":%r')  # fmt: skip


def _formats() -> dict[str, tuple[str, Callable]]:
    """Per group: a %-template of its JSON message and a getter of its columns from a row
    (`%r` of a finite float is its shortest round-tripping text: lossless and fast)."""
    index = {c: i for i, c in enumerate(SIGNALS)}
    out = {}
    for group, cols in GROUPS.items():
        body = "".join(f',"{c}":%r' for c in cols)
        out[group] = (_HEAD + body + "}", operator.itemgetter(*(index[c] for c in cols)))
    return out


FORMATS = _formats()


def row_messages(
    segment: int, ns: int, plant: str, modes: tuple[int, int], row: Sequence[float]
) -> list[tuple[str, bytes]]:
    """(group, message) of one row (RECORD_COLUMNS order) of `plant` at log time `ns`, with
    its (depth, heading) mode codes into MODE_BY_CODE."""
    head = (ns // 1_000_000_000, ns % 1_000_000_000, segment, plant, MODE_BY_CODE[modes[0]],
            MODE_BY_CODE[modes[1]], row[0])  # fmt: skip
    if all(map(math.isfinite, row)):
        return [(g, (fmt % (head + get(row))).encode()) for g, (fmt, get) in FORMATS.items()]
    return [(g, _json_message(head, GROUPS[g], get(row))) for g, (_, get) in FORMATS.items()]


def _json_message(head: tuple, cols: tuple[str, ...], vals: tuple) -> bytes:
    sec, nsec, seg, plant, dm, hm, t = head
    msg: dict[str, Any] = {"timestamp": {"sec": sec, "nsec": nsec}, "segment": seg,
                           "plant": plant, "depth_mode": dm, "heading_mode": hm,
                           "t_s": t if math.isfinite(t) else None}  # fmt: skip
    msg.update((c, v if math.isfinite(v) else None) for c, v in zip(cols, vals, strict=True))
    return json.dumps(msg).encode()


# a block of rows at a time: the export -------------------------------------------------
_ENCODE = msgspec.json.Encoder().encode
_COMMA = ord(",")


def number_texts(values: np.ndarray | pa.Array) -> pa.StringArray:
    """Each number's JSON text followed by a comma (`0.5,`), as one Arrow string array:
    msgspec writes the shortest text that round-trips (the digits of `repr`, exponent
    without `+`), NaN and infinities as `null`. The text of the whole column is encoded
    once, as a JSON list with one more item, and cut after each comma (no copy)."""
    if isinstance(values, pa.Array):
        values = values.to_numpy(zero_copy_only=False)
    items = values.tolist()
    n = len(items)
    items.append(0)
    text = _ENCODE(items)
    commas = np.flatnonzero(np.frombuffer(text, np.uint8) == _COMMA)
    if len(commas) != n:  # pragma: no cover - a number's text never holds a comma
        raise AssertionError(f"number_texts: {len(commas)} commas for {n} numbers")
    offsets = np.empty(n + 1, np.int32)
    offsets[0] = 1  # after "["
    offsets[1:] = commas + 1
    return pa.StringArray.from_buffers(n, pa.py_buffer(offsets), pa.py_buffer(text))


def group_parts(
    segment: int,
    plant: str,
    ns: np.ndarray,
    depth_mode: pa.Array,
    heading_mode: pa.Array,
    columns: dict[str, pa.Array],
) -> dict[str, list[pa.Array | str]]:
    """The messages of one plant's rows (log times `ns`, int64; mode names; every column of
    SIGNALS), group by group, as parts to concatenate row by row (arrays, and text the same
    in every row; `join_parts` makes the messages): the same JSON as `row_messages` gives
    (numbers may be spelt differently, `1e16` for `1e+16`, same value), built by Arrow's and
    msgspec's C code over the whole block. Fields are ordered so that every number is
    followed by a comma."""
    ns = np.asarray(ns, dtype=np.int64)
    sec, nsec = np.divmod(ns, 1_000_000_000)
    text = pa.string()
    head = join_parts(['{"timestamp":{"sec":', pc.cast(pa.array(sec), text), ',"nsec":',
                       pc.cast(pa.array(nsec), text), f'}},"segment":{int(segment)},"t_s":',
                       number_texts(columns["t_s"])])  # fmt: skip
    tail = join_parts([f'"plant":{json.dumps(plant)},"depth_mode":"', depth_mode,
                       '","heading_mode":"', heading_mode, '"}'])  # fmt: skip
    out: dict[str, list[pa.Array | str]] = {}
    for group, cols in GROUPS.items():
        parts: list[pa.Array | str] = [head]
        for c in cols:
            parts += [f'"{c}":', number_texts(columns[c])]
        parts.append(tail)
        out[group] = parts
    return out


def join_parts(parts: Sequence[pa.Array | str]) -> pa.Array:
    """Row i: item i of every array part and the text parts, concatenated."""
    args = [pa.scalar(p) if isinstance(p, str) else p for p in parts]
    return pc.binary_join_element_wise(*args, "")


# the live server's channels -------------------------------------------------------------
class SessionChannels:
    """The channels of one `backend.recording.foxglove_ws.FoxgloveServer`, created on first
    use (events and markers at once)."""

    def __init__(self, server: FoxgloveServer) -> None:
        self.server = server
        self._plant: dict[tuple[str, str], int] = {}
        self._by_topic = {
            EVENTS_TOPIC: self._channel(EVENTS_TOPIC, EVENT_SCHEMA),
            MARKERS_TOPIC: self._channel(MARKERS_TOPIC, MARKER_SCHEMA),
        }

    def _channel(self, topic: str, schema: tuple[str, bytes]) -> int:
        name, data = schema
        return self.server.add_channel(
            topic, MESSAGE_ENCODING, name, data.decode(), SCHEMA_ENCODING
        )

    def plant_channel(self, plant: str, group: str) -> int:
        key = (plant, group)
        cid = self._plant.get(key)
        if cid is None:
            cid = self._channel(plant_topic(plant, group), GROUP_SCHEMAS[group])
            self._plant[key] = cid
        return cid

    def log_rows(
        self,
        segment: int,
        ns: Sequence[int],
        plants: Sequence[str],
        modes: Sequence[tuple[int, int]],
        rows: Sequence[Sequence[float]],
    ) -> None:
        """Rows (RECORD_COLUMNS order, one plant each, with its log time, plant name and
        (depth, heading) mode codes into MODE_BY_CODE) on their group channels; a plant's
        messages are built only if someone subscribed to one of its channels."""
        items = []
        for t_ns, plant, mode, row in zip(ns, plants, modes, rows, strict=True):
            cids = {g: self.plant_channel(plant, g) for g in GROUPS}
            if not any(map(self.server.subscribed, cids.values())):
                continue
            for group, msg in row_messages(segment, t_ns, plant, mode, row):
                items.append((cids[group], msg, t_ns))
        self.server.log(items)

    def log_event(self, event: dict[str, Any], ns: int) -> None:
        """A stored event (`Store.events` shape): markers on /markers too."""
        self.server.log([(self._by_topic[t], msg, ns) for t, msg in event_messages(event, ns)])
