"""Policies for tests/test_policy_mode.py, loaded by the console as ``module:callable``
(`policy_fixtures:...`, the tests allow this module with UVMS_POLICY_MODULES)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.envs.policies import NdoAsmc


class _Failing(NdoAsmc):
    """NDO-ASMC until sim time `after_s`, then `fail()`."""

    after_s = 0.5

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if obs[-1] >= self.after_s:
            return self.fail()
        return super().__call__(obs)

    def fail(self) -> Any:
        raise NotImplementedError


class RaisesLater(_Failing):
    def fail(self) -> Any:
        raise RuntimeError("the policy broke")


class NanLater(_Failing):
    def fail(self) -> Any:
        return np.array([np.nan, 0.0])


def wrong_shape(env: Any):
    """A factory whose policy answers three numbers for a two-channel action."""
    return lambda obs: np.zeros(3)


not_callable = 3
