"""A saved policy as compare mode's fourth controller (issue 22; backend/policy.py): it flies
through the gym env's observation and command path, so NDO-ASMC as a policy is the built-in
NDO-ASMC plant; a policy that raises or returns NaN faults to a hold and the session goes on;
bad loads are 4xx."""

from __future__ import annotations

import importlib.util
import pickle

import numpy as np
import pytest

from backend.commands import CompareBody, PolicyBody, StepBody
from backend.messages import Command
from backend.physics import Core
from backend.responses import State
from backend.session import CommandError, Session
from sim.uvms.simulation import RECORD_COLUMNS

COL = {c: i for i, c in enumerate(RECORD_COLUMNS)}
NDO = "sim.envs.policies:NdoAsmc"


def _load(s: Session, source: str) -> dict:
    """`Session.load_policy` as the command applies it with the body's defaults (a model file
    by its resolved path, as the route passes it on)."""
    defaults = PolicyBody(source="m:f").kwargs()
    return s.load_policy(**{**defaults, "source": source})


def _steps(core: Core, n: int) -> None:
    for i in range(0, n, 1000):
        reply = core.apply(Command(0, "step", StepBody(steps=min(1000, n - i))))
        assert reply.ok, reply


def test_ndo_asmc_as_a_policy_flies_as_the_built_in_ndo_asmc_plant():
    core = Core("pool-depth", start_paused=True)
    s = core.session
    assert _load(s, NDO)["state"] == "ready"
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    assert [label for label, _ in s.plants] == ["pid", "asmc", "ndo-asmc", "policy"]
    plants = dict(s.plants)
    ndo, pol = plants["ndo-asmc"], plants["policy"]
    assert pol.pilot is not None and ndo.pilot is None
    worst = 0.0
    for _ in range(30):  # 3 s: the descent to the setpoint and the hold
        _steps(core, 100)
        a, b = np.array(ndo.record_row()), np.array(pol.record_row())
        assert a[COL["t_s"]] == b[COL["t_s"]]
        for col in ("depth_m", "heading_deg", "w_mps", "pitch_deg"):
            worst = max(worst, abs(a[COL[col]] - b[COL[col]]))
        np.testing.assert_allclose(pol.plant.q, ndo.plant.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(pol.plant.v, ndo.plant.v, rtol=0, atol=1e-9)
    assert worst <= 1e-9
    # and it moved: the descent to the scenario's setpoint is no trajectory of zeros
    assert abs(ndo.plant.q[2] - plants["pid"].plant.q[2]) > 1e-4
    # the score has four entries, the policy's equal to NDO-ASMC's
    score = State.model_validate(s.state()).comparison.since_compare.plants
    assert set(score) == {"pid", "asmc", "ndo-asmc", "policy"}
    assert score["policy"].depth_rms_m == pytest.approx(score["ndo-asmc"].depth_rms_m, abs=1e-9)
    assert score["policy"].samples == score["ndo-asmc"].samples > 0


def test_the_policy_plant_is_not_flown_by_its_own_laws():
    """Guard for the test above: without the pilot the policy plant would be NDO-ASMC by
    construction; a policy of another law makes it differ."""
    core = Core("pool-depth", start_paused=True)
    s = core.session
    _load(s, "sim.envs.policies:Pid")
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    _steps(core, 2000)
    plants = dict(s.plants)
    pol, pid, ndo = plants["policy"], plants["pid"], plants["ndo-asmc"]
    np.testing.assert_allclose(pol.plant.q, pid.plant.q, rtol=0, atol=1e-9)
    assert abs(pol.plant.q[2] - ndo.plant.q[2]) > 1e-4


@pytest.mark.parametrize("source", ["policy_fixtures:RaisesLater", "policy_fixtures:NanLater"])
def test_a_policy_that_raises_or_returns_nan_faults_to_a_hold(source):
    core = Core("pool-depth", start_paused=True)
    s = core.session
    s.record_rows = True
    _load(s, source)
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    _steps(core, 1000)  # it fails at 0.5 s
    state = State.model_validate(s.state())
    assert state.policy is not None and state.policy.fault is not None
    assert state.policy.fault.at == pytest.approx(0.5)
    assert ("RuntimeError" if "Raises" in source else "finite") in state.policy.fault.reason
    pol = dict(s.plants)["policy"]
    # the plant goes on, on its own laws, holding the depth it measured at the fault
    assert "policy" not in s.faults and pol.pilot.fault is not None
    held = pol.hover.depth_ref.target
    assert held == pytest.approx(float(pol.estimator.state[0]), abs=0.05)
    assert pol.hover.surge_setpoint == 0.0
    score_at_fault = state.comparison.since_compare.plants["policy"].samples
    _steps(core, 2000)
    assert s.t == pytest.approx(3.0) and not s.faults
    assert np.all(np.isfinite(pol.plant.q)) and abs(pol.plant.q[2] - held) < 0.2
    state = State.model_validate(s.state())
    score = state.comparison.since_compare
    assert score.plants["policy"].samples == score_at_fault  # its score stopped at the fault
    assert score.plants["ndo-asmc"].samples > score_at_fault
    assert "policy" not in score.best.values()
    # the recording has the fault as a session event
    from backend.messages import SessionEvent

    events = [e for e in s.recorded if isinstance(e, SessionEvent)]
    assert [e.kind for e in events] == ["policy_fault"]
    # a reset flies a fresh instance again
    s.reset()
    assert s.state()["policy"]["fault"] is None and dict(s.plants)["policy"].pilot.fault is None


@pytest.mark.parametrize(
    ("source", "status", "says"),
    [
        ("no_such_module_xyz:f", 404, "no module"),
        ("sim.envs.policies:Nope", 422, "Nope"),
        ("policy_fixtures:not_callable", 422, "not callable"),
        ("policy_fixtures:wrong_shape", 422, "shape (2,)"),
        ("nocolon", 422, "module:callable"),
        ("/tmp/none-such.zip", 404, "no model file"),
    ],
)
def test_bad_loads_are_4xx_and_change_nothing(source, status, says):
    s = Session("pool-depth")
    with pytest.raises(CommandError) as err:
        s.load_policy(source, "PPO", False, "channels")
    assert err.value.status == status and says in err.value.message
    assert s.state()["policy"] is None


def test_load_while_compare_is_on_is_a_conflict():
    s = Session("pool-depth")
    s.set_compare(True)
    with pytest.raises(CommandError) as err:
        _load(s, NDO)
    assert err.value.status == 409


def test_the_restart_snapshot_carries_the_policy():
    core = Core("pool-depth", start_paused=True)
    s = core.session
    _load(s, NDO)
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    _steps(core, 500)
    snap = pickle.loads(pickle.dumps(s.snapshot()))
    assert snap.policy is not None and snap.policy.source == NDO
    other = Session("pool-depth")
    other.restore(snap)
    assert other.state()["policy"]["state"] == "ready"
    pol = dict(other.plants)["policy"]
    assert pol.pilot is not None and pol.t == pytest.approx(0.5)
    for _ in range(500):
        other.step()
    assert "policy" not in other.scored_out() and np.all(np.isfinite(pol.plant.q))


def _untrained_ppo(path, observer: bool = False):
    from stable_baselines3 import PPO

    from sim.envs.hover import HoverEnv

    env = HoverEnv("pool-depth", observer=observer)
    PPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=0, device="cpu").save(path)


