"""How controller modes look, on the page and in the 3D view alike: one colour and one display
label per plant mode of `sim.control.channel.PLANT_MODES` (the channel laws and the policy).
The page gets them generated (`frontend/src/generated/signals.ts`, `uvms generate`); the 3D
view reads them here."""

from __future__ import annotations

from sim.control.channel import PLANT_MODES

MODE_COLORS: dict[str, str] = {
    "pid": "#3ddc84", "asmc": "#ff9f1c", "ndo-asmc": "#4da3ff", "policy": "#d77bff",
}  # fmt: skip
"""Colour per controller mode (CSS hex): green, orange, blue, violet."""
MODE_LABELS: dict[str, str] = {
    "pid": "PID", "asmc": "ASMC", "ndo-asmc": "NDO-ASMC", "policy": "Policy",
}  # fmt: skip
"""Display label per controller mode."""
assert set(MODE_COLORS) == set(MODE_LABELS) == set(PLANT_MODES), "display: a mode without a look"


def rgb(color: str) -> tuple[int, int, int]:
    """(r, g, b) 0-255 of a CSS hex colour `#rrggbb`."""
    return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))
