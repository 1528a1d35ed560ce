"""`HoverVectorEnv`: B episodes of `HoverEnv` over seeds, Gymnasium's `VectorEnv`, on the batched
plant `sim.uvms.batch.BatchedUVMS` (B closed loops whose physics advance in one compiled call
between control and servo ticks).

Per step, for each member: the action as the second half of its control tick (`HoverEnv.apply`:
`UVMSSimulation.command`), then all members' `action_every` physics steps in one
`BatchedUVMS.step(None, n)` (the tick already done at that step is not repeated), then each
member's next tick's first half (`sense`) and its outcome (`HoverEnv.outcome`). Member i is
therefore `HoverEnv` reset with seed i's episode, step for step (tests/test_gym_vector.py).

The members advance in lockstep, so they are reset together: `reset(seed=s)` gives member i the
seed s + i (a list: one seed each). Autoreset (NEXT_STEP): when every member's episode has
ended, the next `step` resets them all with seeds drawn from the env's generator and returns
the first observations (reward 0). A member that terminates before the others (loss of control)
is held: its last observation, reward 0 and terminated again, until all have ended. All members
of a scenario truncate at the same step.

What is compiled: the plant and thruster lag of all members (the batch). The 100 Hz part
(sensors, filter, observers, references, the policy's action) is per member in Python.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sim.envs.hover import HoverEnv
from sim.uvms.config import UVMSScenario


class HoverVectorEnv(VectorEnv):
    """`num_envs` members of `HoverEnv(scenario, **kwargs)` (its action, observer, weights,
    termination options; no record)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self, num_envs: int, scenario: str | UVMSScenario = "pool-depth", **kwargs: Any
    ) -> None:
        from sim.uvms.batch import BatchedUVMS  # the batched plant (sim/uvms/batch.py)

        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if kwargs.get("record"):
            raise ValueError("HoverVectorEnv does not record; use HoverEnv(record=True)")
        self.env = HoverEnv(scenario, **kwargs)
        self.num_envs = int(num_envs)
        self.single_observation_space = self.env.observation_space
        self.single_action_space = self.env.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.batch = BatchedUVMS(self.env.scenario, self.num_envs)
        self._done = np.zeros(self.num_envs, dtype=bool)
        self._last = np.zeros((self.num_envs, *self.single_observation_space.shape))
        self._ended = False
        self._seeded = False
        self.seeds: list[int] = []

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """All members at t = 0. `seed`: s → member i runs seed s + i; a list: one each;
        None: the scenario's seed + i the first time, then seeds from the env's generator."""
        if options and "reset_mask" in options and not np.all(options["reset_mask"]):
            raise ValueError("the members step in lockstep: reset all of them or none")
        if seed is None and not self._seeded:
            seed = self.env.scenario.seed
        if isinstance(seed, list | tuple):
            if len(seed) != self.num_envs:
                raise ValueError(f"{len(seed)} seeds for {self.num_envs} envs")
            super().reset(seed=int(seed[0]))
            seeds = [int(s) for s in seed]
        else:
            super().reset(seed=seed)
            if seed is None:
                seed = int(self.np_random.integers(2**31 - 1 - self.num_envs))
            seeds = [int(seed) + i for i in range(self.num_envs)]
        self._seeded = True
        self.seeds = seeds
        self.batch.reset(seeds)
        for sim in self.batch.sims:
            sim.sense()
        self._done[:] = False
        self._ended = False
        obs = np.stack([self.env.observation_of(s) for s in self.batch.sims])
        self._last = obs
        return obs.copy(), {"seed": np.array(seeds)}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self._ended:  # NEXT_STEP autoreset: every member's episode had ended
            obs, info = self.reset()
            zeros = np.zeros(self.num_envs, dtype=bool)
            return obs, np.zeros(self.num_envs), zeros, zeros.copy(), info
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        rows = [self.env.clip(row) for row in a]  # ValueError for NaN/inf before any step
        env, sims = self.env, self.batch.sims
        live = ~self._done & ~self.batch.failed
        for i in np.flatnonzero(live):
            env.apply(sims[i], rows[i])
        lead = sims[int(np.flatnonzero(live)[0])] if live.any() else sims[0]
        n = min(env.action_every, env._n_steps - lead.k)
        self.batch.step(None, n)
        obs = self._last.copy()
        rewards = np.zeros(self.num_envs)
        term = self._done.copy()
        trunc = np.zeros(self.num_envs, dtype=bool)
        for i in np.flatnonzero(live):
            s = sims[i]
            if self.batch.failed[i]:
                term[i] = True
                rewards[i] = -env.loss_penalty(s.k)
                continue
            if s.k < env._n_steps:
                s.sense()
            obs[i], rewards[i], term[i], trunc[i], _ = env.outcome(s, rows[i])
        self._done |= term | trunc
        self._last = obs
        self._ended = bool(self._done.all())
        return obs.copy(), rewards, term, trunc, {"t_s": np.array([s.t for s in sims])}
