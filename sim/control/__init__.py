"""Controllers shared by every channel: the ASMC core, the disturbance observer, references."""

from sim.control.observer import DisturbanceObserver
from sim.control.ops import ARRAY_OPS, FLOAT_OPS, Ops
from sim.control.reference import ShapedReference
from sim.control.smc import AdaptiveSlidingMode, SlidingModeGains, sat, signed_power

__all__ = [
    "ARRAY_OPS",
    "FLOAT_OPS",
    "AdaptiveSlidingMode",
    "DisturbanceObserver",
    "Ops",
    "ShapedReference",
    "SlidingModeGains",
    "sat",
    "signed_power",
]
