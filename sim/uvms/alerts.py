"""Loss-of-control alerts of one plant: depth error, heading error, pitch and roll beyond
thresholds, and the hull above the surface, each raised and cleared with hysteresis.

An alert is raised when its quantity has been beyond its limit for `raise_after` seconds and
cleared when it has been back below `clear_fraction` × limit for `clear_after` seconds, so noise
around a limit does not make it flicker. The monitor sees what the console operator sees: the
controller's depth estimate and the measured heading, pitch and roll; "surfaced" is the plant's
true hull above the surface, (1 − s) h with s the hull's submerged fraction and h its height
(plant.py, "Free surface"): any of the hull out of the water, not only the CB (a broach at
0.3 m puts 60 % of the hull out while the CB stays under).

Thresholds come from the scenario's `[alerts]` section (defaults in `AlertThresholds`) and can be
changed while running (`set_thresholds`). Units: m, deg, s.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from sim.control.ops import FLOAT_OPS, Ops
from sim.schema import NonNegative, Strict, unit

ALERTS: tuple[str, ...] = ("depth", "heading", "pitch", "roll", "surfaced")
"""Alert names, in the order of the telemetry channels `alert_<name>`."""

Limit = Annotated[float, Field(gt=0, le=1000)]


class AlertThresholds(Strict):
    """Limits (m, deg) and hysteresis timing (s) of the loss-of-control alerts; the scenario's
    `[alerts]` section and the REST body `PUT /api/alerts` use these fields."""

    depth_error_m: Limit = Field(
        0.5,
        title="depth error",
        description="|depth error| limit, m",
        json_schema_extra=unit("m"),
    )
    heading_error_deg: Limit = Field(
        15.0,
        title="heading error",
        description="|heading error| limit, deg",
        json_schema_extra=unit("deg"),
    )
    pitch_deg: Limit = Field(
        30.0, title="pitch", description="|pitch| limit, deg", json_schema_extra=unit("deg")
    )
    roll_deg: Limit = Field(
        20.0, title="roll", description="|roll| limit, deg", json_schema_extra=unit("deg")
    )
    surfaced_m: Annotated[float, Field(ge=0, le=10)] = Field(
        0.0,
        title="hull out of the water",
        description="raised while more than this height of the hull is above the surface "
        "(0: any of it), m",
        json_schema_extra=unit("m"),
    )
    raise_after_s: Annotated[NonNegative, Field(le=60)] = Field(
        0.5,
        title="raise after",
        description="beyond a limit this long raises its alert, s",
        json_schema_extra=unit("s"),
    )
    clear_after_s: Annotated[NonNegative, Field(le=600)] = Field(
        2.0,
        title="clear after",
        description="back under the clear level this long clears it, s",
        json_schema_extra=unit("s"),
    )
    clear_fraction: Annotated[float, Field(gt=0, le=1)] = Field(
        0.8,
        title="clear level",
        description="cleared below this fraction of the limit",
        json_schema_extra=unit("1"),
    )


class _Hysteresis:
    """One alert: raised after `raise_after` s beyond the limit, cleared after `clear_after` s
    below clear_fraction × limit. With `ops` = ARRAY_OPS its state and inputs are arrays over
    runs in lockstep (sim/uvms/lockstep.py), the same rule elementwise."""

    def __init__(self) -> None:
        self.active = False
        self._timer = 0.0

    def update(
        self, excess: bool, recovered: bool, raise_after: float, clear_after: float, dt: float,
        ops: Ops = FLOAT_OPS,
    ) -> bool:  # fmt: skip
        # the timer runs while the alert's condition holds (beyond the limit while cleared,
        # back under the clear level while raised) and flips the alert at its time
        holds = ops.where(self.active, recovered, excess)
        self._timer = ops.where(holds, self._timer + dt, 0.0)
        after = ops.where(self.active, clear_after - 1e-12, raise_after - 1e-12)
        flip = holds & (self._timer >= after)
        self.active = self.active ^ flip
        self._timer = ops.where(flip, 0.0, self._timer)
        return self.active


class LossOfControlMonitor:
    """The alerts of one plant; `update` once per control step. `ops`: FLOAT_OPS; the lockstep
    (sim/uvms/lockstep.py) runs one with ARRAY_OPS on the runs' states and thresholds."""

    def __init__(self, thresholds: AlertThresholds | None = None) -> None:
        self.thresholds = thresholds if thresholds is not None else AlertThresholds()
        self._states = {name: _Hysteresis() for name in ALERTS}
        self.ops = FLOAT_OPS

    def set_thresholds(self, thresholds: AlertThresholds) -> None:
        """New limits; the raised/cleared states carry over (and move on at the next update)."""
        self.thresholds = thresholds

    @property
    def active(self) -> list[str]:
        """Names of the raised alerts."""
        return [name for name, s in self._states.items() if s.active]

    def flags(self) -> list[float]:
        """1.0/0.0 per alert, in ALERTS order (telemetry channels alert_<name>)."""
        return [1.0 if self._states[name].active else 0.0 for name in ALERTS]

    def update(
        self,
        dt: float,
        depth_error_m: float,
        heading_error_deg: float,
        pitch_deg: float,
        roll_deg: float,
        hull_out_m: float,
    ) -> list[str]:
        """Advance by dt (s) with the current errors and attitude and the height of hull above
        the surface (m, 0 when submerged); returns the raised alerts."""
        self.advance(dt, depth_error_m, heading_error_deg, pitch_deg, roll_deg, hull_out_m)
        return self.active

    def advance(
        self, dt: float, depth_error_m: float, heading_error_deg: float, pitch_deg: float,
        roll_deg: float, hull_out_m: float,
    ) -> None:  # fmt: skip
        """`update` without its answer (the states of runs in lockstep are arrays)."""
        th, ops = self.thresholds, self.ops
        f = th.clear_fraction
        values = {
            "depth": (abs(depth_error_m), th.depth_error_m),
            "heading": (abs(heading_error_deg), th.heading_error_deg),
            "pitch": (abs(pitch_deg), th.pitch_deg),
            "roll": (abs(roll_deg), th.roll_deg),
        }
        for name, (x, lim) in values.items():
            self._states[name].update(
                x > lim, x < f * lim, th.raise_after_s, th.clear_after_s, dt, ops
            )
        # surfaced: more than surfaced_m of hull out; recovered once no more than that is
        self._states["surfaced"].update(
            hull_out_m > th.surfaced_m,
            hull_out_m <= th.surfaced_m,
            th.raise_after_s,
            th.clear_after_s,
            dt,
            ops,
        )
