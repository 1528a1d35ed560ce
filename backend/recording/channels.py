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

    def log_tick(
        self,
        segment: int,
        ns: int,
        plants: Sequence[str],
        modes: Sequence[tuple[int, int]],
        rows: Sequence[list[float]],
    ) -> None:
        """One control tick: every plant's row (RECORD_COLUMNS order) on its group channels;
        `modes` are (depth, heading) codes into MODE_NAMES."""
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        for plant, (dm, hm), row in zip(plants, modes, rows, strict=True):
            head = (sec, nsec, segment, plant, MODE_NAMES[dm], MODE_NAMES[hm], row[0])
            finite = all(map(math.isfinite, row))
            for group, (fmt, get) in FORMATS.items():
                vals = get(row)
                if finite:
                    data = (fmt % (head + vals)).encode()
                else:
                    data = _json_message(head, GROUPS[group], vals)
                self.plant_channel(plant, group).log(data, log_time=ns)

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
