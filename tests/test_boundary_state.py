"""What crosses the process boundary is typed. The health numbers and the failsafe are frozen
dataclasses whose JSON is the API's documented object. The operator's state crosses a restart
by one mechanism, typed and strict: the physics
process's restart snapshot (`backend.snapshot`), restored by a new `Core` exactly as a
restarted physics process does, gives back every operator field (every query of the command
table answers the same), and a snapshot of another build (a field unknown or missing, in the
session's snapshot or in a plant's state) is an error, never silently half restored."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest
from pydantic import TypeAdapter
from test_command_semantics import EXAMPLES

from backend import snapshot as snapshots
from backend.commands import COMMANDS
from backend.failsafe import FailsafeState
from backend.messages import Snapshot
from backend.physics import Core
from backend.responses import Clients
from backend.snapshot import SessionSnapshot
from backend.timing import Health, LoopStats

# every command that sets something the operator chose and a restart must keep (the others
# rebuild from the scenario, step time, or remove what "add_disturbance" adds)
OPERATOR = ("time_scale", "setpoints", "controller", "gains", "alerts", "add_disturbance", "arm")
QUERIES = sorted(n for n, c in COMMANDS.items() if c.query)


def _apply(core: Core, name: str) -> None:
    args, shows = EXAMPLES[name]
    s = core.session
    before = _answers(core)
    COMMANDS[name].method(s, **(args.kwargs() if args is not None else {}))
    assert shows(before, _answers(core)), name  # the example did change the state


def _answers(core: Core) -> dict[str, Any]:
    """Every query of the command table, as JSON-comparable values (rows as lists)."""
    s = core.session
    out = {name: COMMANDS[name].method(s) for name in QUERIES}
    out["get_rows"] = [(label, modes, np.asarray(row).tolist()) for label, modes, row in
                       out["get_rows"]]  # fmt: skip
    out["get_state"] = {k: v for k, v in out["get_state"].items() if k != "comparison"}
    return out


def _restart(core: Core) -> Core:
    """What `Engine.restart` does with the newest snapshot: bytes, then a new `Core`."""
    snap = core.session.snapshot(copies=False)
    data = snapshots.dumps(snap)
    return Core(core.session.scenario_name, restore=Snapshot(snap.t, 1, 1, data))


@pytest.mark.parametrize("compare", [False, True], ids=["single", "compare"])
def test_a_restart_carries_every_operator_field(compare):
    core = Core("pool-depth", start_paused=True)
    s = core.session
    for name in OPERATOR:
        if compare and name == "controller":
            continue  # fixed in compare mode; compare keeps the single plant's modes
        _apply(core, name)
    if compare:
        _apply(core, "compare")
    s.step_n(120)
    before = _answers(core)
    assert before["get_state"]["compare"] is compare and before["get_state"]["running"] is False
    after = _restart(core)
    assert _answers(after) == before
    # and it goes on the same: compare on/off and stepping act on the restored state alike
    for c in (core, after):
        c.session.set_compare(not compare)
        c.session.step_n(30)
    assert _answers(after) == _answers(core)


def _other_build(drop: str | None = None, add: str | None = None):
    """A `SessionSnapshot.__getstate__` as a build without field `drop` or with `add`."""
    original = SessionSnapshot.__getstate__

    def getstate(self):
        state = original(self)
        if drop is not None:
            del state[drop]
        if add is not None:
            state[add] = 1
        return state

    return getstate


@pytest.mark.parametrize(("drop", "add"), [("faults", None), (None, "operator_gains")])
def test_a_session_snapshot_with_a_field_unknown_or_missing_is_an_error(monkeypatch, drop, add):
    core = Core("pool-depth", start_paused=True)
    snap = core.session.snapshot()
    monkeypatch.setattr(SessionSnapshot, "__getstate__", _other_build(drop, add))
    data = snapshots.dumps(snap)
    monkeypatch.undo()
    unknown = repr(add) if add else ""
    with pytest.raises(ValueError, match=rf"unknown fields \[{unknown}\]"):
        snapshots.loads(data)
    with pytest.raises(ValueError, match=drop or add):  # the physics process does not start
        Core("pool-depth", restore=Snapshot(snap.t, 1, 0, data))
    with pytest.raises(ValueError, match="not a restart snapshot"):
        snapshots.loads(pickle.dumps({"scenario": "pool-depth"}))


@pytest.mark.parametrize("part", ["loop", "arm", "plant"])
@pytest.mark.parametrize("change", ["missing", "unknown"])
def test_a_plant_state_naming_other_attributes_is_an_error_and_restores_nothing(part, change):
    core = Core("pool-depth", start_paused=True)
    s = core.session
    _apply(core, "gains")
    s.step_n(50)
    state = s.sim.snapshot()
    parts = {"loop": dict(state.loop), "arm": dict(state.arm), "plant": dict(state.plant)}
    name = {"loop": "gains", "arm": next(iter(state.arm)), "plant": "q"}[part]
    if change == "missing":
        del parts[part][name]
    else:
        parts[part]["bogus"] = 0.0
        name = "bogus"
    bad = type(state)(state.k, state.t, parts["plant"], parts["arm"], parts["loop"])
    fresh = Core("pool-depth", start_paused=True)
    before = _answers(fresh)
    with pytest.raises(ValueError, match=f"{change}.*{name}"):
        fresh.session.sim.restore(bad)
    assert _answers(fresh) == before  # nothing of it was restored


def test_the_health_numbers_are_the_documented_object_field_for_field():
    """The wire is unchanged and one: the telemetry frame's JSON of the typed health numbers
    (``as_dict``) is what the API serialises for the same dataclass, and the API's output
    schema lists every field, in order, as required."""
    h = LoopStats().health(0.0, 0.0, False, 2, {"asmc": "diverged"}).with_web(1.5, 3, 4)
    out = h.as_dict()
    schema = Clients.model_json_schema(mode="serialization")["$defs"]["Health"]
    assert list(schema["properties"]) == list(out) == schema["required"]
    adapter = TypeAdapter(Health)
    assert adapter.dump_python(h, mode="json") == out
    assert adapter.validate_python(out) == h
    assert (out["loop_errors"], out["faults"], out["clients"]) == (2, {"asmc": "diverged"}, 3)
    assert Health().as_dict() == {**out, **dict.fromkeys(out, 0)} | {"faults": {}}


def test_the_failsafe_state_is_frozen_and_its_json_has_every_field():
    fs = FailsafeState("engaged", "hold", 7, renewed_at=1.0, at=4.0, reason="heartbeat")
    with pytest.raises(AttributeError):
        fs.state = "off"  # type: ignore[misc]
    assert fs.as_dict() == {"state": "engaged", "action": "hold", "epoch": 7, "renewed_at": 1.0,
                            "at": 4.0, "reason": "heartbeat"}  # fmt: skip
    assert fs.engaged_for(7) and not fs.engaged_for(8)
