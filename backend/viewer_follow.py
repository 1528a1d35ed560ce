"""The 3D view's "follow vehicle" checkbox, one per viser client (issue 17.11: one checkbox for
the whole server let any client stop the view following for everyone).

The shared scene's `/ned` frame follows the vehicles (`backend.viewer.Viewer` moves it). A
client that unticks its checkbox gets a `/ned` frame of its own, scoped to its connection and
fixed where the shared one was at that moment: viser shows a client's own variant of a node
name instead of the shared one, for that client only, with the shared children under it, so its
view freezes for a free orbit while every other client's keeps following. Ticking it again
removes that frame (the shared one, where it is now, shows again). Each client gets its
checkbox when it connects (`ViserServer.on_client_connect`); its state goes with it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

LABEL = "follow vehicle"


class ClientFollow:
    """Per-client follow state of one viser server. `offset()`: where the shared `/ned` frame
    is now (viewer coordinates); `wxyz`: its fixed orientation."""

    def __init__(
        self,
        server: Any,
        folder: Any,
        order: float,
        offset: Callable[[], tuple[float, float, float]],
        wxyz: tuple[float, float, float, float],
    ) -> None:
        self._folder, self._order, self._offset, self._wxyz = folder, order, offset, wxyz
        self._lock = threading.Lock()
        self.boxes: dict[int, Any] = {}
        """Each connected client's checkbox, by client id."""
        self._frozen: dict[int, Any] = {}
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: Any) -> None:
        # the lock: a folder's context may not be entered from two threads at once
        with self._lock, self._folder:  # the shared folder, a checkbox of this client's in it
            box = client.gui.add_checkbox(LABEL, initial_value=True, order=self._order)
            self.boxes[client.client_id] = box

        @box.on_update
        def _(_event: Any) -> None:
            self.set(client, bool(box.value))

    def _disconnect(self, client: Any) -> None:
        with self._lock:
            self.boxes.pop(client.client_id, None)
            self._frozen.pop(client.client_id, None)  # gone with its connection

    def set(self, client: Any, on: bool) -> None:
        """Follow (the shared frame) or freeze (a frame of its own, where the shared one is)."""
        with self._lock:
            frozen = self._frozen.pop(client.client_id, None)
            if frozen is not None:
                frozen.remove()
            if not on:
                self._frozen[client.client_id] = client.scene.add_frame(
                    "/ned", show_axes=False, wxyz=self._wxyz, position=self._offset()
                )

    def following(self, client_id: int) -> bool:
        """Whether this client's view follows the vehicles (a client not seen yet: it will)."""
        with self._lock:
            return client_id not in self._frozen

    def frozen_at(self, client_id: int) -> tuple[float, float, float] | None:
        """Where this client's own `/ned` frame is (None: it follows)."""
        with self._lock:
            frame = self._frozen.get(client_id)
            return None if frame is None else tuple(float(v) for v in frame.position)
