"""An ack means applied, a 4xx or 5xx means nothing changed: for every command of the
`COMMANDS` table, with a fault injected before, during and after its application in the
physics process (an exception, a process too slow for the deadline, the process dying), the
state after the answer is compared with a snapshot taken before. And the items of issue 17 that
broke it: a force limit checked on the wrong window (17.2), a compare that half-applied
(17.5), a long step answered 504 though applied and tripping the failsafe (17.4), a stale
command after the failsafe (23.11)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import pytest
from pydantic import ValidationError
from waiting import wait_for

import backend.engine as engine_module
from backend.commands import (
    COMMANDS,
    MAX_STEPS,
    AddDisturbanceArgs,
    AlertsArgs,
    AlertsBody,
    ArmPresetBody,
    ArmTargetBody,
    CompareBody,
    ControllerGainsArgs,
    ControllerModeArgs,
    DisturbanceIdArgs,
    GainsBody,
    PolicyBody,
    ScenarioLoadBody,
    SetpointsBody,
    StepBody,
    TimeScaleBody,
)
from backend.engine import Engine
from backend.messages import Command, Watchdog
from backend.physics import Core
from backend.session import CommandError
from sim.uvms.disturbance_specs import StepSpec, TimeFunctionSpec

TIMEOUT_S = 0.4  # the test engine's command deadline: a "slow" fault sleeps past it
PENDING = StepSpec(kind="step", id="pending", axis="X", magnitude=5.0, t_on=500.0)


def call(engine: Engine, name: str, args: Any = None) -> Any:
    return asyncio.run(engine.call(name, args))


def snapshot(engine: Engine) -> dict[str, Any]:
    """Everything the API can read about the session (every query of the table)."""
    return {n: call(engine, n) for n, c in COMMANDS.items() if c.query and n != "get_rows"}


def operator_view(snap: dict[str, Any]) -> dict[str, Any]:
    """What a restart keeps: the operator's state, not the plant's (which restarts)."""
    st = snap["get_state"]
    return {
        "state": {k: st[k] for k in ("scenario", "compare", "plants", "modes", "setpoints",
                                     "time_scale", "running", "policy")},
        "disturbances": sorted(d["id"] for d in snap["get_disturbances"]),
        "alerts": snap["get_alerts"]["thresholds"],
        "gains": snap["get_controllers"]["channels"],
        "arm": snap["get_arm"]["target_deg"],
    }  # fmt: skip


# one valid application of every command, with what its ack must show in the state after
Shows = Callable[[dict[str, Any], dict[str, Any]], bool]
EXAMPLES: dict[str, tuple[Any, Shows]] = {
    "start": (None, lambda b, a: a["get_state"]["running"] is True),
    "pause": (None, lambda b, a: a["get_state"]["running"] is False),
    "reset": (
        None,
        lambda b, a: (
            a["get_clock"]["k"] == 0 and "pending" not in {d["id"] for d in a["get_disturbances"]}
        ),
    ),
    "step": (StepBody(steps=7), lambda b, a: a["get_clock"]["k"] == b["get_clock"]["k"] + 7),
    "time_scale": (TimeScaleBody(scale=2.0), lambda b, a: a["get_state"]["time_scale"] == 2.0),
    "setpoints": (SetpointsBody(depth=2.25), lambda b, a: a["get_setpoints"]["depth"] == 2.25),
    "controller": (
        ControllerModeArgs(channel="heading", mode="pid"),
        lambda b, a: a["get_controllers"]["channels"]["heading"]["mode"] == "pid",
    ),
    "gains": (
        ControllerGainsArgs(channel="depth", gains=GainsBody(ramp_rate=0.123)),
        lambda b, a: a["get_controllers"]["channels"]["depth"]["gains"]["ramp_rate"] == 0.123,
    ),
    "alerts": (
        AlertsArgs(thresholds=AlertsBody(depth_error_m=1.234)),
        lambda b, a: a["get_alerts"]["thresholds"]["depth_error_m"] == 1.234,
    ),
    "add_disturbance": (
        AddDisturbanceArgs(spec=StepSpec(kind="step", id="added", axis="Z", magnitude=3.0)),
        lambda b, a: "added" in {d["id"] for d in a["get_disturbances"]},
    ),
    "remove_disturbance": (
        DisturbanceIdArgs(id="pending"),
        lambda b, a: "pending" not in {d["id"] for d in a["get_disturbances"]},
    ),
    "clear_disturbances": (None, lambda b, a: not a["get_disturbances"]),
    "arm": (
        ArmTargetBody(joints_deg=(10.0, 20.0, -15.0, 5.0)),
        lambda b, a: a["get_arm"]["target_deg"] != b["get_arm"]["target_deg"],
    ),
    "arm_preset": (
        ArmPresetBody(name="reach"),
        lambda b, a: a["get_arm"]["target_deg"] != b["get_arm"]["target_deg"],
    ),
    "load_scenario": (
        ScenarioLoadBody(name="pool-heading"),
        lambda b, a: a["get_state"]["scenario"] == "pool-heading",
    ),
    "compare": (CompareBody(enabled=True), lambda b, a: len(a["get_state"]["plants"]) == 3),
    "policy": (
        PolicyBody(source="sim.envs.policies:NdoAsmc"),
        lambda b, a: (
            b["get_state"]["policy"] is None and a["get_state"]["policy"]["state"] == "ready"
        ),
    ),
    "unload_policy": (
        None,
        lambda b, a: b["get_state"]["policy"] is not None and a["get_state"]["policy"] is None,
    ),
}
MUTATING = sorted(n for n, c in COMMANDS.items() if not c.query)
# (phase, action): what the answer must be; "either": the test only holds the rule
FAULTS = [("before", "raise"), ("before", "sleep"), ("during", "raise"), ("during", "sleep"),
          ("after", "raise"), ("after", "sleep")]  # fmt: skip


def test_every_command_has_an_example():
    """The list is the table's: a new command fails here until it has an example."""
    assert sorted(EXAMPLES) == MUTATING


