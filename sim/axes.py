"""Names of the six wrench / velocity axes (SNAME: X, Y, Z forces along body or NED x, y, z;
K, M, N moments about them) and of the two frames a load can act in."""

from __future__ import annotations

from typing import Literal, get_args

Axis = Literal["X", "Y", "Z", "K", "M", "N"]
AXES: tuple[str, ...] = get_args(Axis)
AXIS_INDEX = {name: i for i, name in enumerate(AXES)}

Frame = Literal["body", "ned"]
FRAMES: tuple[str, ...] = get_args(Frame)


def axis_index(axis: str) -> int:
    """0..5 for X..N; ValueError naming the choices otherwise."""
    if axis not in AXIS_INDEX:
        raise ValueError(f"axis must be one of {AXES}, got {axis!r}")
    return AXIS_INDEX[axis]
