"""The Foxglove live server (`uvms serve --foxglove-port N`, off by default): the live session on
the Foxglove WebSocket protocol (foxglove-sdk), for a Foxglove or Lichtblick app to connect to,
with the same channels, schemas and messages as the MCAP export (`backend.recording.channels`).

Runs in the web process, fed like the recorder (`on_segment`, `on_rows`, `on_event`); the SDK's
server runs on its own threads. Log time = the segment's base (its wall-clock start, kept
monotonic over segments as in the store) + sim time, as in the export.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from typing import Any

import foxglove

from backend.recording.channels import SessionChannels
from backend.recording.schema import MODE_NAMES, slot_names
from backend.recording.writer import PlantRows

log = logging.getLogger("uvms.foxglove")
_CODE = {m: i for i, m in enumerate(MODE_NAMES)}


class FoxgloveLive:
    def __init__(self, host: str = "127.0.0.1", port: int = 8765) -> None:
        self.context = foxglove.Context()
        self.server = foxglove.start_server(
            name="uvms-console", host=host, port=port, context=self.context
        )
        self.port = self.server.port
        self.channels = SessionChannels(self.context)
        self.segment = -1
        self._base_ns = time.time_ns()
        self._plants: list[str] = []
        self._compare = False
        self._t_last = 0.0

    def on_segment(
        self, scenario: str, labels: Sequence[str], compare: bool, reason: str, meta: dict
    ) -> None:
        self.segment += 1
        base = time.time_ns()
        if self.segment:  # keep the time axis monotonic, as the store does
            base = max(base, self._base_ns + round(self._t_last * 1e9) + 1_000_000)
        self._base_ns, self._t_last = base, 0.0
        self._compare = compare
        self._plants = slot_names(list(labels), compare)

    def on_rows(self, plants: PlantRows) -> None:
        if self.segment < 0 or len(plants) != len(self._plants):
            self.on_segment("", [p[0] for p in plants], len(plants) > 1, "start", {})
        t = float(plants[0][2][0])
        self._t_last = t
        ns = self._base_ns + round(t * 1e9)
        self.channels.log_rows(
            self.segment,
            [ns] * len(plants),
            self._plants,
            [(_CODE[m["depth"]], _CODE[m["heading"]]) for _, m, _ in plants],
            [list(row) for _, _, row in plants],
        )

    def on_event(self, kind: str, sim_time: float, summary: str, data: dict | None = None):
        ev: dict[str, Any] = {"segment": max(self.segment, 0), "sim_time": sim_time,
                              "kind": kind, "summary": summary, "data": data or {}}  # fmt: skip
        self.channels.log_event(ev, self._base_ns + round(sim_time * 1e9))

    def on_command(self, event: dict[str, Any]) -> None:
        """An entry of the engine's event log, as the recorder stores it."""
        from backend.recording.service import describe

        kind, summary = describe(event)
        self.on_event(kind, event["sim_time"], summary, event)

    def stop(self) -> None:
        self.server.stop()
