"""Command the console from a script with the same lease semantics as the dashboard.

    from backend.lease_client import Pilot

    with Pilot("http://127.0.0.1:8000", token, name="batch-run") as pilot:
        pilot.put("/api/setpoints", {"depth": 2.0})

`Pilot` takes the lease (`POST /api/lease`; `force=True` takes over explicitly), renews it from
a background thread every `heartbeat_s` (as the server says, the first at once), sends the token and
the lease with every request, and releases it on exit. If the lease is lost (taken over, or the
failsafe acted because the heartbeats stopped), the next command raises `LeaseLost`: the script
must take control again explicitly. Standard library only (urllib).
"""

from __future__ import annotations

import contextlib
import json
import threading
import urllib.error
import urllib.request
from typing import Any

LEASE_HEADER = "X-Lease"  # the request header that carries the lease id


class ApiError(Exception):
    """An error answer: its status and the one error body."""

    def __init__(self, status: int, body: dict[str, Any]) -> None:
        super().__init__(f"{status} {body.get('error')}: {body.get('message')}")
        self.status, self.body = status, body


class LeaseLost(ApiError):
    """The lease is no longer ours (taken over, or the failsafe acted)."""


class Pilot:
    def __init__(
        self, base_url: str, token: str, name: str = "script", force: bool = False,
        timeout_s: float = 5.0,
    ) -> None:  # fmt: skip
        self.base = base_url.rstrip("/")
        self.token, self.name, self.force, self.timeout_s = token, name, force, timeout_s
        self.lease: str | None = None
        self.lost: ApiError | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # requests ---------------------------------------------------------------------------
    def request(self, method: str, path: str, body: Any = None) -> Any:
        headers = {"Authorization": f"Bearer {self.token}"}
        if self.lease:
            headers[LEASE_HEADER] = self.lease
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        req = urllib.request.Request(self.base + path, data, headers, method=method)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                return json.loads(resp.read() or b"null")
        except urllib.error.HTTPError as exc:
            try:
                err = json.loads(exc.read())
            except ValueError:
                err = {"error": "http", "message": str(exc)}
            if exc.code == 409 and str(err.get("message", "")).startswith("lease:"):
                raise LeaseLost(exc.code, err) from None
            raise ApiError(exc.code, err) from None

    def get(self, path: str) -> Any:
        return self.request("GET", path)

    def put(self, path: str, body: Any) -> Any:
        return self._command("PUT", path, body)

    def post(self, path: str, body: Any = None) -> Any:
        return self._command("POST", path, body)

    def delete(self, path: str) -> Any:
        return self._command("DELETE", path)

    def _command(self, method: str, path: str, body: Any = None) -> Any:
        if self.lost is not None:
            raise LeaseLost(self.lost.status, self.lost.body)
        return self.request(method, path, body)

    # the lease --------------------------------------------------------------------------
    def take(self, force: bool | None = None) -> dict[str, Any]:
        """Take control (409 `ApiError` naming the holder unless `force`); start renewing."""
        self.stop_heartbeat()
        self.lease = None
        body = {"name": self.name, "force": self.force if force is None else force}
        taken = self.request("POST", "/api/lease", body)
        self.lease, self.lost = taken["lease"], None
        self._stop.clear()
        period = float(taken["heartbeat_s"])
        self._thread = threading.Thread(
            target=self._beat, args=(period,), name="uvms-lease", daemon=True
        )
        self._thread.start()
        return taken

    def _beat(self, period: float) -> None:
        first = True
        while first or not self._stop.wait(period):  # the first beat at once
            first = False
            try:
                self.request("POST", "/api/lease/heartbeat")
            except LeaseLost as exc:
                self.lost = exc
                return
            except (ApiError, OSError):
                continue  # a transient failure: the server's timeout decides

    def stop_heartbeat(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
            self._thread = None

    def release(self) -> None:
        self.stop_heartbeat()
        if self.lease and self.lost is None:
            with contextlib.suppress(ApiError):
                self.request("DELETE", "/api/lease")
        self.lease = None

    def __enter__(self) -> Pilot:
        self.take()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
