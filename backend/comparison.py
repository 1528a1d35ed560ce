"""Compare mode's score: running RMS and peak of each plant's depth and heading tracking error,
since compare began and since the last disturbance began to act.

One implementation for every plant: `Comparison.update` reads each plant's errors the way its
recording does (`depth_error_m` = z − z_ref, `heading_error_deg` = wrap(ψ − ψ_ref)), at the
control rate, in the physics process (`backend.session.Session.step`), so the figures cover
every control tick, not the telemetry frames a page happened to receive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from sim.angles import wrap_angle
from sim.uvms.simulation import DEG, UVMSSimulation


def tracking_errors(sim: UVMSSimulation) -> tuple[float, float]:
    """(depth error m, heading error deg) of a plant now, against its reference trajectory."""
    hover, plant = sim.hover, sim.plant
    depth = float(plant.q[2]) - float(hover.depth_ref.x0)
    heading = wrap_angle(float(plant.rpy[2]) - float(hover.heading_ref.x0)) / DEG
    return depth, float(heading)


@dataclass(slots=True)
class ErrorStats:
    """Running sum of squares, peak |e| and sample count of one plant's two errors."""

    n: int = 0
    depth_sq: float = 0.0
    depth_peak: float = 0.0
    heading_sq: float = 0.0
    heading_peak: float = 0.0

    def add(self, depth_m: float, heading_deg: float) -> None:
        self.n += 1
        self.depth_sq += depth_m * depth_m
        self.heading_sq += heading_deg * heading_deg
        self.depth_peak = max(self.depth_peak, abs(depth_m))
        self.heading_peak = max(self.heading_peak, abs(heading_deg))

    def as_dict(self) -> dict[str, float | int | None]:
        n = self.n
        return {
            "samples": n,
            "depth_rms_m": math.sqrt(self.depth_sq / n) if n else None,
            "depth_peak_m": self.depth_peak if n else None,
            "heading_rms_deg": math.sqrt(self.heading_sq / n) if n else None,
            "heading_peak_deg": self.heading_peak if n else None,
        }


@dataclass(slots=True)
class Window:
    """The statistics of every plant from sim time `t0_s` on; `disturbance`: the id of the
    disturbance whose onset opened the window (None: compare's own start)."""

    t0_s: float
    labels: tuple[str, ...]
    disturbance: str | None = None
    stats: dict[str, ErrorStats] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.stats = {label: ErrorStats() for label in self.labels}

    def as_dict(self, t: float, faults: dict[str, str]) -> dict[str, Any]:
        plants = {label: s.as_dict() for label, s in self.stats.items()}
        best: dict[str, str | None] = {}
        for channel, key in (("depth", "depth_rms_m"), ("heading", "heading_rms_deg")):
            scored = [
                (v[key], label) for label, v in plants.items()
                if v[key] is not None and label not in faults
            ]  # fmt: skip
            best[channel] = min(scored)[1] if scored else None
        return {
            "t0_s": self.t0_s,
            "duration_s": max(0.0, t - self.t0_s),
            "disturbance": self.disturbance,
            "plants": plants,
            "best": best,
        }


class Comparison:
    """The two windows of compare mode over the plants `labels`, from sim time `t0_s`."""

    def __init__(self, labels: tuple[str, ...], t0_s: float, onset: tuple[float, str] | None):
        self.labels = labels
        self.since_compare = Window(t0_s, labels)
        # a disturbance already acting when compare began: its window starts with compare's
        self.since_disturbance = Window(t0_s, labels, onset[1]) if onset is not None else None
        self._onset = onset[0] if onset is not None else -math.inf

    @staticmethod
    def last_onset(sim: UVMSSimulation) -> tuple[float, str] | None:
        """(t_on, id) of the disturbance that began to act last, up to now (None: none has)."""
        t = sim.t
        best: tuple[float, str] | None = None
        for d in sim.disturbances:
            if d.t_on <= t + 1e-12 and (best is None or d.t_on > best[0]):
                best = (float(d.t_on), str(d.id))
        return best

    def update(self, plants: list[tuple[str, UVMSSimulation]], faults: dict[str, str]) -> None:
        """One control tick: a disturbance that began since the last tick opens a new
        'since the last disturbance' window; every running plant's errors are added."""
        ref = next((sim for label, sim in plants if label not in faults), None)
        if ref is None:
            return
        onset = self.last_onset(ref)
        if onset is not None and onset[0] > self._onset:
            self._onset = onset[0]
            self.since_disturbance = Window(ref.t, self.labels, onset[1])
        for label, sim in plants:
            if label in faults:
                continue
            e_depth, e_heading = tracking_errors(sim)
            self.since_compare.stats[label].add(e_depth, e_heading)
            if self.since_disturbance is not None:
                self.since_disturbance.stats[label].add(e_depth, e_heading)

    def as_dict(self, t: float, faults: dict[str, str]) -> dict[str, Any]:
        since = self.since_disturbance
        return {
            "since_compare": self.since_compare.as_dict(t, faults),
            "since_disturbance": since.as_dict(t, faults) if since is not None else None,
        }
