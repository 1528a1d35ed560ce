"""The 3D view's Host/Origin guard (`backend.viewer_guard`) patches a private viser module
(`viser.infra._infra.websockets`). viser is pinned in pyproject.toml to the versions this was
tested with; these fail when the installed viser is outside the pin or the patch no longer
takes on a plain viser server (not the console's `Viewer`)."""

from __future__ import annotations

import socket
import tomllib
import urllib.error
import urllib.request
from importlib.metadata import version
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]


def _pin() -> Requirement:
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    (spec,) = [Requirement(d) for d in deps["dependencies"] if Requirement(d).name == "viser"]
    return spec


def test_viser_is_pinned_below_the_next_minor_and_installed_within_it():
    pin = _pin()
    assert any(s.operator == "<" for s in pin.specifier), f"viser not pinned above: {pin}"
    assert version("viser") in pin.specifier, (version("viser"), str(pin))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_guard_takes_on_a_plain_viser_server():
    import viser
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    from backend import viewer_guard
    from backend.settings import Settings

    viewer_guard.install(Settings.from_env({}).host_names(), ())
    port = _free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        with pytest.raises(InvalidStatus) as exc:
            connect(f"ws://127.0.0.1:{port}", origin="http://evil.example",
                    subprotocols=["viser-v1"], open_timeout=10).close()  # fmt: skip
        assert exc.value.response.status_code == 403
        req = urllib.request.Request(f"http://127.0.0.1:{port}/", headers={"Host": "evil.example"})
        with pytest.raises(urllib.error.HTTPError) as http_exc:
            urllib.request.urlopen(req, timeout=10)
        assert http_exc.value.code == 421
    finally:
        server.stop()
