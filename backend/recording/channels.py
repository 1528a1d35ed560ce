"""The Foxglove channels of a session, shared by the MCAP export and the Foxglove live server
(`foxglove-sdk`; one `Context` per file or server), so both have the same topics, schemas and
messages.

Topics: `/<plant>/<group>` per signal group of `backend.recording.schema.GROUPS` per plant
(`vehicle` outside compare mode, the controller in compare mode), `/events` (shaped as
`foxglove.Log`, so a Log panel lists them) and `/markers`. Schemas: `jsonschema`; messages:
JSON with a `timestamp` {sec, nsec} equal to the log time, `base_ns + t_s` of the segment.
Non-finite values are `null` (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
import operator
from collections.abc import Callable, Sequence
from typing import Any

import foxglove
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from backend.recording.schema import (
    EVENT_JSON_SCHEMA,
    GROUPS,
    MARKER_JSON_SCHEMA,
    MODE_NAMES,
    SIGNALS,
    group_json_schema,
    schema_bytes,
)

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


def _schema(name: str, schema: dict[str, Any]) -> foxglove.Schema:
    return foxglove.Schema(name=name, encoding="jsonschema", data=schema_bytes(schema))


def timestamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


class SessionChannels:
    """The channels of one `foxglove.Context`, created on first use."""

    def __init__(self, context: foxglove.Context) -> None:
        self.context = context
        self._schemas = {g: _schema(f"uvms.{g}", group_json_schema(g)) for g in GROUPS}
        self._plant: dict[tuple[str, str], foxglove.Channel] = {}
        self.events = self._channel("/events", _schema("foxglove.Log", EVENT_JSON_SCHEMA))
        self.markers = self._channel("/markers", _schema("uvms.Marker", MARKER_JSON_SCHEMA))

    def _channel(self, topic: str, schema: foxglove.Schema) -> foxglove.Channel:
        return foxglove.Channel(topic, schema=schema, message_encoding="json", context=self.context)

    def plant_channel(self, plant: str, group: str) -> foxglove.Channel:
        key = (plant, group)
        ch = self._plant.get(key)
        if ch is None:
            ch = self._plant[key] = self._channel(f"/{plant}/{group}", self._schemas[group])
        return ch

    def log_rows(
        self,
        segment: int,
        ns: Sequence[int],
        plants: Sequence[str],
        modes: Sequence[tuple[int, int]],
        rows: Sequence[list[float]],
        finite: Sequence[bool] | None = None,
    ) -> None:
        """Rows (RECORD_COLUMNS order, one plant each, with its log time, plant name and
        (depth, heading) mode codes into MODE_NAMES) on their group channels. `finite[i]`:
        row i has no NaN or infinity (computed here when not given)."""
        groups = list(FORMATS.items())
        chans = {p: [self.plant_channel(p, g).log for g, _ in groups] for p in set(plants)}
        names = MODE_NAMES
        for i, row in enumerate(rows):
            t_ns = ns[i]
            dm, hm = modes[i]
            plant = plants[i]
            head = (t_ns // 1_000_000_000, t_ns % 1_000_000_000, segment, plant, names[dm],
                    names[hm], row[0])  # fmt: skip
            ok = finite[i] if finite is not None else all(map(math.isfinite, row))
            for log, (group, (fmt, get)) in zip(chans[plant], groups, strict=True):
                if ok:
                    log((fmt % (head + get(row))).encode(), log_time=t_ns)
                else:
                    log(_json_message(head, GROUPS[group], get(row)), log_time=t_ns)

    def log_batch(
        self,
        segment: int,
        ns: np.ndarray,
        plants: pa.Array,
        depth_mode: pa.Array,
        heading_mode: pa.Array,
        columns: dict[str, pa.Array],
    ) -> None:
        """Many rows at once (the export): the same messages as `log_rows`, built by Arrow's
        C++ kernels (its float to text cast is the shortest round-tripping form, as `repr`)."""
        lit = pa.scalar
        t_ns = pa.array(ns)
        sec = pc.cast(pc.divide(t_ns, 1_000_000_000), pa.string())
        nsec = pc.cast(pc.subtract(t_ns, pc.multiply(pc.divide(t_ns, 1_000_000_000),
                                                        1_000_000_000)), pa.string())  # fmt: skip
        head = [lit('{"timestamp":{"sec":'), sec, lit(',"nsec":'), nsec,
                lit('},"segment":' + str(segment) + ',"plant":"'), plants, lit('","depth_mode":"'),
                depth_mode, lit('","heading_mode":"'), heading_mode, lit('","t_s":'),
                _text(columns["t_s"])]  # fmt: skip
        names = plants.to_pylist()
        one = names[0] if len(set(names)) == 1 else None
        times = ns.tolist()
        for group, cols in GROUPS.items():
            parts = list(head)
            for c in cols:
                parts += [lit(f',"{c}":'), _text(columns[c])]
            parts.append(lit("}"))
            msgs = pc.cast(pc.binary_join_element_wise(*parts, ""), pa.binary()).to_pylist()
            # group by group: each channel's messages stay in time order (MCAP readers merge)
            if one is not None:
                log = _raw_log(self.plant_channel(one, group))
                for msg, t in zip(msgs, times, strict=True):
                    log(msg, t)
            else:
                for msg, t, plant in zip(msgs, times, names, strict=True):
                    _raw_log(self.plant_channel(plant, group))(msg, t)

    def log_event(self, event: dict[str, Any], ns: int) -> None:
        """A stored event (`Store.events` shape): markers on /markers too."""
        ts = timestamp(ns)
        seg, t = event["segment"], event["sim_time"]
        if event["kind"] == "marker":
            msg = {"timestamp": ts, "segment": seg, "t_s": t, "note": event["summary"]}
            self.markers.log(json.dumps(msg).encode(), log_time=ns)
        level = 3 if event["kind"] == "rejected" else 2
        msg = {"timestamp": ts, "level": level, "message": event["summary"],
               "name": event["kind"], "file": "", "line": 0, "segment": seg, "t_s": t,
               "data": json.dumps(event, default=str)}  # fmt: skip
        self.events.log(json.dumps(msg).encode(), log_time=ns)


def _json_message(head: tuple, cols: tuple[str, ...], vals: tuple) -> bytes:
    sec, nsec, seg, plant, dm, hm, t = head
    msg: dict[str, Any] = {"timestamp": {"sec": sec, "nsec": nsec}, "segment": seg,
                           "plant": plant, "depth_mode": dm, "heading_mode": hm,
                           "t_s": t if math.isfinite(t) else None}  # fmt: skip
    msg.update((c, v if math.isfinite(v) else None) for c, v in zip(cols, vals, strict=True))
    return json.dumps(msg).encode()


def _raw_log(channel: foxglove.Channel) -> Callable[[bytes, int], None]:
    """`log(bytes, log_time)`: the SDK's native channel when it has one (skips the Python
    wrapper's type checks, ~40 % of the cost per message for an export's millions), else the
    public `Channel.log`."""
    base = getattr(channel, "base", None)
    if base is not None and callable(getattr(base, "log", None)):
        return base.log  # (msg, log_time[, sink_id])
    return lambda msg, t: channel.log(msg, log_time=t)


def _text(values: pa.Array) -> pa.Array:
    """Floats as JSON number text; NaN and infinities as null."""
    return pc.if_else(pc.is_finite(values), pc.cast(values, pa.string()), "null")
