"""Telemetry fan-out: the web process's side of every websocket client of one engine.

Threads: the engine's output-receiver thread hands each `telemetry.Frame` to the asyncio loop
(`call_soon`, i.e. `call_soon_threadsafe`); everything else here runs on the loop thread: each
client (`Subscriber`) has a small queue that drops its oldest frames (a slow client never holds
the others or the physics process back, and every drop is counted), and text messages (status,
authority) go ahead of the next frame. `call_soon` from any thread is a no-op when no loop is
attached or the loop has closed (shutdown). The physics process builds frames only while
someone is subscribed: the first subscriber and the last one's leaving are told to the engine
(`on_subscribed`).
"""

from __future__ import annotations

import asyncio
from collections import deque
from collections.abc import Callable
from typing import Any

from backend.metrics import Metrics
from backend.telemetry import Frame, dumps
from backend.timing import Health

SUBSCRIBER_QUEUE = 8


class Subscriber:
    """One telemetry client: a bounded queue that drops its oldest frames (loop thread only)."""

    def __init__(self, every: int, encoding: str, on_drop: Callable[[], None]) -> None:
        self.every = max(1, every)
        self.encoding = encoding
        self.queue: deque[Frame] = deque(maxlen=SUBSCRIBER_QUEUE)
        self.notices: deque[str] = deque(maxlen=SUBSCRIBER_QUEUE)  # status/authority messages
        self.pending_state: dict[str, Any] | None = None
        self.dropped = 0
        self.sent = 0
        self._ready = asyncio.Event()
        self._on_drop = on_drop

    def offer(self, frame: Frame) -> None:
        if frame.state is not None:
            self.pending_state = frame.state
        if frame.seq % self.every:
            return
        if len(self.queue) == self.queue.maxlen:
            self.dropped += 1
            self._on_drop()
        self.queue.append(frame)
        self._ready.set()

    def notify(self, text: str) -> None:
        """Queue a text message (a status or authority frame) ahead of the next frame."""
        self.notices.append(text)
        self._ready.set()

    async def next(self) -> Frame | str:
        while not self.queue and not self.notices:
            self._ready.clear()
            await self._ready.wait()
        if self.notices:
            return self.notices.popleft()
        return self.queue.popleft()


class Fanout:
    """The subscribers, their drop count and the loop they are served on."""

    def __init__(
        self, metrics: Metrics, on_subscribed: Callable[[bool], None],
        cpu_web_pct: Callable[[], float],
    ) -> None:  # fmt: skip
        self.metrics = metrics
        self.subscribers: set[Subscriber] = set()
        self.dropped_frames = 0
        self.loop: asyncio.AbstractEventLoop | None = None
        self._on_subscribed = on_subscribed
        self._cpu_web_pct = cpu_web_pct

    def call_soon(self, fn: Callable[..., Any], *args: Any) -> None:
        """`fn(*args)` on the loop thread, soon (from any thread)."""
        loop = self.loop
        if loop is not None:
            try:
                loop.call_soon_threadsafe(fn, *args)
            except RuntimeError:  # loop closed during shutdown
                self.loop = None

    def subscribe(self, every: int, encoding: str) -> Subscriber:
        """A client that takes every `every`-th frame."""
        sub = Subscriber(every, encoding, self._count_drop)
        self.subscribers.add(sub)
        self.metrics.clients.set(len(self.subscribers))
        if len(self.subscribers) == 1:
            self._on_subscribed(True)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        if sub not in self.subscribers:
            return
        self.subscribers.discard(sub)
        self.metrics.clients.set(len(self.subscribers))
        if not self.subscribers:
            self._on_subscribed(False)

    def broadcast(self, message: dict[str, Any]) -> None:
        """A text message to every telemetry client (loop thread)."""
        text = dumps(message)
        for sub in list(self.subscribers):
            sub.notify(text)

    def web_health(self, health: Health) -> Health:
        """`health` with the web process's own numbers."""
        return health.with_web(
            round(self._cpu_web_pct(), 1), len(self.subscribers), self.dropped_frames
        )

    def publish(self, frame: Frame) -> None:
        """A frame (with the web process's health numbers) to every client (loop thread)."""
        frame.health = self.web_health(frame.health)
        self.metrics.frames.inc()
        for sub in list(self.subscribers):
            sub.offer(frame)

    def _count_drop(self) -> None:
        self.dropped_frames += 1
        self.metrics.dropped.inc()
