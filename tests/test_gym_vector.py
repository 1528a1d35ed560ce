"""HoverVectorEnv (sim/envs/vector.py): B members on the batched plant, each the single env of
its seed step for step. Needs sim/uvms/batch.py (the `batch` branch's BatchedUVMS): skipped
without it."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("sim.uvms.batch")

from sim.envs.hover import HoverEnv
from sim.envs.vector import HoverVectorEnv
from sim.scenario import load_scenario


def _short(name: str, duration: float):
    sc = load_scenario(name)
    return sc.model_copy(
        update={"simulation": sc.simulation.model_copy(update={"duration": duration})}
    )


@pytest.mark.parametrize("action", ["channels", "thrusters"])
def test_vector_env_equals_the_single_env_per_seed(action):
    sc = _short("sea", 0.6)
    B = 3
    venv = HoverVectorEnv(B, sc, action=action, observer=True)
    env = HoverEnv(sc, action=action, observer=True)
    rng = np.random.default_rng(1)
    width = venv.single_action_space.shape[0]
    actions = rng.uniform(-1.2, 1.2, (60, B, width))
    obs, info = venv.reset(seed=40)
    assert list(info["seed"]) == [40, 41, 42]
    vo, vr, vterm, vtrunc = [obs], [], [], []
    for a in actions:
        o, r, te, tr, _ = venv.step(a)
        vo.append(o)
        vr.append(r)
        vterm.append(te)
        vtrunc.append(tr)
    assert np.all(vtrunc[-1]) and not np.any(vterm[-1])
    for i in range(B):
        o, _ = env.reset(seed=40 + i)
        np.testing.assert_array_equal(o, vo[0][i])
        for k, a in enumerate(actions):
            o, r, te, tr, _ = env.step(a[i])
            np.testing.assert_array_equal(o, vo[k + 1][i])
            assert r == vr[k][i] and te == vterm[k][i] and tr == vtrunc[k][i]
    # the members differ (their seeds drive the sea and the sensor noise)
    assert not np.array_equal(vo[-1][0], vo[-1][1])
    # NEXT_STEP autoreset: every episode ended, the next step starts new ones at t = 0
    o, r, te, tr, info = venv.step(actions[0])
    assert np.all(o[:, -3] == 0.0) and not te.any() and not tr.any()  # t_s column
    assert set(info["seed"]).isdisjoint({40, 41, 42})


def test_vector_env_refuses_bad_actions_and_goes_on():
    venv = HoverVectorEnv(2, _short("pool-depth", 0.3))
    venv.reset(seed=0)
    bad = np.zeros((2, 2))
    bad[1, 0] = math.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    o, *_ = venv.step(np.full((2, 2), 5.0))  # clipped
    assert o.shape == (2, venv.single_observation_space.shape[0])