@pytest.fixture(scope="module")
def module_engine():
    e = Engine("pool-depth", start_paused=True, command_timeout_s=TIMEOUT_S, stall_s=3.0)
    e.start()
    yield e
    e.stop()


@pytest.fixture
def engine(module_engine):
    """The module's engine, alive: a test that failed between a fault that killed the physics
    process and its restart leaves it dead, and the next test starts it again instead of
    failing with "engine stopped"."""
    if not module_engine.alive:
        module_engine.restart("test: the previous test left it dead")
    return module_engine


def baseline(engine: Engine, name: str) -> dict[str, Any]:
    """The same starting point for every case: the scenario, paused (time stands still, so a
    snapshot compares exactly), a pending operator disturbance, some steps run; `pause` from
    a running session."""
    call(engine, "pause")
    call(engine, "compare", CompareBody(enabled=False))
    call(engine, "unload_policy")
    call(engine, "load_scenario", ScenarioLoadBody(name="pool-depth"))
    call(engine, "add_disturbance", AddDisturbanceArgs(spec=PENDING))
    call(engine, "step", StepBody(steps=50))
    if name == "unload_policy":
        call(engine, "policy", PolicyBody(source="sim.envs.policies:NdoAsmc"))
    if name == "arm_preset":  # a preset other than where the arm is
        call(engine, "arm", ArmTargetBody(joints_deg=(30.0, 30.0, 30.0, 30.0)))
    snap = snapshot(engine)
    if name == "pause":
        call(engine, "start")
    return snap


@pytest.mark.parametrize("name", MUTATING)
def test_ack_means_applied_and_an_error_means_nothing_changed(engine, name):
    args, shows = EXAMPLES[name]
    for phase, action in FAULTS:
        before = baseline(engine, name)
        if name == "pause":
            before = snapshot(engine)
        engine.inject_fault(name, phase, action, seconds=TIMEOUT_S + 0.4)
        try:
            result = call(engine, name, args)
        except CommandError as exc:
            if name == "pause":  # running: only the operator state can be compared
                assert operator_view(snapshot(engine)) == operator_view(before), (phase, action)
                continue
            assert exc.status >= 400
            assert snapshot(engine) == before, (name, phase, action, exc.status, exc.message)
            refused = (("before", "raise"), ("before", "sleep"), ("during", "raise"))
            assert (phase, action) in refused, (phase, action, exc.message)
            continue
        assert result["ok"] is True
        assert shows(before, snapshot(engine)), (name, phase, action, result)
        # an ack is what the event log says happened
        last = [e for e in engine.events.since(0) if e["command"] == name][-1]
        assert last["ok"] is True and last["seq"] == result["seq"]
        assert (phase, action) not in (("before", "raise"), ("before", "sleep")), (phase, action)
    call(engine, "pause")