SB3 = importlib.util.find_spec("stable_baselines3") is not None


@pytest.mark.skipif(not SB3, reason="stable-baselines3 is the optional extra 'learn'")
def test_a_saved_sb3_model_loads_in_the_background_and_flies(tmp_path):
    path = tmp_path / "ppo.zip"
    _untrained_ppo(path)
    core = Core("pool-depth", start_paused=True)
    s = core.session
    # saved for another observation shape: refused before anything loads
    _untrained_ppo(tmp_path / "obs19.zip", observer=True)
    with pytest.raises(CommandError) as err:
        _load(s, str(tmp_path / "obs19.zip"))
    assert err.value.status == 422 and "observation shape [19]" in err.value.message
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(CommandError) as err:
        _load(s, str(tmp_path / "junk.zip"))
    assert err.value.status == 422 and "not a Stable-Baselines3 model" in err.value.message
    assert _load(s, str(path))["state"] == "loading"
    with pytest.raises(CommandError) as err:  # compare waits for it
        s.set_compare(True)
    assert err.value.status == 409
    s.policy._thread.join(120)
    s.step()
    assert s.state()["policy"]["state"] == "ready", s.state()["policy"]
    assert core.apply(Command(0, "compare", CompareBody(enabled=True))).ok
    _steps(core, 300)
    pol = dict(s.plants)["policy"]
    assert pol.pilot is not None and pol.pilot.fault is None and np.all(np.isfinite(pol.plant.q))


