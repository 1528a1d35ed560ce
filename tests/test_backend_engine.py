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

from backend.commands import SetpointsBody
from backend.engine import SUBSCRIBER_QUEUE, Engine, Subscriber
from backend.session import CommandError, ViewState
from backend.settings import Settings
from backend.telemetry import CHANNELS, Frame
from sim.uvms.disturbance_specs import CurrentSpec, StepSpec

COL = {name: i for i, name in enumerate(CHANNELS)}


def wait_for(pred, timeout: float = 20.0, every: float = 0.01) -> None:
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError("condition not reached in time")
        time.sleep(every)


def ack(engine: Engine, name: str, target: str, *args, **kwargs) -> dict:
    return engine.submit(name, target, *args, **kwargs).result(timeout=30)


def q(engine: Engine, target: str, *args):
    """A query answered by the physics process (or the local session)."""
    return engine.submit("query", target, *args, logged=False).result(timeout=30)


def health(engine: Engine) -> dict:
    return q(engine, "engine.health")


@pytest.fixture
def engine():
    e = Engine("pool-depth", telemetry_hz=50, start_paused=True)
    e.start()
    yield e
    e.stop()


def test_step_while_paused_is_exact_and_reset_returns_to_zero(engine):
    t0 = q(engine, "t")
    a = ack(engine, "step", "step_n", 1234)
    assert a["ok"] and a["applied_at_sim_time"] == t0
    assert q(engine, "k") == round(t0 * 1000) + 1234
    assert q(engine, "t") == pytest.approx(t0 + 1.234, abs=1e-12)
    assert engine.status.k == q(engine, "k")  # the acknowledgement updated the parent's copy
    time.sleep(0.05)  # paused: time does not move
    assert q(engine, "t") == pytest.approx(t0 + 1.234, abs=1e-12)
    ack(engine, "reset", "reset")
    assert q(engine, "t") == 0.0 and q(engine, "k") == 0


def test_step_while_running_is_rejected_and_logged(engine):
    ack(engine, "start", "set_running", True)
    with pytest.raises(CommandError) as exc:
        ack(engine, "step", "step_n", 10)
    assert exc.value.status == 409
    last = engine.events.since(0)[-1]
    assert last["command"] == "step" and last["ok"] is False and last["status"] == 409


def test_setpoint_change_moves_depth_toward_it(engine):
    ack(engine, "step", "step_n", 3000)
    depth0 = q(engine, "rows")[0][2][COL["depth_m"]]
    body = SetpointsBody(depth=3.0)
    ack(engine, "setpoints", "set_setpoints", **body.model_dump(exclude_none=True))
    for _ in range(12):
        ack(engine, "step", "step_n", 1000)
    depth = q(engine, "rows")[0][2][COL["depth_m"]]
    assert depth0 < 1.3 and depth > 2.5, (depth0, depth)


def test_as_fast_as_possible_runs_and_still_takes_commands(engine):
    ack(engine, "time_scale", "set_time_scale", None)
    ack(engine, "start", "set_running", True)
    wait_for(lambda: q(engine, "t") > 1.0)
    a = ack(engine, "setpoints", "set_setpoints", depth=2.0)
    assert a["applied_at_sim_time"] > 1.0
    assert q(engine, "setpoints")["depth"] == 2.0
    h = health(engine)
    assert h["late_ticks"] == 0 and h["overruns"] == 0  # not counted here


def test_compare_mode_shares_the_disturbance_realisation(engine):
    ack(engine, "setpoints", "set_setpoints", depth=2.0)
    a = ack(engine, "compare", "set_compare", True)
    assert a["result"]["plants"] == ["pid", "asmc", "ndo-asmc"]
    # restarted with the operator state
    assert q(engine, "t") == 0.0 and q(engine, "setpoints")["depth"] == 2.0
    ack(engine, "add", "add_disturbance", CurrentSpec(kind="current", mean=(0.2, 0, 0)))
    ack(engine, "add", "add_disturbance", StepSpec(kind="step", axis="Z", magnitude=15))
    ack(engine, "step", "step_n", 3000)
    got = q(engine, "rows")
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
    # the operator state survives turning compare off again (restart at t = 0)
    a = ack(engine, "compare", "set_compare", False)
    assert len(a["result"]["plants"]) == 1 and q(engine, "t") == 0.0
    assert {d["kind"] for d in q(engine, "disturbances")} >= {"current", "step"}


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
    assert frames[-1].health["dropped_frames"] > 0


def test_a_blocked_tick_is_caught_up_and_counted_as_late(engine):
    ack(engine, "start", "set_running", True)
    wait_for(lambda: q(engine, "t") > 0.05)
    ack(engine, "block", "engine.stall", 0.3)  # the physics loop is stuck for 300 ms
    k_after_block = q(engine, "k")
    # catch-up: the ~300 steps that fell due during the block all run, each counted late
    wait_for(lambda: q(engine, "k") > k_after_block + 300)
    h = health(engine)
    assert h["late_ticks"] >= 250 and h["resyncs"] == 0
    # the parent's Prometheus counters follow what the physics process reports
    wait_for(lambda: engine.metrics.late._value.get() >= 250, timeout=5)
    # falling more than 1 s behind re-anchors the clock instead
    ack(engine, "block", "engine.stall", 1.2)
    wait_for(lambda: health(engine)["resyncs"] == 1, timeout=5)
    wait_for(lambda: engine.metrics.resyncs._value.get() == 1, timeout=5)


def test_inline_commands_without_a_thread():
    e = Engine("pool-depth", start_paused=True)
    assert not e.alive
    a = e.submit("step", "step_n", 5).result(timeout=1)
    assert a["ok"] and q(e, "k") == 5 and e.status.k == 5


def test_latest_view_is_an_immutable_snapshot(engine):
    view = engine.latest_view()
    assert isinstance(view, ViewState) and len(view.plants) == 1 and not view.compare
    p = view.plants[0]
    assert len(p.position_ned) == 3 and len(p.quaternion_xyzw) == 4
    assert len(p.joint_angles) == 4 and len(p.thrust_actual) == 4 and p.thrust == p.thrust_actual
    assert len(p.disturbance_force_body) == 3 and p.depth_setpoint == 1.0
    assert np.isclose(np.linalg.norm(p.quaternion_xyzw), 1.0)
    with pytest.raises(AttributeError):
        p.label = "x"  # type: ignore[misc]
    ack(engine, "compare", "set_compare", True)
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
        e.submit("step", "step_n", 1).result(timeout=5)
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
        engine.submit("setpoints", "set_setpoints", depth=lambda: 1.0).result(timeout=5)
    assert exc.value.status == 422 and engine.alive
    assert ack(engine, "step", "step_n", 3)["ok"]
