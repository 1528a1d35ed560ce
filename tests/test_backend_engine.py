"""The engine without HTTP: exact stepping, commands at tick boundaries, closed-loop response,
compare mode's shared disturbance realisation, drop-oldest subscribers, late-tick accounting
and the 3D-view snapshot."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from waiting import wait_for

from backend.commands import (
    AddDisturbanceArgs,
    CompareBody,
    SetpointsBody,
    StepBody,
    TimeScaleBody,
)
from backend.engine import Engine
from backend.fanout import SUBSCRIBER_QUEUE, Subscriber
from backend.messages import Command, Stop
from backend.physics import Core
from backend.session import CommandError
from backend.settings import Settings
from backend.telemetry import SIGNALS, Frame
from backend.timing import LATE_STEP_S
from backend.view import ViewState
from sim.uvms.disturbance_specs import CurrentSpec, StepSpec

COL = {name: i for i, name in enumerate(SIGNALS)}


def ack(engine: Engine, name: str, args=None) -> dict:
    return engine.submit(name, args).result(timeout=30)


def q(engine: Engine, name: str):
    """A query answered by the physics process."""
    return engine.submit(name).result(timeout=30)


def t(engine: Engine) -> float:
    return q(engine, "get_clock")["sim_time"]


def k(engine: Engine) -> int:
    return q(engine, "get_clock")["k"]


def health(engine: Engine) -> dict:
    """The health numbers of the physics process's latest report (~25 ms old at most)."""
    return engine.health_dict()


@pytest.fixture
def engine():
    e = Engine("pool-depth", telemetry_hz=50, start_paused=True)
    e.start()
    yield e
    e.stop()


def test_step_while_paused_is_exact_and_reset_returns_to_zero(engine):
    t0 = t(engine)
    a = ack(engine, "step", StepBody(steps=234))
    assert a["ok"] and a["applied_at_sim_time"] == t0
    ack(engine, "step", StepBody(steps=1000))
    assert k(engine) == round(t0 * 1000) + 1234
    assert t(engine) == pytest.approx(t0 + 1.234, abs=1e-12)
    assert engine.status.k == k(engine)  # the acknowledgement updated the parent's copy
    time.sleep(0.05)  # paused: time does not move
    assert t(engine) == pytest.approx(t0 + 1.234, abs=1e-12)
    ack(engine, "reset")
    assert t(engine) == 0.0 and k(engine) == 0


def test_step_while_running_is_rejected_and_logged(engine):
    ack(engine, "start")
    with pytest.raises(CommandError) as exc:
        ack(engine, "step", StepBody(steps=10))
    assert exc.value.status == 409
    last = engine.events.since(0)[-1]
    assert last["command"] == "step" and last["ok"] is False and last["status"] == 409


def test_setpoint_change_moves_depth_toward_it(engine):
    for _ in range(3):
        ack(engine, "step", StepBody(steps=1000))
    depth0 = q(engine, "get_rows")[0][2][COL["depth_m"]]
    body = SetpointsBody(depth=3.0)
    ack(engine, "setpoints", body)
    for _ in range(12):
        ack(engine, "step", StepBody(steps=1000))
    depth = q(engine, "get_rows")[0][2][COL["depth_m"]]
    assert depth0 < 1.3 and depth > 2.5, (depth0, depth)


def test_as_fast_as_possible_runs_and_still_takes_commands(engine):
    ack(engine, "time_scale", TimeScaleBody(scale=None))
    ack(engine, "start")
    wait_for(lambda: t(engine) > 1.0)
    a = ack(engine, "setpoints", SetpointsBody(depth=2.0))
    assert a["applied_at_sim_time"] > 1.0
    assert q(engine, "get_setpoints")["depth"] == 2.0
    h = health(engine)
    assert h["late_ticks"] == 0 and h["overruns"] == 0  # not counted here