# the REST boundary ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def policy_client(tmp_path_factory):
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.settings import PolicySettings, Settings

    models = tmp_path_factory.mktemp("policies")
    (models / "junk.zip").write_bytes(b"not a zip")
    app = create_app(Settings(viewer_port=0, start_paused=True))
    app.state.policy_settings = PolicySettings(
        dir=models, modules=("sim.envs.policies", "policy_fixtures")
    )
    with TestClient(app) as c:
        yield c


@pytest.mark.parametrize(
    ("source", "status", "says"),
    [
        ("os:system", 422, "not one UVMS_POLICY_MODULES allows"),
        ("sim.envs.policiesx:NdoAsmc", 422, "not one UVMS_POLICY_MODULES allows"),
        ("none-such.zip", 404, "no model file"),
        ("../x.zip", 422, "String should match pattern"),
        ("policy_fixtures:wrong_shape", 422, "shape (2,)"),
        ("sim.envs.policies:Nope", 422, "Nope"),
    ],
)
def test_bad_loads_over_rest_are_4xx_with_one_line_and_logged(policy_client, source, status, says):
    c = policy_client
    r = c.put("/api/policy", json={"source": source})
    assert r.status_code == status, r.text
    assert says in r.json()["message"] and "\n" not in r.json()["message"]
    last = c.get("/api/events").json()["events"][-1]
    assert last["command"] == "policy" and last["ok"] is False
    assert c.get("/api/state").json()["policy"] is None


def test_a_policy_over_rest_flies_in_compare_and_its_fault_is_an_event(policy_client):
    from waiting import wait_for

    c = policy_client
    r = c.put("/api/policy", json={"source": "policy_fixtures:RaisesLater"})
    assert r.status_code == 200, r.text
    assert r.json()["result"]["state"] == "ready" and r.json()["result"]["label"] == "policy"
    assert c.put("/api/compare", json={"enabled": True}).json()["result"]["plants"] == [
        "pid", "asmc", "ndo-asmc", "policy",
    ]  # fmt: skip
    assert c.put("/api/policy", json={"source": NDO}).status_code == 409  # compare is on
    for _ in range(2):
        assert c.post("/api/step", json={"steps": 500}).status_code == 200
    state = c.get("/api/state").json()
    assert state["policy"]["fault"]["at"] == pytest.approx(0.5)
    assert set(state["comparison"]["since_compare"]["plants"]) >= {"policy"}
    events = wait_for(
        lambda: [
            e for e in c.get("/api/events").json()["events"] if e["command"] == "policy_fault"
        ],
        timeout=30,
    )
    assert "the policy broke" in events[0]["message"]
    assert c.post("/api/step", json={"steps": 100}).status_code == 200  # the session goes on
    assert c.put("/api/compare", json={"enabled": False}).status_code == 200
    assert c.delete("/api/policy").status_code == 200
    assert c.get("/api/state").json()["policy"] is None
