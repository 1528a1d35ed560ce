"""The restart snapshot: a session's whole state at one instant, typed, as it crosses from a
physics process (which takes it) through the web process (which keeps the newest, as bytes) to
the next physics process (which continues from it).

One mechanism carries the operator's state across every rebuild: each plant's `SimState`
(`UVMSSimulation.snapshot` / `restore`: its controllers with their modes, setpoints and gains,
the arm's target, the alert thresholds, the disturbances with their generators, the vehicle's
state) is what compare on/off copies and what a restart restores; `SessionSnapshot` adds the
session's own fields (compare, the single plant's controllers, running, time scale, faults,
which disturbances are the operator's). Nothing is replayed or carried beside it.

Strict both ways: a `SessionSnapshot` whose pickle names a field unknown to this build or
lacks one is a `ValueError` when loaded, and so is a `SimState` part that names other
attributes than the simulation it is restored into (`sim.state.Stateful.check_state`): the
engine then starts the scenario again and says so (`Engine.restart`), never half a state.

Timing: the physics process takes one (`Session.snapshot(copies=False)`, pickled at once by
`dumps`, ~15 kB a plant) every `backend.physics.SNAPSHOT_PERIOD_S` and soon after a command;
`loads` runs in the new physics process before its loop starts.
"""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import dataclass
from typing import Any

from sim.envs.pilot import PolicySpec
from sim.uvms.disturbance_specs import DisturbanceSpec
from sim.uvms.simulation import SimState


@dataclass(frozen=True, slots=True)
class SessionSnapshot:
    """A session's whole state at sim time `t` (`Session.snapshot`); a restarted process
    continues from it (`Session.restore`)."""

    scenario: str
    compare: bool
    single_modes: tuple[str, str]  # the single plant's (depth, heading) controllers
    running: bool
    time_scale: float | None
    t: float  # sim time, s
    plants: tuple[tuple[str, SimState], ...]  # (label, state) per plant
    faults: dict[str, str]  # plant label → why it stopped
    operator_disturbances: dict[str, DisturbanceSpec]  # id → the operator's spec (relative)
    policy: PolicySpec | None = None  # the loaded policy (backend/policy.py), loaded again

    def __getstate__(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        want = {f.name for f in dataclasses.fields(self)}
        have = set(state)
        if have != want:
            raise ValueError(
                f"restart snapshot does not match this build: unknown fields "
                f"{sorted(have - want)}, missing {sorted(want - have)}"
            )
        for name, value in state.items():
            object.__setattr__(self, name, value)


def dumps(snap: SessionSnapshot) -> bytes:
    """The snapshot as the engine keeps it."""
    return pickle.dumps(snap, protocol=pickle.HIGHEST_PROTOCOL)


def loads(data: bytes) -> SessionSnapshot:
    """`dumps`'s inverse; ValueError for anything else, or a snapshot of another build."""
    snap = pickle.loads(data)
    if not isinstance(snap, SessionSnapshot):
        raise ValueError(f"not a restart snapshot: {type(snap).__name__}")
    return snap