@pytest.mark.parametrize("name", MUTATING)
def test_a_physics_process_that_dies_while_applying_changes_nothing(engine, name, monkeypatch):
    """Killed after the change was made and before its answer: the caller gets 503, and the
    restarted process carries the operator state as it was before the command."""
    monkeypatch.setattr(engine_module, "RESTORE_GUARD_S", 0.0)  # every restart restores
    args, _ = EXAMPLES[name]
    before = operator_view(baseline(engine, name))
    # the restart restores the newest snapshot: wait for one taken after the baseline's commands
    last = max((i for i, _ in engine._acked), default=0)
    wait_for(
        lambda: engine.status.k > 0 and (s := engine._snapshot) is not None and s.command_id >= last
    )
    if name == "pause":
        before = operator_view(snapshot(engine))
    engine.inject_fault(name, "during", "die")
    # the process dies after applying, which can take seconds on a loaded machine (load_scenario
    # builds the plants): wait for the death, which is what the test is about, not a stall
    monkeypatch.setattr(engine, "stall_s", 60.0)
    with pytest.raises(CommandError) as exc:
        call(engine, name, args)
    assert exc.value.status == 503 and "not applied" in exc.value.message
    wait_for(lambda: not engine.alive)
    engine.restart("test: died while applying")
    assert operator_view(snapshot(engine)) == before
    call(engine, "pause")


# -- 17.2: the force limit holds over the window the expression is evaluated in --------------
def test_a_time_function_is_checked_over_the_sim_time_window_it_acts_in():
    """`100*t` for 3 s: 300 N if t were [0, 3] (what the body check sees), 550 N added at
    sim time 2.5 s (t in [2.5, 5.5]): refused with 422, nothing added."""
    core = Core("pool-depth", start_paused=True)
    spec = TimeFunctionSpec(kind="time_function", expression="100*t", axis="Z", t_off=3.0)
    core.apply(Command(1, "step", StepBody(steps=MAX_STEPS)))
    core.apply(Command(2, "step", StepBody(steps=MAX_STEPS)))
    core.apply(Command(3, "step", StepBody(steps=500)))
    assert core.session.t == pytest.approx(2.5)
    reply = core.apply(Command(4, "add_disturbance", AddDisturbanceArgs(spec=spec)))
    assert not reply.ok and reply.rejection.status == 422, reply
    assert "beyond the limit" in reply.rejection.message and "2.5" in reply.rejection.message
    assert not core.session.disturbances() or all(
        d["kind"] != "time_function" for d in core.session.disturbances()
    )
    # within the limit over its real window: accepted
    ok = spec.model_copy(update={"expression": "100*t - 200"})
    assert core.apply(Command(5, "add_disturbance", AddDisturbanceArgs(spec=ok))).ok
    # open-ended: checked up to t = ∞, not over a horizon
    with pytest.raises(ValueError, match="without bound"):
        TimeFunctionSpec(kind="time_function", expression="1e-4*t", axis="Z")


# -- 17.5, 23.5: compare carries every disturbance on, at the sim time it is at ---------------
def test_compare_carries_a_disturbance_that_could_not_restart_at_t0():
    """`1/(t-2)` from 3 s (valid there), 1.5 s later compare on. The old code restarted the
    plants at t = 0 with it due in 1.5 s (t = 2 in its window: refused, 17.5); compare now
    goes on from the running state, so it applies and the disturbance acts from t = 3 s on
    every plant."""
    core = Core("pool-depth", start_paused=True)
    s = core.session
    spec = TimeFunctionSpec(kind="time_function", id="pole", expression="1/(t-2)", axis="Z",
                            t_on=3.0)  # fmt: skip
    assert core.apply(Command(1, "add_disturbance", AddDisturbanceArgs(spec=spec))).ok
    core.apply(Command(2, "step", StepBody(steps=MAX_STEPS)))
    core.apply(Command(5, "step", StepBody(steps=1500 - MAX_STEPS)))
    t = s.t
    reply = core.apply(Command(3, "compare", CompareBody(enabled=True)))
    assert reply.ok, reply
    assert s.compare and len(s.plants) == 3 and s.t == t
    core.apply(Command(4, "step", StepBody(steps=MAX_STEPS)))
    core.apply(Command(6, "step", StepBody(steps=MAX_STEPS)))
    assert any(d["id"] == "pole" and d["active"] for d in s.disturbances())
    assert all("pole" in sim.disturbances for _, sim in s.plants)


