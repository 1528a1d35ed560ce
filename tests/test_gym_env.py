"""uvms/Hover-v0 (sim/envs): Gymnasium's checker, seeding, bad actions, and the paper's
controllers as policies giving `uvms run`'s metrics."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim.envs  # noqa: F401  (registers uvms/Hover-v0)
from sim.envs.hover import OBS_NAMES, OBSERVER_NAMES, HoverEnv
from sim.envs.policies import BASELINES, NdoAsmc
from sim.scenario import load_scenario, with_seed
from sim.uvms.report import run_one


def _short(name: str, duration: float, settle: float):
    sc = load_scenario(name)
    sim_ = sc.simulation.model_copy(update={"duration": duration, "settle_time": settle})
    return sc.model_copy(update={"simulation": sim_})


def _episode(env, policy, seed: int, n: int | None = None):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    done = False
    while not done and (n is None or len(rewards) < n):
        obs, r, term, trunc, _ = env.step(policy(obs))
        out.append(obs)
        rewards.append(r)
        done = term or trunc
    return np.array(out), np.array(rewards), term, trunc


def test_make_and_check_env():
    env = gym.make("uvms/Hover-v0", scenario="pool-depth", observer=True)
    assert env.observation_space.shape == (len(OBS_NAMES) + len(OBSERVER_NAMES),)
    check_env(env.unwrapped, skip_render_check=True)
    thr = gym.make("uvms/Hover-v0", scenario="pool-depth", action="thrusters")
    assert thr.action_space.shape == (4,)
    check_env(thr.unwrapped, skip_render_check=True)


def test_same_seed_same_episode_other_seed_other_noise():
    env = HoverEnv(_short("sea", 1.0, 0.0))
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (100, 2))

    def replay(seed: int):
        it = iter(actions)
        return _episode(env, lambda _o: next(it), seed)

    a1, r1, *_ = replay(5)
    a2, r2, *_ = replay(5)
    a3, _, *_ = replay(6)
    assert np.array_equal(a1, a2) and np.array_equal(r1, r2)
    assert not np.array_equal(a1, a3)  # the seed drives the sensor noise and the sea
    assert env.seed_used == 6


def test_truncated_at_the_scenario_end_and_rewards_penalise_error():
    env = HoverEnv(_short("pool-depth", 0.5, 0.0))
    obs, rewards, term, trunc = _episode(env, lambda o: np.zeros(2), 1)
    assert trunc and not term and len(rewards) == 50  # 0.5 s at 100 Hz
    assert obs[-1][OBS_NAMES.index("t_s")] == pytest.approx(0.5)
    assert np.all(rewards <= 0.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_loss_of_control_terminates():
    env = HoverEnv(_short("pool-depth", 20.0, 0.0))
    # full thrust down: the depth error passes the 0.5 m alert limit, held 0.5 s
    _, rewards, term, trunc = _episode(env, lambda o: np.array([1.0, 0.0]), 1)
    assert term and not trunc
    assert env.sim.monitor.active
    # the steps left cost what the alert limits would (0.5 m, 15 deg, full actions): 34.02 a
    # step; so ending early never pays (a negative reward per step would otherwise reward it)
    left = 2000 - len(rewards)  # 20 s at 100 Hz
    assert 0 < left < 2000
    assert env.loss_penalty(env.sim.k) == pytest.approx(100.0 + left * 34.02)
    assert rewards[-1] <= -(100.0 + left * 34.02)


def test_bad_actions_clipped_or_refused_and_env_goes_on():
    env = HoverEnv(_short("pool-depth", 1.0, 0.0))
    env.reset(seed=2)
    k = env.sim.k
    for bad in ([math.nan, 0.0], [0.0, math.inf], [-math.inf, 1.0]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    assert env.sim.k == k  # nothing stepped
    # out of range: clipped to the limit, the same step as the limit itself
    o_big, r_big, *_ = env.step(np.array([50.0, -7.0]))
    assert env.sim.hover.wrench[2] == pytest.approx(env.channel_limits[0])
    env.reset(seed=2)
    o_lim, r_lim, *_ = env.step(np.array([1.0, -1.0]))
    assert np.array_equal(o_big, o_lim) and r_big == r_lim


@pytest.mark.parametrize("mode", ["pid", "asmc", "ndo-asmc"])
def test_baselines_as_policies_give_uvms_runs_metrics(mode):
    """Same scenario and seed: the policy's episode has `uvms run`'s metrics. Equal to 1e-9
    relative, not bit for bit: the action is τ/τ_max and the env applies a·τ_max (one
    rounding)."""
    sc = _short("pool-depth", 6.0, 1.0)
    env = HoverEnv(sc, record=True)
    _, _, term, trunc = _episode(env, BASELINES[mode](env), 11)
    assert trunc and not term
    got = env.episode_metrics()
    want, _ = run_one(with_seed(sc, 11), mode, None)
    assert set(got) == set(want)
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=1e-9, atol=1e-12, err_msg=k)
    # and the laws differ: the test can tell controllers apart
    if mode == "pid":
        other, _ = run_one(with_seed(sc, 11), "ndo-asmc", None)
        assert other["depth_error_rms_m"] != pytest.approx(got["depth_error_rms_m"], rel=1e-6)


def test_policy_restarts_on_a_new_episode():
    env = HoverEnv(_short("pool-depth", 0.3, 0.0))
    pol = NdoAsmc(env)
    a, *_ = _episode(env, pol, 4)
    b, *_ = _episode(env, pol, 4)
    assert np.array_equal(a, b)
