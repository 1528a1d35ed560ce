"""A Python client of the console for scripted experiments: REST and the telemetry websocket of
docs/api.md, typed, with errors that carry what the server said.

    from backend.client import Console
    c = Console("http://127.0.0.1:8000")
    c.load_scenario("pool-depth"); c.pause()
    c.set_controller("depth", "ndo-asmc")
    c.add_disturbance("time_function", expression="5*sin(0.1*t) + 6*cos(0.3*t)", axis="Z",
                      t_on=2, t_off=22)
    c.set_time_scale(None); c.start()
    tel = c.telemetry(until_sim_time=25.0)        # numpy arrays, one row per frame
    with c.stream() as live:                      # telemetry in the background while commanding
        c.set_setpoints(depth=2.0); c.run_for(3.0)
        print(live.value("depth_m")); tel2 = live.snapshot()
    c.run_for(5.0)                               # 5 s of sim time, then paused
    # waiting for a sim time while paused raises ConsoleError 409 "paused" at once
    err = tel["depth_error_m"][:, 0]             # plant 0
    c.marker("after the burst")                  # recordings: see docs/recording.md

Uses only the standard library for HTTP and `websockets` (installed with uvicorn[standard]).
Times are sim seconds unless named `wall`; units as in the channel names.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from backend.lease_client import LEASE_HEADER, ApiError, Pilot
from backend.telemetry import decode_binary

Channel = Literal["depth", "heading"]
Mode = Literal["pid", "asmc", "ndo-asmc"]
ExportFormat = Literal["csv", "events", "parquet", "mcap", "mat"]


class ConsoleError(Exception):
    """A request the server refused (or could not be reached): status, error code, message."""

    def __init__(self, method: str, path: str, status: int, error: str, message: str) -> None:
        super().__init__(f"{method} {path}: {status} {error}: {message}")
        self.method, self.path = method, path
        self.status, self.error, self.message = status, error, message


@dataclass
class Telemetry:
    """Frames received over the websocket: `values[frame, plant, channel]`."""

    channels: list[str]
    plants: list[str]
    seq: np.ndarray
    sim_time: np.ndarray
    wall_time: np.ndarray
    values: np.ndarray
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._index = {c: i for i, c in enumerate(self.channels)}

    def __len__(self) -> int:
        return len(self.sim_time)

    def __getitem__(self, channel: str) -> np.ndarray:
        """One channel of every plant: shape (frames, plants)."""
        try:
            return self.values[:, :, self._index[channel]]
        except KeyError:
            raise KeyError(f"no channel {channel!r}; have {self.channels}") from None

    def plant(self, label: str) -> dict[str, np.ndarray]:
        """Every channel of one plant by its label (e.g. `ndo-asmc`)."""
        try:
            i = self.plants.index(label)
        except ValueError:
            raise KeyError(f"no plant {label!r}; have {self.plants}") from None
        return {c: self.values[:, i, j] for c, j in self._index.items()}

    def window(self, t_from: float, t_to: float) -> Telemetry:
        """The frames with t_from <= sim_time <= t_to."""
        keep = (self.sim_time >= t_from) & (self.sim_time <= t_to)
        return Telemetry(self.channels, self.plants, self.seq[keep], self.sim_time[keep],
                         self.wall_time[keep], self.values[keep])  # fmt: skip


class Console:
    """One console server. Every method is one REST call unless its docstring says more."""

    def __init__(
        self,
        url: str = "http://127.0.0.1:8000",
        timeout: float = 30.0,
        token: str | None = None,
        name: str = "script",
    ) -> None:
        """`token`: the role's token (`uvms serve` prints them; default `UVMS_TOKEN` from the
        environment). Commands need the pilot's lease: `take_control()` (or `with Console(...)
        as c:`) takes it and renews it in the background, as the dashboard does."""
        self.url = url.rstrip("/")
        self.timeout = timeout
        self.token = token if token is not None else os.environ.get("UVMS_TOKEN")
        self.name = name
        self._pilot: Pilot | None = None

    # command authority ---------------------------------------------------------------------
    def take_control(self, force: bool = False) -> dict[str, Any]:
        """Take the lease (`force`: take it over from another pilot, explicitly) and renew it
        every `heartbeat_s` from a background thread (`backend.lease_client.Pilot`)."""
        if not self.token:
            raise ConsoleError("POST", "/api/lease", 401, "unauthorized", "no token given")
        self.release_control()
        pilot = Pilot(self.url, self.token, self.name, force, self.timeout)
        try:
            taken = pilot.take()
        except ApiError as exc:
            raise ConsoleError(
                "POST", "/api/lease", exc.status, exc.body.get("error", "error"),
                str(exc.body.get("message")),
            ) from None  # fmt: skip
        self._pilot = pilot
        return taken

    def release_control(self) -> None:
        """Give the lease back (no failsafe)."""
        if self._pilot is not None:
            self._pilot.release()
            self._pilot = None

    def __enter__(self) -> Console:
        self.take_control()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release_control()

    # transport ---------------------------------------------------------------------------
    def request(
        self, method: str, path: str, body: Any = None, query: dict[str, Any] | None = None
    ) -> Any:
        """JSON in, JSON out; a `ConsoleError` with the server's message on any 4xx/5xx."""
        data = None if body is None else json.dumps(body, allow_nan=False).encode()
        raw = self._raw(method, path, data, query, {"Content-Type": "application/json"})
        return json.loads(raw) if raw else None

    def _raw(
        self,
        method: str,
        path: str,
        data: bytes | None = None,
        query: dict[str, Any] | None = None,
        headers: dict[str, str] | None = None,
        sink: Any = None,
    ) -> bytes:
        """The response body (or, with `sink`, streamed into that file object; b"")."""
        q = {k: v for k, v in (query or {}).items() if v is not None}
        url = self.url + path + (("?" + urllib.parse.urlencode(q)) if q else "")
        req = urllib.request.Request(url, data=data, method=method, headers=self._auth(headers))
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                if sink is None:
                    return resp.read()
                shutil.copyfileobj(resp, sink, 1 << 20)
                return b""
        except urllib.error.HTTPError as exc:
            text = exc.read().decode("utf-8", "replace")
            try:
                body = json.loads(text)
                error = body.get("error", "error")
                message = body.get("message") or str(body.get("detail", text))
            except (ValueError, AttributeError):
                error, message = "error", text[:300] or exc.reason
            raise ConsoleError(method, path, exc.code, error, message) from None
        except (urllib.error.URLError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise ConsoleError(method, path, 0, "unreachable", f"{self.url}: {reason}") from None

    def _auth(self, headers: dict[str, str] | None = None) -> dict[str, str]:
        """`headers` plus the token and, while this console holds it, the lease."""
        out = dict(headers or {})
        if self.token:
            out["Authorization"] = f"Bearer {self.token}"
        if self._pilot is not None and self._pilot.lease:
            out[LEASE_HEADER] = self._pilot.lease
        return out

    # session -----------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        return self.request("GET", "/api/state")

    def health(self) -> dict[str, Any]:
        return self.request("GET", "/healthz")

    def start(self) -> dict:
        return self.request("POST", "/api/start")

    def pause(self) -> dict:
        return self.request("POST", "/api/pause")

    def reset(self) -> dict:
        return self.request("POST", "/api/reset")

    def step(self, steps: int = 1) -> dict:
        return self.request("POST", "/api/step", {"steps": steps})

    def set_time_scale(self, scale: float | None) -> dict:
        """Real-time factor 0.1..100, or None for as fast as possible."""
        return self.request("PUT", "/api/time-scale", {"scale": scale})

    def scenarios(self) -> dict:
        return self.request("GET", "/api/scenarios")

    def load_scenario(self, name: str) -> dict:
        return self.request("POST", "/api/scenarios/load", {"name": name})

    def set_compare(self, enabled: bool) -> dict:
        return self.request("PUT", "/api/compare", {"enabled": enabled})

    def events(self, since: int = 0) -> dict:
        return self.request("GET", "/api/events", query={"since": since})

    # control -----------------------------------------------------------------------------
    def setpoints(self) -> dict:
        return self.request("GET", "/api/setpoints")

    def set_setpoints(
        self,
        depth: float | None = None,
        heading_deg: float | None = None,
        surge: float | None = None,
    ) -> dict:
        body = {k: v for k, v in (("depth", depth), ("heading_deg", heading_deg),
                                  ("surge", surge)) if v is not None}  # fmt: skip
        return self.request("PUT", "/api/setpoints", body)

    def controllers(self) -> dict:
        return self.request("GET", "/api/controllers")

    def set_controller(self, channel: Channel, mode: Mode) -> dict:
        return self.request("PUT", f"/api/controllers/{channel}", {"mode": mode})

    def set_gains(self, channel: Channel, **gains: float) -> dict:
        """Any subset of the channel's gains (`lambda` may be passed as `lam`)."""
        if "lam" in gains:
            gains["lambda"] = gains.pop("lam")
        return self.request("PUT", f"/api/controllers/{channel}/gains", gains)

    def disturbances(self) -> list[dict]:
        return self.request("GET", "/api/disturbances")["disturbances"]

    def add_disturbance(self, kind: str, **spec: Any) -> str:
        """Add a disturbance (fields per kind in docs/api.md; t_on/t_off from now); its id."""
        return self.request("POST", "/api/disturbances", {"kind": kind, **spec})["result"]["id"]

    def remove_disturbance(self, id_: str) -> dict:
        return self.request("DELETE", f"/api/disturbances/{urllib.parse.quote(id_)}")

    def clear_disturbances(self) -> dict:
        return self.request("DELETE", "/api/disturbances")

    def set_arm(self, joints_deg: list[float] | None = None, preset: str | None = None) -> dict:
        if preset is not None:
            return self.request("POST", "/api/arm/preset", {"name": preset})
        return self.request("PUT", "/api/arm", {"joints_deg": list(joints_deg or [])})

    # time --------------------------------------------------------------------------------
    def wait_sim_time(self, t: float, timeout: float = 120.0, poll_s: float = 0.05) -> float:
        """Block until the session's sim time reaches `t` (it must be running); the sim time."""
        end = time.monotonic() + timeout
        while True:
            now = self.request("GET", "/healthz")["sim_time"]
            if now >= t:
                return now
            if time.monotonic() > end:
                raise TimeoutError(f"sim time {now:.3f} s after {timeout} s; waited for {t} s")
            time.sleep(poll_s)

    def run_for(self, seconds: float, timeout: float = 300.0) -> float:
        """Run `seconds` of sim time from now (at the session's time scale) and pause; the sim
        time reached."""
        if not (seconds > 0 and math.isfinite(seconds)):
            raise ValueError(f"seconds: {seconds!r} is not a positive number")
        target = float(self.state()["sim_time"]) + seconds
        self.start()
        try:
            self.wait_sim_time(target, timeout=timeout)
        finally:
            self.pause()
        return float(self.state()["sim_time"])

    def _running_towards(self, t: float) -> None:
        """A `ConsoleError` (409 `paused`) if the session is paused short of sim time `t`:
        waiting for it would only time out."""
        st = self.state()
        if not st["running"] and st["sim_time"] < t:
            raise ConsoleError(
                "GET", "/ws/telemetry", 409, "paused",
                f"the session is paused at sim time {st['sim_time']:.3f} s, short of {t:g} s: "
                "start() it (or run_for) first",
            )  # fmt: skip

    # telemetry ---------------------------------------------------------------------------
    def telemetry(
        self,
        seconds: float | None = None,
        until_sim_time: float | None = None,
        rate: float | None = None,
        timeout: float = 300.0,
    ) -> Telemetry:
        """Frames from the websocket (binary encoding) for `seconds` of wall time or until a
        frame at `until_sim_time`, as numpy arrays. The session must be running to get there."""
        from websockets.sync.client import connect

        if seconds is None and until_sim_time is None:
            raise ValueError("give seconds or until_sim_time")
        if until_sim_time is not None:
            self._running_towards(until_sim_time)
        ws_url = "ws" + self.url.removeprefix("http") + "/ws/telemetry?encoding=binary"
        if rate is not None:
            ws_url += f"&rate={rate:g}"
        end = time.monotonic() + (seconds if seconds is not None else timeout)
        frames: list[dict[str, Any]] = []
        plants: list[str] = []
        auth = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        with connect(
            ws_url, open_timeout=self.timeout, max_size=None, additional_headers=auth
        ) as ws:
            hello = json.loads(ws.recv(timeout=self.timeout))
            if hello.get("type") != "hello":
                raise ConsoleError("GET", "/ws/telemetry", 0, "error", hello.get("message", ""))
            channels = list(hello["channels"])
            while time.monotonic() < end:
                try:
                    msg = ws.recv(timeout=max(0.01, end - time.monotonic()))
                except TimeoutError:
                    break
                if isinstance(msg, str):
                    body = json.loads(msg)
                    if body.get("type") == "state":
                        plants = list(body["plants"])
                    continue
                frame = decode_binary(msg)
                frames.append(frame)
                if until_sim_time is not None and frame["sim_time"] >= until_sim_time:
                    break
                if until_sim_time is not None and not frame["running"]:
                    self._running_towards(until_sim_time)  # paused meanwhile: say so
            else:
                if until_sim_time is not None and seconds is None:
                    raise TimeoutError(f"no frame at sim time {until_sim_time} s in {timeout} s")
        return _assemble(channels, plants, frames)

    def stream(self, rate: float | None = None, max_frames: int | None = None) -> TelemetryStream:
        """Telemetry in the background: a thread reads the websocket (binary encoding) into a
        buffer while the script goes on commanding; `latest()`, `snapshot()` and `stop()` (or
        leaving the ``with`` block) give what arrived. `max_frames`: keep only the newest that
        many (None: all)."""
        return TelemetryStream(self, rate, max_frames)

    # recordings (docs/recording.md) -------------------------------------------------------
    def recording(self) -> dict:
        """Whether the server records, and the session being recorded."""
        return self.request("GET", "/api/recording")

    def set_recording(self, enabled: bool, name: str | None = None) -> dict:
        body: dict[str, Any] = {"enabled": enabled}
        if name is not None:
            body["name"] = name
        return self.request("PUT", "/api/recording", body)

    def marker(self, note: str = "") -> dict:
        """Drop a marker with a note at the current sim time of the recorded session."""
        return self.request("POST", "/api/recording/markers", {"note": note})

    def sessions(self, **filters: Any) -> list[dict]:
        """Recorded sessions, newest first; filters: since, until (Unix s), scenario,
        controller."""
        return self.request("GET", "/api/sessions", query=filters)["sessions"]

    def replay(
        self,
        session: str = "latest",
        speed: float = 1.0,
        rate: float | None = None,
        t_from: float | None = None,
        t_to: float | None = None,
        segment: int | None = None,
    ) -> Iterator[dict[str, Any]]:
        """A recorded session's messages (hello, telemetry frames, events, end) as the server
        paces them at `speed` (0.1-10)."""
        q = {"speed": speed, "rate": rate, "from": t_from, "to": t_to, "segment": segment}
        q = {k: v for k, v in q.items() if v is not None}
        url = f"{self.url}/api/sessions/{urllib.parse.quote(session)}/replay?"
        try:
            req = urllib.request.Request(url + urllib.parse.urlencode(q), headers=self._auth())
            resp = urllib.request.urlopen(req, timeout=self.timeout)
        except urllib.error.HTTPError:
            self.request("GET", f"/api/sessions/{urllib.parse.quote(session)}/replay", query=q)
            raise  # pragma: no cover - the request above raised the server's message
        with resp:
            for line in resp:
                if line.strip():
                    yield json.loads(line)

    def export(
        self,
        session: str,
        fmt: ExportFormat,
        path: str | Path,
        t_from: float | None = None,
        t_to: float | None = None,
        segment: int | None = None,
    ) -> Path:
        """Download an export of a recorded session (an id or `latest`) to `path`."""
        q = {"format": fmt, "from": t_from, "to": t_to, "segment": segment}
        path = Path(path)
        tmp = path.with_name(path.name + ".part")
        try:
            with open(tmp, "wb") as f:
                url = f"/api/sessions/{urllib.parse.quote(session)}/export"
                self._raw("GET", url, None, q, sink=f)
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
        return path


def _assemble(channels: list[str], plants: list[str], frames: list[dict[str, Any]]) -> Telemetry:
    """Decoded frames as a `Telemetry` (frames of another plant count, compare toggled, are
    dropped)."""
    n_plants = max((f["values"].shape[0] for f in frames), default=len(plants) or 1)
    keep = [f for f in frames if f["values"].shape[0] == n_plants]
    values = np.stack([f["values"] for f in keep]) if keep else np.empty((0, n_plants, 0))
    return Telemetry(
        channels,
        plants if len(plants) == n_plants else [f"plant{i}" for i in range(n_plants)],
        np.array([f["seq"] for f in keep], dtype=np.int64),
        np.array([f["sim_time"] for f in keep]),
        np.array([f["wall_time"] for f in keep]),
        values,
    )


class TelemetryStream:
    """Telemetry read by a daemon thread while the script commands (`Console.stream`).

    The thread connects at construction (the hello is awaited, so channels are known and a bad
    token fails here), then appends each decoded frame to a buffer under a lock. `latest()` is
    the newest frame (or None), `snapshot()` everything so far as `Telemetry`, `stop()` closes
    the socket, joins the thread and returns the snapshot. An error in the thread (the server
    went away) is raised by the next `latest`/`snapshot`/`stop`.
    """

    def __init__(self, console: Console, rate: float | None, max_frames: int | None) -> None:
        import threading
        from collections import deque

        from websockets.sync.client import connect

        if max_frames is not None and max_frames < 1:
            raise ValueError(f"max_frames must be >= 1, got {max_frames!r}")
        ws_url = "ws" + console.url.removeprefix("http") + "/ws/telemetry?encoding=binary"
        if rate is not None:
            ws_url += f"&rate={rate:g}"
        auth = {"Authorization": f"Bearer {console.token}"} if console.token else {}
        self._ws = connect(
            ws_url, open_timeout=console.timeout, max_size=None, additional_headers=auth
        )
        hello = json.loads(self._ws.recv(timeout=console.timeout))
        if hello.get("type") != "hello":
            self._ws.close()
            raise ConsoleError("GET", "/ws/telemetry", 0, "error", hello.get("message", ""))
        self.channels: list[str] = list(hello["channels"])
        self.plants: list[str] = []
        self._frames: deque[dict[str, Any]] = deque(maxlen=max_frames)
        self._lock = threading.Lock()
        self._error: BaseException | None = None
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._read, name="uvms-telemetry", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for msg in self._ws:
                if isinstance(msg, str):
                    body = json.loads(msg)
                    if body.get("type") == "state":
                        with self._lock:
                            self.plants = list(body["plants"])
                    continue
                frame = decode_binary(msg)
                with self._lock:
                    self._frames.append(frame)
        except Exception as e:  # the socket closed or a frame did not decode: the script's
            if not self._stopping.is_set():  # next call raises it (not a stop())
                self._error = e

    def _check(self) -> None:
        if self._error is not None:
            raise ConsoleError(
                "GET", "/ws/telemetry", 0, "error", f"telemetry stream ended: {self._error}"
            )

    def __len__(self) -> int:
        with self._lock:
            return len(self._frames)

    def latest(self) -> dict[str, Any] | None:
        """The newest frame (seq, sim_time, wall_time, running, values (plants x channels)),
        or None before the first."""
        self._check()
        with self._lock:
            return self._frames[-1] if self._frames else None

    def value(self, channel: str, plant: int = 0) -> float:
        """The newest frame's value of one channel (NaN before the first frame)."""
        f = self.latest()
        return math.nan if f is None else float(f["values"][plant, self.channels.index(channel)])

    def snapshot(self) -> Telemetry:
        """Every frame received so far (or the newest `max_frames`)."""
        self._check()
        with self._lock:
            frames, plants = list(self._frames), list(self.plants)
        return _assemble(self.channels, plants, frames)

    def stop(self) -> Telemetry:
        """Close the socket, end the thread; what arrived."""
        self._stopping.set()
        self._ws.close()
        self._thread.join(timeout=10.0)
        with self._lock:
            frames, plants = list(self._frames), list(self.plants)
        return _assemble(self.channels, plants, frames)

    def __enter__(self) -> TelemetryStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
