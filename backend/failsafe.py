"""The failsafe's actions, one list: what the physics process does when the pilot's heartbeat
stops (`backend.session.Session.failsafe`; docs/api.md "Command authority"): `warn` nothing
but an event, `hold` the measured depth and heading become the setpoints, `surface` depth 0."""

from __future__ import annotations

from typing import Literal

FailsafeAction = Literal["warn", "hold", "surface"]
DEFAULT_FAILSAFE_ACTION: FailsafeAction = "hold"