def test_compare_mode_shares_the_disturbance_realisation(engine):
    ack(engine, "setpoints", SetpointsBody(depth=2.0))
    a = ack(engine, "compare", CompareBody(enabled=True))
    assert a["result"]["plants"] == ["pid", "asmc", "ndo-asmc"]
    # from the running state: sim time goes on, the operator state with it
    assert q(engine, "get_setpoints")["depth"] == 2.0
    current = CurrentSpec(kind="current", mean=(0.2, 0, 0))
    ack(engine, "add_disturbance", AddDisturbanceArgs(spec=current))
    ack(
        engine,
        "add_disturbance",
        AddDisturbanceArgs(spec=StepSpec(kind="step", axis="Z", magnitude=15)),
    )
    for _ in range(3):
        ack(engine, "step", StepBody(steps=1000))
    got = q(engine, "get_rows")
    rows = np.array([row for _, _, row in got])
    # the inputs in their own frames (a body-frame step, a NED current); their projections
    # into the other frame (e.g. dist_n/e/d) depend on each plant's attitude and may differ
    names = [f"dist_{a}_N" for a in "XYZ"] + [f"dist_{a}_Nm" for a in "KMN"]
    names += [f"current_{a}_mps" for a in "ned"]
    dist = [COL[name] for name in names]
    assert np.abs(rows[:, dist]).max() > 0.1  # the disturbances act
    np.testing.assert_array_equal(rows[0, dist], rows[1, dist])
    np.testing.assert_array_equal(rows[0, dist], rows[2, dist])
    assert len({(m["depth"], m["heading"]) for _, m, _ in got}) == 3
    depth = rows[:, COL["depth_m"]]
    assert len(set(depth.tolist())) == 3  # different controllers, different responses
    # the operator state survives turning compare off again (sim time goes on)
    before = t(engine)
    a = ack(engine, "compare", CompareBody(enabled=False))
    assert len(a["result"]["plants"]) == 1 and t(engine) >= before
    assert {d["kind"] for d in q(engine, "get_disturbances")} >= {"current", "step"}


def test_subscriber_drops_oldest_and_counts():
    drops = []
    sub = Subscriber(every=1, encoding="json", on_drop=lambda: drops.append(1))
    for seq in range(1, 21):
        sub.offer(Frame(seq, seq * 0.02, 0.0, True, 1.0, False, {}, [], []))
    assert sub.dropped == 20 - SUBSCRIBER_QUEUE == len(drops)
    assert [f.seq for f in sub.queue] == list(range(21 - SUBSCRIBER_QUEUE, 21))
    decimated = Subscriber(every=5, encoding="json", on_drop=lambda: None)
    for seq in range(1, 21):
        decimated.offer(Frame(seq, seq * 0.02, 0.0, True, 1.0, False, {}, [], []))
    assert [f.seq for f in decimated.queue] == [5, 10, 15, 20]


def test_a_client_that_never_reads_loses_frames_not_time():
    """Real time (scale 1): one subscriber never reads; the other keeps getting every frame."""
    engine = Engine("pool-depth", telemetry_hz=50)

    async def main() -> tuple[list[Frame], Subscriber]:
        engine.attach_loop(asyncio.get_running_loop())
        stuck = engine.subscribe(50, "json")
        reader = engine.subscribe(50, "json")
        engine.start()
        got = [await reader.next() for _ in range(30)]
        return got, stuck

    try:
        frames, stuck = asyncio.run(main())
    finally:
        engine.stop()
    seqs = [f.seq for f in frames]
    assert seqs == list(range(seqs[0], seqs[0] + 30))  # the reader lost nothing
    spacing = np.diff([f.sim_time for f in frames])
    np.testing.assert_allclose(spacing, 0.02, atol=1e-9)  # one frame per 20 ms of sim time
    assert stuck.dropped >= 30 - SUBSCRIBER_QUEUE - 1 and len(stuck.queue) == SUBSCRIBER_QUEUE
    assert engine.dropped_frames == stuck.dropped
    assert frames[-1].health.dropped_frames > 0


