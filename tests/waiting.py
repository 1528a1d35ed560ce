"""Shared by the tests that wait on a live server or process: polling for a condition, and the
Host/Origin checks every viser server of the console must pass (`backend.viewer_guard`)."""

from __future__ import annotations

import time
import urllib.error
import urllib.request
from collections.abc import Callable
from typing import TypeVar

import pytest

T = TypeVar("T")


def wait_for(pred: Callable[[], T], timeout: float = 20.0, every: float = 0.02) -> T:
    """`pred()`'s first truthy value, polled every `every` s; fails after `timeout` s."""
    end = time.monotonic() + timeout
    while not (value := pred()):
        assert time.monotonic() < end, "condition not reached in time"
        time.sleep(every)
    return value


def assert_viser_guarded(port: int) -> None:
    """A viser server on `port`: a foreign Origin on its websocket is 403, a foreign Host on its
    page 421, and its own origin connects."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    url = f"ws://127.0.0.1:{port}"
    with pytest.raises(InvalidStatus) as exc:
        connect(url, origin="http://evil.example", subprotocols=["viser-v1"]).close()
    assert exc.value.response.status_code == 403
    req = urllib.request.Request(f"http://127.0.0.1:{port}/", headers={"Host": "evil.example"})
    with pytest.raises(urllib.error.HTTPError) as http_exc:
        urllib.request.urlopen(req, timeout=5)
    assert http_exc.value.code == 421
    connect(
        url, origin=f"http://127.0.0.1:{port}", subprotocols=["viser-v1"], open_timeout=5
    ).close()
