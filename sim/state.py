"""Run-time state out and back in: what a system holds that changes as it runs, apart from what
it was built with (its model, parameters, Pinocchio data).

A `Stateful` object names either its state (`STATE`: the few attributes that change, for an
object that is mostly structure, like the plant) or its structure (`STRUCTURE`: everything else
is state, so an attribute added later is carried without anyone remembering to list it).
`snapshot()` gives independent copies (numbers, arrays, random generators, small objects, all
picklable); `restore(state)` puts a copy of them into an object built from the same
configuration, which then continues exactly as the original would have, draw for draw.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any, ClassVar


class Stateful:
    """`snapshot()` / `restore()` of the attributes `STATE` names, or of all but `STRUCTURE`."""

    STATE: ClassVar[tuple[str, ...]] = ()
    STRUCTURE: ClassVar[frozenset[str]] = frozenset()

    def live_state(self) -> dict[str, Any]:
        """The state attributes themselves (not copies): for a caller that copies several
        objects' state in one `copy.deepcopy`, so objects they share stay shared."""
        names = self.STATE or [n for n in vars(self) if n not in self.STRUCTURE]
        return {n: getattr(self, n) for n in names if hasattr(self, n)}

    def snapshot(self) -> dict[str, Any]:
        """Copies of the run-time state, independent of this object."""
        return copy.deepcopy(self.live_state())

    def check_state(self, state: Mapping[str, Any]) -> None:
        """ValueError unless `state` names exactly this object's state attributes: a state of
        another build would otherwise restore silently, an attribute it lacks keeping this
        object's fresh value and one it adds ignored by the code that runs."""
        want, have = set(self.live_state()), set(state)
        if have != want:
            raise ValueError(
                f"{type(self).__name__} state does not match: unknown {sorted(have - want)}, "
                f"missing {sorted(want - have)}"
            )

    def restore(self, state: Mapping[str, Any]) -> None:
        """Put (a copy of) `snapshot()`'s state into this object, built from the same
        configuration; the state stays reusable. A state with an attribute unknown here or
        without one of this object's is an error (`check_state`), never half restored."""
        self.check_state(state)
        for name, value in copy.deepcopy(dict(state)).items():
            setattr(self, name, value)
