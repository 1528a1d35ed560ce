"""What a recording holds, column by column: one source for the stored layout, the exports'
column names and the MCAP / Foxglove channels.

A stored row is one plant at one control tick: `plant` (the plant's slot in its segment),
`depth_mode` and `heading_mode` (codes into `MODES`), then every column of
the signal catalogue (`sim/uvms/signals.py`: names, units, groups) as float64 (SI, angles in
degrees). Compare mode has three slots per tick, one plant otherwise.

The catalogue's signal groups split the columns for MCAP and the Foxglove live server (one
channel per group per plant, `/<slot>/<group>`); `t_s` is in every group's message.
"""

from __future__ import annotations

import json
from typing import Any

import pyarrow as pa

from sim.control.channel import MODES
from sim.uvms import signals

SIGNALS: tuple[str, ...] = signals.NAMES  # t_s first
UNITS: dict[str, str] = {s.name: s.unit for s in signals.CATALOGUE}  # the exports carry them
CODE_COLUMNS: tuple[str, ...] = ("plant", "depth_mode", "heading_mode")  # int8
# Unix time (s) at which the physics process took the row: MCAP and Foxglove log times (a
# recording switched on late in sim time, paused or at another time scale is stamped with the
# wall clock, not with `t_s`); NaN in recordings made before it was kept
WALL_COLUMN = "wall_s"
MODE_BY_CODE: tuple[str, ...] = tuple(MODES)  # a stored mode code -> the mode
SINGLE_SLOT = "vehicle"  # the one plant of a segment outside compare mode

ARROW_SCHEMA = pa.schema(
    [pa.field(c, pa.int8()) for c in CODE_COLUMNS]
    + [pa.field(c, pa.float64()) for c in (*SIGNALS, WALL_COLUMN)]
)

GROUPS: dict[str, tuple[str, ...]] = {
    g: signals.group_signals(g) for g in signals.GROUPS if g != "time"
}
"""MCAP / Foxglove group -> its signals (the catalogue's `group`); `t_s` is in every group."""


def slot_names(labels: list[str] | tuple[str, ...], compare: bool) -> list[str]:
    """Stable names of a segment's plants: the controller in compare mode, `vehicle` else (a
    single plant's label changes with its controller; the mode is in every row)."""
    return list(labels) if compare else [SINGLE_SLOT] * len(labels)


def unit_of(column: str) -> str:
    """The unit of a signal (the catalogue's: SI, angles in deg, '1' dimensionless)."""
    return signals.BY_NAME[column].unit


_TIMESTAMP = {
    "type": "object",
    "title": "time",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer"}},
    "required": ["sec", "nsec"],
}


def group_json_schema(group: str) -> dict[str, Any]:
    """The JSON Schema of one signal group's messages (MCAP `jsonschema` encoding), in the
    subset Foxglove-compatible viewers parse: every property one `type` of boolean, string,
    number, integer, object or array."""
    props: dict[str, Any] = {
        "timestamp": {**_TIMESTAMP, "description": "wall time the sample was taken"},
        "segment": {"type": "integer"},
        "plant": {"type": "string"},
        "depth_mode": {"type": "string", "enum": list(MODE_BY_CODE)},
        "heading_mode": {"type": "string", "enum": list(MODE_BY_CODE)},
        "t_s": {"type": "number", "description": "sim time in the segment, s"},
    }
    for col in GROUPS[group]:
        # one plain type per field: Foxglove-compatible viewers reject type lists; a
        # non-finite value is sent as null all the same
        sig = signals.BY_NAME[col]
        text = f"{sig.description}, {sig.unit}; null: NaN/inf"
        props[col] = {"type": "number", "description": text}
    return {
        "title": f"uvms.{group}",
        "type": "object",
        "properties": props,
        "required": list(props),
    }


EVENT_JSON_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "An event of the session: command (applied or rejected), disturbance, "
    "controller switch, alert, marker. Shaped as foxglove.Log so a Log panel shows it.",
    "type": "object",
    "properties": {
        "timestamp": _TIMESTAMP,
        "level": {"type": "integer", "description": "2 info, 3 warning (rejected command)"},
        "message": {"type": "string"},
        "name": {"type": "string", "description": "event kind"},
        "file": {"type": "string"},
        "line": {"type": "integer"},
        "segment": {"type": "integer"},
        "t_s": {"type": "number"},
        "data": {"type": "string", "description": "the event as JSON"},
    },
    "required": ["timestamp", "level", "message", "name", "segment", "t_s", "data"],
}

MARKER_JSON_SCHEMA: dict[str, Any] = {
    "title": "uvms.Marker",
    "type": "object",
    "properties": {
        "timestamp": _TIMESTAMP,
        "segment": {"type": "integer"},
        "t_s": {"type": "number"},
        "note": {"type": "string"},
    },
    "required": ["timestamp", "segment", "t_s", "note"],
}


def schema_bytes(schema: dict[str, Any]) -> bytes:
    return json.dumps(schema, separators=(",", ":")).encode()
