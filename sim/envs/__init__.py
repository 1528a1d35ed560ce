"""Gymnasium environments of the full plant (needs the `gymnasium` package).

Importing this package registers ``uvms/Hover-v0`` (hover.py: `HoverEnv`); the paper's
controllers as policies are in policies.py, episode runners in evaluate.py.
"""

from __future__ import annotations

import gymnasium as gym

from sim.envs.hover import ACTIONS, OBS_NAMES, OBSERVER_NAMES, HoverEnv, RewardWeights

ENV_ID = "uvms/Hover-v0"

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="sim.envs.hover:HoverEnv")

__all__ = ["ACTIONS", "ENV_ID", "OBSERVER_NAMES", "OBS_NAMES", "HoverEnv", "RewardWeights"]