def test_the_loop_sleeps_between_batches_and_tracks_the_wall_clock(engine):
    """At 1x the loop wakes for frames, reports and commands, not for every step; sim time
    stays within a few steps of the scaled wall clock (absolute deadlines: no growth)."""
    ack(engine, "start")
    wait_for(lambda: engine.status.sim_time > 0.2)
    h0, t0 = health(engine), engine.status.sim_time
    wait_for(lambda: engine.status.sim_time > t0 + 2.0, timeout=30)
    h1, t1 = health(engine), engine.status.sim_time
    assert h1["wakeups"] - h0["wakeups"] < 200 * (t1 - t0)  # ≈ 90/s: 50 frames + 40 reports
    # bounded by one batch plus scheduling delay, whatever the machine's load (not a timing
    # goal: the benchmark measures that)
    assert h1["resyncs"] == 0 and abs(h1["drift_ms"]) < 1000
    assert h1["cpu_physics_pct"] > 0 and "cpu_web_pct" in h1


def test_commands_apply_at_a_step_boundary_near_their_arrival(engine):
    ack(engine, "start")
    wait_for(lambda: engine.status.sim_time > 0.5)
    before = q(engine, "get_clock")["sim_time"]
    a = ack(engine, "setpoints", SetpointsBody(depth=1.5))
    t = a["applied_at_sim_time"]
    assert t == pytest.approx(round(t * 1000) / 1000, abs=1e-9)  # a whole number of steps
    # after the last boundary seen, and not held back for long (loose: a loaded machine)
    assert before <= t < before + 1.0


def test_a_blocked_tick_is_caught_up_and_counted_as_late(engine):
    ack(engine, "start")
    wait_for(lambda: t(engine) > 0.05)
    engine.stall(0.3)  # the physics loop is stuck for 300 ms
    k_after_block = k(engine)
    # catch-up: the ~300 steps that fell due during the block all run, each counted late
    wait_for(lambda: k(engine) > k_after_block + 300)
    # every step that fell due more than LATE_STEP_S before the loop got to it is late
    late = round((0.3 - LATE_STEP_S) * 1000) - 10
    wait_for(lambda: health(engine)["late_ticks"] >= late, timeout=5)
    assert health(engine)["resyncs"] == 0
    # the parent's Prometheus counters follow what the physics process reports
    wait_for(lambda: engine.metrics.late._value.get() >= late, timeout=5)
    # falling more than 1 s behind re-anchors the clock instead
    engine.stall(1.2)
    wait_for(lambda: health(engine)["resyncs"] == 1, timeout=5)
    wait_for(lambda: engine.metrics.resyncs._value.get() == 1, timeout=5)


def test_an_engine_not_started_answers_unavailable_and_logs_it():
    e = Engine("pool-depth", start_paused=True)
    assert not e.alive and e.latest_view() is None
    with pytest.raises(CommandError) as exc:
        e.submit("step", StepBody(steps=5)).result(timeout=1)
    assert exc.value.status == 503
    last = e.events.since(0)[-1]
    assert last["command"] == "step" and last["params"] == {"steps": 5} and not last["ok"]


def test_only_table_commands_with_their_argument_model_are_sent():
    e = Engine("pool-depth", start_paused=True)
    with pytest.raises(KeyError):
        e.submit("step_n")  # a Session method, but not a command name
    with pytest.raises(TypeError):
        e.submit("step", SetpointsBody(depth=1.0))
    with pytest.raises(TypeError):
        e.submit("reset", StepBody(steps=1))
    assert e.events.since(0) == []


def test_the_physics_side_refuses_names_and_arguments_outside_the_table():
    core = Core("pool-depth", start_paused=True)
    k0 = core.session.k
    for cmd, status in (
        (Command(1, "_build", None), 404),
        (Command(2, "step", SetpointsBody(depth=3.0)), 422),
        (Command(3, "reset", StepBody(steps=5)), 422),
        (Command(4, "nope", Stop()), 404),  # type: ignore[arg-type]
    ):
        reply = core.apply(cmd)
        assert not reply.ok and reply.rejection.status == status and reply.id == cmd.id
    assert core.session.k == k0
    reply = core.apply(Command(5, "step", StepBody(steps=5)))
    assert reply.ok and reply.result["steps"] == 5 and core.session.k == k0 + 5


