"""A Foxglove WebSocket protocol server (the subset the live session needs), with the console's
checks at the handshake: the viewer token or better, and `backend.guard`'s Host and Origin rules.

Why not foxglove-sdk's server: it accepts only the `foxglove.sdk.v1` subprotocol (older Foxglove
and Lichtblick builds ask for `foxglove.websocket.v1`, the same protocol under its earlier name,
and got 400), and it has no hook to check a token, Host or Origin: any web page the operator
opened could subscribe to `/events` (every command with its parameters).

Protocol (https://github.com/foxglove/ws-protocol, spec v1): on connect the server sends
`serverInfo` and `advertise` (every channel: id, topic, encoding, schemaName, schema,
schemaEncoding); a client sends `subscribe` {subscriptions: [{id, channelId}]} and
`unsubscribe` {subscriptionIds}; each message goes to each subscription of its channel as a
binary frame: opcode 0x01, subscription id (uint32 LE), log time (uint64 LE, ns), payload.
Channels created later are advertised to the clients connected.

Threads: the server runs an asyncio loop on its own thread; `log` may be called from any thread
and costs a set lookup when nobody subscribed to the channel. Each client has a queue of at most
`backlog` frames: a slow client loses the oldest data frames, never stalls the others or the
caller.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import json
import logging
import secrets
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

from websockets.asyncio.server import ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

log = logging.getLogger("uvms.foxglove")

# the same protocol under its current and its earlier name, the current one preferred
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
BACKLOG = 1024
_DATA = struct.Struct("<BIQ")  # opcode 1, subscription id, log time
# (connection headers, request path) -> (HTTP status, one line) to refuse, or None
Check = Callable[[Any, str], "tuple[int, str] | None"]


@dataclass(frozen=True, slots=True)
class Channel:
    id: int
    topic: str
    encoding: str
    schema_name: str
    schema: str
    schema_encoding: str

    def advertised(self) -> dict[str, Any]:
        return {"id": self.id, "topic": self.topic, "encoding": self.encoding,
                "schemaName": self.schema_name, "schema": self.schema,
                "schemaEncoding": self.schema_encoding}  # fmt: skip


@dataclass(eq=False)
class _Client:
    ws: ServerConnection
    backlog: int
    subs: dict[int, int] = field(default_factory=dict)  # subscription id -> channel id
    control: collections.deque = field(default_factory=collections.deque)  # never dropped
    data: collections.deque = field(init=False)
    ready: asyncio.Event = field(default_factory=asyncio.Event)

    def __post_init__(self) -> None:
        self.data = collections.deque(maxlen=self.backlog)  # full: the oldest is dropped

    def put(self, text: str) -> None:
        self.control.append(text)
        self.ready.set()

    def put_data(self, frame: bytes) -> None:
        self.data.append(frame)
        self.ready.set()


def token_of(headers: Any, path: str) -> str | None:
    """`?token=` of the request path, else `Authorization: Bearer`."""
    token = parse_qs(urlsplit(path).query).get("token", [None])[0]
    if token:
        return token
    auth = headers.get("Authorization") or ""
    return auth[7:].strip() if auth[:7].lower() == "bearer " else None


class FoxgloveServer:
    """Serve channels on `host:port` (0: any free port, `self.port` says which)."""

    def __init__(
        self,
        host: str,
        port: int,
        check: Check | None = None,
        name: str = "uvms-console",
        backlog: int = BACKLOG,
    ) -> None:
        self.name, self.check, self.backlog = name, check, backlog
        self.session_id = secrets.token_hex(8)
        self.channels: dict[int, Channel] = {}
        self._subscribed: dict[int, int] = {}  # channel id -> subscriptions, all clients
        self._clients: set[_Client] = set()
        self._lock = threading.Lock()  # channels
        self._loop = asyncio.new_event_loop()
        self._stopped = asyncio.Event()
        started: dict[str, Any] = {}
        ready = threading.Event()

        def run() -> None:
            asyncio.set_event_loop(self._loop)
            try:
                self._loop.run_until_complete(self._serve(host, port, started, ready))
            except BaseException as exc:  # reported to the constructor
                started["error"] = exc
                ready.set()

        self._thread = threading.Thread(target=run, name="uvms-foxglove", daemon=True)
        self._thread.start()
        ready.wait(30)
        if "error" in started:
            raise started["error"]
        self.port: int = started["port"]

    # any thread --------------------------------------------------------------------------
    def add_channel(
        self, topic: str, encoding: str, schema_name: str, schema: str, schema_encoding: str
    ) -> int:
        with self._lock:
            cid = len(self.channels) + 1
            ch = Channel(cid, topic, encoding, schema_name, schema, schema_encoding)
            self.channels[cid] = ch
        self._call(self._advertise, [ch])
        return cid

    def subscribed(self, cid: int) -> bool:
        return self._subscribed.get(cid, 0) > 0

    def log(self, items: list[tuple[int, bytes, int]]) -> None:
        """(channel id, payload, log time ns) each, to every subscription of its channel."""
        wanted = [it for it in items if self._subscribed.get(it[0], 0) > 0]
        if wanted:
            self._call(self._fan_out, wanted)

    def stop(self) -> None:
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stopped.set)
        self._thread.join(10)

    def _call(self, fn: Callable[..., None], arg: Any) -> None:
        with contextlib.suppress(RuntimeError):  # the loop is closed: the server stopped
            self._loop.call_soon_threadsafe(fn, arg)

    # the server's loop -------------------------------------------------------------------
    async def _serve(
        self, host: str, port: int, started: dict[str, Any], ready: threading.Event
    ) -> None:
        async with serve(
            self._handle, host, port, subprotocols=list(SUBPROTOCOLS),  # type: ignore[arg-type]
            process_request=self._process_request, compression=None, max_size=1 << 20,
            server_header=None,
        ) as server:  # fmt: skip
            started["port"] = next(iter(server.sockets)).getsockname()[1]
            ready.set()
            await self._stopped.wait()
        self._loop.stop()

    def _process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        if self.check is None:
            return None
        refused = self.check(request.headers, request.path)
        if refused is None:
            return None
        status, why = refused
        log.warning("foxglove: refused a connection: %s", why)
        return connection.respond(status, why + "\n")

    def _advertise(self, channels: list[Channel]) -> None:
        text = json.dumps({"op": "advertise", "channels": [c.advertised() for c in channels]})
        for client in self._clients:
            client.put(text)

    def _fan_out(self, items: list[tuple[int, bytes, int]]) -> None:
        for client in self._clients:
            if not client.subs:
                continue
            for sub_id, cid in client.subs.items():
                for item_cid, payload, ns in items:
                    if item_cid == cid:
                        client.put_data(_DATA.pack(1, sub_id, ns) + payload)

    async def _handle(self, ws: ServerConnection) -> None:
        client = _Client(ws, self.backlog)
        info = {"op": "serverInfo", "name": self.name, "capabilities": [],
                "supportedEncodings": [], "metadata": {}, "sessionId": self.session_id}  # fmt: skip
        client.put(json.dumps(info))
        with self._lock:
            channels = list(self.channels.values())
        if channels:
            client.put(json.dumps({"op": "advertise",
                                   "channels": [c.advertised() for c in channels]}))  # fmt: skip
        self._clients.add(client)
        sender = asyncio.create_task(self._send(client))
        try:
            async for message in ws:
                if isinstance(message, str):
                    self._on_text(client, message)
        except ConnectionClosed:
            pass
        finally:
            self._clients.discard(client)
            for cid in client.subs.values():
                self._subscribed[cid] -= 1
            client.subs.clear()
            sender.cancel()

    def _on_text(self, client: _Client, text: str) -> None:
        try:
            msg = json.loads(text)
            op = msg.get("op")
            if op == "subscribe":
                for sub in msg.get("subscriptions", []):
                    sub_id, cid = int(sub["id"]), int(sub["channelId"])
                    if cid in self.channels and sub_id not in client.subs:
                        client.subs[sub_id] = cid
                        self._subscribed[cid] = self._subscribed.get(cid, 0) + 1
            elif op == "unsubscribe":
                for sub_id in msg.get("subscriptionIds", []):
                    cid = client.subs.pop(int(sub_id), None)
                    if cid is not None:
                        self._subscribed[cid] -= 1
        except (ValueError, TypeError, KeyError, AttributeError):
            why = "not a message of the protocol's subset"
            client.put(json.dumps({"op": "status", "level": 1, "message": why}))

    @staticmethod
    async def _send(client: _Client) -> None:
        try:
            while True:
                await client.ready.wait()
                client.ready.clear()
                while client.control or client.data:
                    q = client.control or client.data
                    await client.ws.send(q.popleft())
        except ConnectionClosed:
            pass
