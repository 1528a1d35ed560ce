"""The Foxglove live server (`uvms serve --foxglove-port N`, off by default): the live session on
the Foxglove WebSocket protocol (`backend.recording.foxglove_ws`: subprotocol `foxglove.sdk.v1`
or `foxglove.websocket.v1`), for a Foxglove or Lichtblick app to connect to, with the same
channels, schemas and messages as the MCAP export (`backend.recording.channels`). A connection
needs the viewer token or better (`?token=` or `Authorization: Bearer`) and passes the API's
Host and Origin rules (`backend.guard`): `/events` holds every command with its parameters.

Runs in the web process, fed like the recorder (`on_segment`, `on_rows`, `on_event`, and the
operator's markers); the SDK's server runs on its own threads. Log time = the wall time at which
each sample was taken (the rows' `wall_s`, as in the MCAP export), events and markers now: a
viewer's clock shows the live session at the wall clock's time, whatever sim time it is at.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterable, Sequence
from typing import Any

from backend.auth import Tokens, require
from backend.guard import refusal
from backend.recording.channels import SessionChannels
from backend.recording.foxglove_ws import Check, FoxgloveServer, token_of
from backend.recording.schema import MODE_BY_CODE, SIGNALS, slot_names
from backend.recording.writer import PlantRows
from backend.session import CommandError

log = logging.getLogger("uvms.foxglove")
_CODE = {m: i for i, m in enumerate(MODE_BY_CODE)}


class FoxgloveLive:
    """`check`: (headers, path) -> (status, why) to refuse a connection (`live_check`)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, check: Check | None = None):
        self.server = FoxgloveServer(host, port, check)
        self.port = self.server.port
        self.channels = SessionChannels(self.server)
        self.segment = -1
        self._plants: list[str] = []
        self._compare = False

    def on_segment(
        self, scenario: str, labels: Sequence[str], compare: bool, reason: str, meta: dict
    ) -> None:
        self.segment += 1
        self._compare = compare
        self._plants = slot_names(list(labels), compare)

    def on_rows(self, plants: PlantRows) -> None:
        if self.segment < 0 or len(plants) != len(self._plants):
            self.on_segment("", [p[0] for p in plants], len(plants) > 1, "start", {})
        n = len(SIGNALS)
        row0 = plants[0][2]
        # the sample's wall time when the feeder sent it (the physics process does), else now
        wall = row0[n] if len(row0) > n and math.isfinite(row0[n]) else time.time()
        ns = round(wall * 1e9)
        self.channels.log_rows(
            self.segment,
            [ns] * len(plants),
            self._plants,
            [(_CODE[m["depth"]], _CODE[m["heading"]]) for _, m, _ in plants],
            [list(row[:n]) for _, _, row in plants],
        )

    def on_event(self, kind: str, sim_time: float, summary: str, data: dict | None = None):
        ev: dict[str, Any] = {"segment": max(self.segment, 0), "sim_time": sim_time,
                              "kind": kind, "summary": summary, "data": data or {}}  # fmt: skip
        self.channels.log_event(ev, time.time_ns())

    def on_marker(self, note: str, sim_time: float) -> None:
        """An operator marker (`POST /api/recording/markers`): on /markers and /events."""
        self.on_event("marker", sim_time, note, {"note": note})

    def on_command(self, event: dict[str, Any]) -> None:
        """An entry of the engine's event log, as the recorder stores it."""
        from backend.recording.service import describe

        kind, summary = describe(event)
        self.on_event(kind, event["sim_time"], summary, event)

    def stop(self) -> None:
        self.server.stop()


def live_check(tokens: Tokens, hosts: Iterable[str], origins: Iterable[str]) -> Check:
    """The live server's handshake check: `backend.guard`'s Host and Origin rules for a
    websocket, then a token of at least the viewer's role (`backend.auth`)."""
    hosts_, origins_ = (
        frozenset(h.lower() for h in hosts),
        frozenset(o.lower().rstrip("/") for o in origins),
    )

    def check(headers: Any, path: str) -> tuple[int, str] | None:
        hosts, origin = headers.get_all("Host"), headers.get_all("Origin")
        if len(hosts) != 1 or len(origin) > 1:
            return 400, "host: one Host header and at most one Origin header, please"
        refused = refusal(hosts[0], origin[0] if origin else None, True, hosts_, origins_)
        if refused is not None:
            return refused[0], refused[2]
        try:
            require(tokens, token_of(headers, path), "viewer")
        except CommandError as exc:
            return exc.status, exc.message
        return None

    return check