def test_latest_view_is_an_immutable_snapshot(engine):
    view = engine.latest_view()
    assert isinstance(view, ViewState) and len(view.plants) == 1
    p = view.plants[0]
    assert len(p.position_ned) == 3 and len(p.quaternion_xyzw) == 4
    assert len(p.joint_angles) == 4 and len(p.thrust) == 4
    assert len(p.disturbance_force_body) == 3 and p.depth_setpoint == 1.0
    assert np.isclose(np.linalg.norm(p.quaternion_xyzw), 1.0)
    with pytest.raises(AttributeError):
        p.label = "x"  # type: ignore[misc]
    ack(engine, "compare", CompareBody(enabled=True))
    wait_for(lambda: len(engine.latest_view().plants) == 3, timeout=5)
    assert [q.label for q in engine.latest_view().plants] == ["pid", "asmc", "ndo-asmc"]


def test_settings_from_environment():
    s = Settings.from_env(
        {"UVMS_PORT": "9001", "UVMS_VIEWER_PORT": "0", "UVMS_TELEMETRY_HZ": "20", "UVMS_HOST": ""}
    )
    assert (s.host, s.port, s.viewer_port, s.telemetry_hz) == ("127.0.0.1", 9001, 0, 20.0)
    assert Settings.from_env({}).scenario == "pool-depth"
    with pytest.raises(ValueError, match="UVMS_PORT"):
        Settings.from_env({"UVMS_PORT": "99999"})
    with pytest.raises(ValueError, match="UVMS_TELEMETRY_HZ"):
        Settings.from_env({"UVMS_TELEMETRY_HZ": "nan"})


def _gone(pid: int) -> bool:
    """No such process, or a zombie (nobody may reap it in a container)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except OSError:
        return True


def test_stop_ends_the_physics_process_and_later_commands_are_unavailable():
    e = Engine("pool-depth", start_paused=True)
    e.start()
    pid = e.pid
    assert e.alive and pid != os.getpid() and not _gone(pid)
    e.stop()
    assert not e.alive
    wait_for(lambda: _gone(pid), timeout=5)
    with pytest.raises(CommandError) as exc:
        e.submit("step", StepBody(steps=1)).result(timeout=5)
    assert exc.value.status == 503
    assert e.events.since(0)[-1]["ok"] is False  # logged like any rejection


def test_an_unknown_scenario_fails_at_construction():
    with pytest.raises(CommandError) as exc:
        Engine("no-such-scenario")
    assert exc.value.status == 404


def test_the_physics_process_exits_when_its_parent_dies():
    code = (
        "import os, sys\n"
        "from backend.engine import Engine\n"
        "if __name__ == '__main__':\n"
        "    e = Engine('pool-depth')\n"
        "    e.start()\n"
        "    print(e.pid, flush=True)\n"
        "    sys.stdin.read()\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    parent = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
        text=True,
    )  # fmt: skip
    try:
        child = int(parent.stdout.readline())
        assert not _gone(child)
    finally:
        parent.kill()
        parent.wait(10)
    wait_for(lambda: _gone(child), timeout=10)


def test_arguments_that_do_not_pickle_are_rejected_not_fatal(engine):
    with pytest.raises(CommandError) as exc:
        engine.submit("setpoints", SetpointsBody.model_construct(depth=lambda: 1.0)).result(5)
    assert exc.value.status == 422 and engine.alive
    assert ack(engine, "step", StepBody(steps=3))["ok"]


def test_a_batch_stopped_at_its_time_limit_with_steps_due_does_not_sleep():
    """Faster than the CPU can keep (or catching up), the loop runs again at once instead of
    sleeping until the next report: the highest time scale is the CPU's, not a duty cycle."""
    from multiprocessing import Pipe

    core = Core("pool-depth", 50.0)
    core.session.set_time_scale(100.0)
    now = time.perf_counter()
    core._anchor(now - 0.05)  # 50 ms of wall time at 100x: 5000 steps due
    assert core._behind(now)
    parent, child = Pipe()
    core._run_due(child)  # stops at BATCH_LIMIT_S or at the target
    k = core.session.k
    assert k > 0
    due = core._anchor_k + int((time.perf_counter() - core._anchor_wall) * 100.0 / core.dt)
    assert core._behind(time.perf_counter()) == (due > k)
    core.session.set_time_scale(1.0)
    core._anchor(time.perf_counter())
    assert not core._behind(time.perf_counter())  # on time: it may sleep
    parent.close()
    child.close()