# -- 17.4: a long step: never a timeout for something applied, never the pilot's failsafe ----
def test_a_slow_step_is_answered_with_its_ack_and_does_not_trip_the_failsafe(engine):
    """The physics process takes longer than the deadline to apply a step (a fault holds it):
    the answer is the ack (the engine asks the process and learns the outcome), never a 504
    for something applied; a step of the most steps allowed does not count against the
    pilot's watchdog (no heartbeat could renew it meanwhile)."""
    baseline(engine, "step")
    engine._send(Watchdog(1, 0.5, "hold"))  # a pilot's watchdog with a short timeout
    k0 = call(engine, "get_clock")["k"]
    engine.inject_fault("step", "during", "sleep", seconds=TIMEOUT_S + 0.5)
    result = call(engine, "step", StepBody(steps=MAX_STEPS))
    assert result["ok"] and result["result"]["steps"] == MAX_STEPS
    assert call(engine, "get_clock")["k"] == k0 + MAX_STEPS
    assert call(engine, "get_state")["failsafe"]["state"] == "armed"  # 1 s of steps > 0.5 s
    with pytest.raises(ValidationError):
        StepBody(steps=MAX_STEPS + 1)  # bounded at the boundary: a step ends in good time
    engine._send(Watchdog(1, None))


# -- 23.11: nothing sent under a lease applies after its failsafe engaged ----------------------
def test_a_command_under_a_lease_whose_failsafe_engaged_does_not_apply():
    core = Core("pool-depth", start_paused=True)
    s = core.session
    core.lease_epoch = 3
    s.arm_watchdog(3, 3.0, "hold")
    s.engage_failsafe("the pilot's heartbeat stopped")
    held = s.setpoints()
    stale = Command(1, "setpoints", SetpointsBody(depth=4.0, heading_deg=90.0), epoch=3)
    reply = core.apply(stale)
    assert not reply.ok and reply.rejection.status == 409
    assert "failsafe engaged" in reply.rejection.message
    assert s.setpoints() == held
    # a newer lease: the old one's commands are refused, the new one's apply
    core.lease_epoch = 4
    s.arm_watchdog(4, 3.0, "hold")
    older = Command(2, "setpoints", SetpointsBody(depth=4.0), epoch=3)
    assert core.apply(older).rejection.status == 409
    assert core.apply(Command(3, "setpoints", SetpointsBody(depth=4.0), epoch=4)).ok
    assert s.setpoints()["depth"] == 4.0
    # queries and commands sent under no lease (an admin's restart replay) are not refused
    assert core.apply(Command(4, "get_state", epoch=3)).ok


def test_over_http_a_command_that_passed_the_route_is_refused_after_the_failsafe(monkeypatch):
    """The race of issue 23.11: the physics process's failsafe engaged, the web process has
    not dropped the lease yet (its supervisor looks every 0.1 s; held still here), a
    setpoint with that lease passes the route: the physics process refuses it (the lease's
    epoch travels with the command) and "hold" stands."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.settings import Settings

    app = create_app(Settings(viewer_port=0, start_paused=True, pilot_token="pilot-token-123"))
    with TestClient(app) as c:
        engine = app.state.engine
        monkeypatch.setattr(engine, "_check_lease", lambda: None)  # the web side is slow
        r = c.post("/api/lease", json={"name": "alice", "force": True},
                   headers={"Authorization": "Bearer pilot-token-123"})  # fmt: skip
        assert r.status_code == 200, r.text
        pilot = {"Authorization": "Bearer pilot-token-123", "X-Lease": r.json()["lease"]}
        epoch = engine.authority.holder.epoch
        wait_for(lambda: engine.failsafe.get("state") == "armed")
        engine._send(Watchdog(epoch, None, "hold", engage=True))
        wait_for(lambda: engine.failsafe.get("state") == "engaged")
        held = c.get("/api/setpoints").json()
        r = c.put("/api/setpoints", json={"depth": 4.0, "heading_deg": 90.0}, headers=pilot)
        assert r.status_code == 409 and "failsafe engaged" in r.json()["message"], r.text
        after = c.get("/api/setpoints").json()
        assert (after["depth"], after["heading_deg"]) == (held["depth"], held["heading_deg"])
