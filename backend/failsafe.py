"""The pilot's failsafe: its actions (one list), its state as it crosses the process boundary,
and the watchdog that counts the pilot's heartbeat timeout down in sim time.

What the physics process does when the pilot's heartbeat stops (docs/api.md "Command
authority"): `warn` nothing but an event, `hold` the measured depth and heading become the
setpoints, `surface` depth 0. The `Session` (physics process) owns one `PilotWatchdog`; each
`messages.Report` carries its `FailsafeState` to the web process, which drops the pilot's
lease when it reads `engaged` for that lease's epoch.

Timing: `PilotWatchdog.spend` runs once per physics step (the physics process has no other
thread): the timeout counts down in seconds of wall time at the current time scale (a step
spends `dt / max(1, scale)`), so a change of scale or a reset of the sim clock between two
heartbeats neither fires it early nor postpones it; at "as fast as possible" only the web
process's wall-clock expiry acts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

FailsafeAction = Literal["warn", "hold", "surface"]
DEFAULT_FAILSAFE_ACTION: FailsafeAction = "hold"
FailsafeMode = Literal["off", "armed", "engaged"]


@dataclass(frozen=True, slots=True)
class FailsafeState:
    """The failsafe as the physics process last set it (`Session.failsafe`); its `as_dict`
    is the `failsafe` object of `GET /api/state` and of the authority messages."""

    state: FailsafeMode = "off"
    action: FailsafeAction | None = None
    epoch: int = 0  # the pilot's lease it watches
    renewed_at: float | None = None  # sim time of the last heartbeat, s
    at: float | None = None  # sim time it engaged, s
    reason: str | None = None  # why it engaged

    def engaged_for(self, epoch: int) -> bool:
        """It has engaged for the lease of `epoch`."""
        return self.state == "engaged" and self.epoch == epoch

    def as_dict(self) -> dict[str, Any]:
        """The JSON form."""
        return dataclasses.asdict(self)


class PilotWatchdog:
    """The countdown and the state (`FailsafeState`); the session applies the action."""

    def __init__(self) -> None:
        self.state = FailsafeState()
        self.left_s = math.inf  # what is left of the timeout, s of wall time at the scale

    def __copy__(self) -> PilotWatchdog:
        new = PilotWatchdog()
        new.state, new.left_s = self.state, self.left_s
        return new

    def arm(self, epoch: int, timeout_s: float | None, action: FailsafeAction, t: float) -> None:
        """(Re)arm for `timeout_s` from sim time `t`, or disarm (`timeout_s` None). A failsafe
        that has engaged for `epoch` stays engaged: a heartbeat already on its way does not
        undo it (the web process drops that lease when it reads the state, and a new lease has
        a new epoch)."""
        fs = self.state
        if fs.engaged_for(epoch):
            return
        if timeout_s is None:
            self.left_s = math.inf
            if fs.state == "armed":
                self.state = dataclasses.replace(fs, state="off")
            return
        self.left_s = float(timeout_s)
        self.state = FailsafeState("armed", action, epoch, renewed_at=t)

    def spend(self, dt: float, scale: float | None) -> bool:
        """One physics step of `dt` at time scale `scale` has passed: True when the timeout
        ran out (call `engage`)."""
        if self.left_s == math.inf:
            return False
        if scale is not None:  # as fast as possible: only the wall-clock expiry acts
            self.left_s -= dt / max(1.0, scale)
        return self.left_s <= 0.0

    def engage(self, t: float, reason: str) -> FailsafeAction | None:
        """Engage at sim time `t` if armed: the action to take once (None: nothing to do)."""
        self.left_s = math.inf
        fs = self.state
        if fs.state != "armed":
            return None
        self.state = dataclasses.replace(fs, state="engaged", at=t, reason=reason)
        return fs.action
