"""A policy that never answers (issue 22; backend/policy_calls.py): its plant faults to a hold
within one deadline, the other plants keep stepping, the fault is an event, the session goes on
and a reset or a reload flies again. The steps run on a thread joined with a timeout, so a
stalled loop fails the test instead of hanging it."""

from __future__ import annotations

import threading
import time

import policy_fixtures
import pytest
from waiting import wait_for

from backend import policy_calls
from backend.commands import CompareBody, StepBody
from backend.messages import Command, SessionEvent
from backend.physics import Core
from backend.responses import State
from backend.session import CommandError

NDO = "sim.envs.policies:NdoAsmc"
STALL_S = 60.0  # far beyond one deadline: only a stalled loop takes this long


@pytest.fixture(autouse=True)
def _release_hung_policies():
    policy_fixtures.RELEASE.clear()
    yield
    policy_fixtures.RELEASE.set()  # the blocked threads return and end
    wait_for(lambda: policy_calls.abandoned() == 0, timeout=30)


def _steps(core: Core, n: int) -> float:
    """`n` physics steps on a thread; the wall seconds they took; fails if they stall."""
    errors: list[BaseException] = []

    def work() -> None:
        try:
            for i in range(0, n, 500):
                reply = core.apply(Command(0, "step", StepBody(steps=min(500, n - i))))
                assert reply.ok, reply
        except BaseException as exc:
            errors.append(exc)

    t0 = time.perf_counter()
    thread = threading.Thread(target=work, daemon=True)
    thread.start()
    thread.join(STALL_S)
    assert not thread.is_alive(), "the physics loop stalled in the policy's call"
    assert not errors, errors
    return time.perf_counter() - t0


def _flying(source: str) -> Core:
    core = Core("pool-depth", start_paused=True)
    s = core.session
    s.record_rows = True
    assert s.load_policy(source, "PPO", False, "channels")["state"] == "ready"
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    return core


@pytest.mark.parametrize("source", ["policy_fixtures:SleepsLater", "policy_fixtures:SpinsLater"])
def test_a_hanging_policy_faults_within_a_deadline_and_the_session_goes_on(source):
    core = _flying(source)
    s = core.session
    _steps(core, 1000)  # it stops answering at 0.5 s
    state = State.model_validate(s.state())
    fault = state.policy.fault
    assert fault is not None and fault.at == pytest.approx(0.5)
    assert "did not answer within" in fault.reason
    # every plant stepped to the end, the policy plant on its own laws, holding
    assert s.t == pytest.approx(1.0) and not s.faults
    assert {sim.k for _, sim in s.plants} == {1000}
    pol = dict(s.plants)["policy"]
    assert pol.pilot.fault is not None and pol.hover.surge_setpoint == 0.0
    events = [e for e in s.recorded if isinstance(e, SessionEvent)]
    assert [e.kind for e in events] == ["policy_fault"]
    # the spinning thread was stopped (the GIL is free again); the sleeping one is left blocked
    if "Spins" in source:
        wait_for(lambda: policy_calls.abandoned() == 0, timeout=10)
    else:
        assert policy_calls.abandoned() == 1
    _steps(core, 500)
    assert s.t == pytest.approx(1.5) and not s.faults
    # a reset flies a fresh instance again (until it hangs again at 0.5 s)
    s.reset()
    assert s.state()["policy"]["fault"] is None
    _steps(core, 300)
    assert dict(s.plants)["policy"].pilot.fault is None
    # and a reload of another policy flies that one
    assert core.apply(Command(0, "compare", CompareBody(enabled=False))).ok
    s.unload_policy()
    s.load_policy(NDO, "PPO", False, "channels")
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    _steps(core, 1000)
    assert s.state()["policy"]["fault"] is None


def test_stuck_policy_threads_are_bounded(monkeypatch):
    """At `MAX_ABANDONED` stuck threads no policy is loaded (503) or flown (a fault at once);
    once they end, it flies again."""
    monkeypatch.setattr(policy_calls, "MAX_ABANDONED", 1)
    core = _flying("policy_fixtures:SleepsLater")
    s = core.session
    _steps(core, 1000)
    assert policy_calls.abandoned() == 1
    s.reset()  # the attach is refused: one more instance could get stuck too
    fault = s.state()["policy"]["fault"]
    assert fault is not None and "restart the physics process" in fault["reason"]
    assert dict(s.plants)["policy"].pilot is None
    _steps(core, 200)  # its plant flies on its own laws meanwhile
    assert not s.faults
    assert core.apply(Command(0, "compare", CompareBody(enabled=False))).ok
    with pytest.raises(CommandError) as err:
        s.load_policy(NDO, "PPO", False, "channels")
    assert err.value.status == 503 and "\n" not in err.value.message
    policy_fixtures.RELEASE.set()
    wait_for(lambda: policy_calls.abandoned() == 0, timeout=10)
    assert s.load_policy(NDO, "PPO", False, "channels")["state"] == "ready"


def test_a_factory_that_never_returns_is_a_4xx_at_load(monkeypatch):
    monkeypatch.setattr(policy_calls, "BUILD_DEADLINE_S", 0.5)
    core = Core("pool-depth", start_paused=True)
    s = core.session
    with pytest.raises(CommandError) as err:
        s.load_policy("policy_fixtures:builds_slowly", "PPO", False, "channels")
    assert err.value.status == 422 and "did not answer within 0.5 s" in err.value.message
    assert s.state()["policy"] is None
    _steps(core, 100)


def test_a_policy_raising_system_exit_faults_and_the_loop_goes_on():
    core = _flying("policy_fixtures:ExitsLater")
    s = core.session
    _steps(core, 1000)
    fault = s.state()["policy"]["fault"]
    assert fault is not None and "SystemExit" in fault["reason"]
    assert s.t == pytest.approx(1.0) and not s.faults
