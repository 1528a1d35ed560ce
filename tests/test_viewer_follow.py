"""'follow vehicle' is each 3D view client's own (issue 17.11): one client unticking it freezes
its view only; another client's checkbox, follow state and view (the shared /ned frame) keep
following the vehicle; ticking it again follows again; a client's state goes with it."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from waiting import wait_for
from websockets.sync.client import connect

from backend import viewer_guard
from backend.settings import Settings
from backend.view import ViewState
from backend.viewer import Viewer
from tests.test_viewer import plant


def _client(port: int):
    """A viser client as far as the server can tell: its protocol version, then its camera
    (viser counts a client connected at its first camera message)."""
    import msgspec

    ws = connect(f"ws://127.0.0.1:{port}/", origin=f"http://127.0.0.1:{port}",
                 subprotocols=[f"viser-v{viser.__version__}"], open_timeout=10)  # fmt: skip
    camera = {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0],
              "position": [6.0, 0.0, 2.0], "fov": 1.0, "near": 0.01, "far": 1000.0,
              "image_height": 300, "image_width": 400, "look_at": [0.0, 0.0, 0.0],
              "up_direction": [0.0, 0.0, 1.0]}  # fmt: skip
    ws.send(msgspec.msgpack.encode(camera))
    return ws


def _drain(ws) -> bytes:
    """Every message the server sent this client until it has been quiet for 0.5 s."""
    got = b""
    while True:
        try:
            msg = ws.recv(timeout=0.5)
        except TimeoutError:
            return got
        got += msg if isinstance(msg, bytes) else msg.encode()


def test_one_clients_follow_toggle_leaves_the_others_alone():
    viewer_guard.install(Settings().host_names(), ())  # no token asked of a bare Viewer
    v = Viewer("127.0.0.1", 0, lambda: None)
    v.start()
    a = b = None
    try:
        port = v.server.get_port()
        a = _client(port)
        wait_for(lambda: len(v.follow.boxes) == 1, timeout=30.0)
        b = _client(port)
        wait_for(lambda: len(v.follow.boxes) == 2, timeout=30.0)
        ida, idb = sorted(v.follow.boxes)  # connected in this order
        v.render_once(ViewState(1.0, (plant(pos=(3.0, -4.0, 10.0), depth_sp=10.0),)))
        shared = np.array(v.ned.position)
        _drain(a), _drain(b)

        v.follow.boxes[ida].value = False  # what client A's click does
        assert not v.follow.following(ida)
        assert v.follow.following(idb) and v.follow.boxes[idb].value is True
        np.testing.assert_allclose(v.follow.frozen_at(ida), shared)
        assert v.follow.frozen_at(idb) is None
        # A was sent its /ned frame (viser's messages are compressed); B was sent nothing
        assert _drain(a) != b""
        assert _drain(b) == b""

        v.render_once(ViewState(2.0, (plant(pos=(3.0, -4.0, 30.0), depth_sp=30.0),)))
        moved = np.array(v.ned.position)
        assert moved[2] - shared[2] == pytest.approx(20.0, abs=0.2)  # B follows
        np.testing.assert_allclose(v.follow.frozen_at(ida), shared)  # A's view stays put
        assert v.follow.following(idb)

        v.follow.boxes[ida].value = True
        assert v.follow.following(ida) and v.follow.frozen_at(ida) is None
        a.close()
        wait_for(lambda: ida not in v.follow.boxes, timeout=30.0)
        assert v.follow.following(idb)
    finally:
        for ws in (a, b):
            if ws is not None:
                ws.close()
        v.stop()
