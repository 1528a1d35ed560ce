"""The multiprocessing context of the web process's children (the physics process, export
jobs): "forkserver" with `backend.physics` preloaded, so each child forks from a server that has
already imported the simulation and starts in milliseconds; "spawn" where there is no
forkserver. Never "fork": the web process has threads.

This module imports nothing heavy, so that `uvms serve` can start the fork server
(`start_early`) before it imports the app: the server's imports (the whole simulation, a few
seconds) then run in their own process beside the web process's own imports, instead of after
them when the first child is started.
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any

PRELOAD = ["backend.physics"]
"""What the fork server imports once, for every child it forks."""
_CONTEXT: Any = None


def context() -> Any:
    """The one multiprocessing context of this process (created at the first call)."""
    global _CONTEXT
    if _CONTEXT is None:
        if "forkserver" in mp.get_all_start_methods():
            _CONTEXT = mp.get_context("forkserver")
            _CONTEXT.set_forkserver_preload(PRELOAD)
        else:  # pragma: no cover - not on Linux
            _CONTEXT = mp.get_context("spawn")
    return _CONTEXT


def start_early() -> None:
    """Start the fork server now, if the context has one (else nothing to do: a "spawn" child
    imports in its own start). What the first `Process.start()` would do, sooner: the server
    imports `PRELOAD` while the caller goes on."""
    if context().get_start_method() != "forkserver":  # pragma: no cover - not on Linux
        return
    from multiprocessing import forkserver

    forkserver.ensure_running()
