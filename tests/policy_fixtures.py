"""Policies for tests/test_policy_mode.py, loaded by the console as ``module:callable``
(`policy_fixtures:...`, the tests allow this module with UVMS_POLICY_MODULES)."""

from __future__ import annotations

import threading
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


RELEASE = threading.Event()
"""Set by tests/test_policy_hang.py to let the hanging policies' abandoned threads end."""


class SleepsLater(_Failing):
    """Blocks in C (no GIL) from `after_s` on, until `RELEASE`: a policy that sleeps forever."""

    def fail(self) -> Any:
        RELEASE.wait()
        return np.zeros(2)


class SpinsLater(_Failing):
    """A pure-Python infinite loop from `after_s` on (holds the GIL in slices)."""

    def fail(self) -> Any:
        while True:
            pass


class ExitsLater(_Failing):
    """Raises SystemExit (no Exception: it would end a loop that catches Exception)."""

    def fail(self) -> Any:
        raise SystemExit(3)


def builds_slowly(env: Any):
    """A factory that blocks until `RELEASE` before it returns a policy."""
    RELEASE.wait()
    return NdoAsmc(env)
