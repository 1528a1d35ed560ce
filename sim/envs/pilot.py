"""A policy flying a running simulation: the console's fourth controller mode in compare
(backend/session.py), on the same observation and the same command path as `HoverEnv`.

`Pilot` is `UVMSSimulation.pilot`: at every control tick, after the tick's sensing, the
simulation asks it for its action; it takes `HoverEnv.observation_of` of that simulation (one
implementation of the observation), calls the policy and returns ``(kind, clipped action)``,
which the simulation sends through `HoverController.normalised` and `_external`, exactly the
path of `HoverEnv.step` (`HoverEnv.apply`). A policy that raises, or returns NaN/inf or a
wrong shape, faults the pilot: it returns None from then on (the simulation's own channel
laws fly that tick and every later one) and `fault` says why; the simulation never sees the
exception. The policy's code (building the instance, each action) runs through `run`
(``run(fn, arg, what)``, what "build" or "act"): a direct call by default; the console passes
one with a wall-clock deadline (backend/policy_calls.py), so a policy that never answers raises
there and faults the pilot like one that raises, instead of stalling the loop.

A policy is given as a `PolicySpec`: ``module:callable`` (called with the env, it returns a
callable observation → action, as `sim.envs.policies.NdoAsmc` does) or a Stable-Baselines3
model file (``.zip``, the optional extra ``learn``). `check_model` validates a model file
without importing Stable-Baselines3 or torch (seconds to import): the file, the package's
presence and the saved observation and action shapes against the env's.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.envs.evaluate import Policy, PolicyFactory, load_policy
from sim.envs.hover import ACTIONS, OBS_NAMES, OBSERVER_NAMES, HoverEnv

SB3 = "stable_baselines3"

MODEL_MAX_UNPACKED = 512_000_000
"""Bytes a model file (.zip) may unpack to in all (a small MLP's is ~1 MB): beyond, refused."""
MODEL_MAX_DATA = 8_000_000
"""Bytes of a model file's ``data`` JSON (the saved spaces and settings, some kB)."""


def one_line(text: str, limit: int = 300) -> str:
    """`text` as one line of at most `limit` characters (an exception's message may hold
    newlines; the API's messages and the fault reasons are one line)."""
    return " ".join(text.split())[:limit]


Runner = Callable[[Callable[[Any], Any], Any, str], Any]
"""``run(fn, arg, what)`` → fn(arg): how a pilot calls the policy's code (module doc)."""


def direct(fn: Callable[[Any], Any], arg: Any, what: str = "act") -> Any:
    """The `Runner` that just calls."""
    return fn(arg)


@dataclass(frozen=True, slots=True)
class PolicySpec:
    """What to fly: `source` ``module:callable`` or a model file path (``.zip``); `algo` the
    model's Stable-Baselines3 class; `observer` and `action` as `HoverEnv`'s arguments (the
    observation with the observers' K̂, the channels' or the thrusters' commands)."""

    source: str
    algo: str = "PPO"
    observer: bool = False
    action: str = "channels"

    @property
    def is_model(self) -> bool:
        return Path(self.source).suffix == ".zip"

    @property
    def shapes(self) -> tuple[tuple[int], tuple[int]]:
        """(observation, action) shapes of the env this policy acts on."""
        n_obs = len(OBS_NAMES) + (len(OBSERVER_NAMES) if self.observer else 0)
        return (n_obs,), (2 if self.action == "channels" else 4,)


class PolicyError(ValueError):
    """A policy that cannot be flown; `missing`: a file or module that is not there."""

    def __init__(self, message: str, missing: bool = False) -> None:
        super().__init__(message)
        self.missing = missing


def check_model(spec: PolicySpec) -> None:
    """PolicyError unless `spec` names a model file Stable-Baselines3 can load, saved for
    this env's observation and action shapes (read from the archive's ``data`` JSON), and
    the library is installed (checked last: the file's checks need only zipfile and json)."""
    path = Path(spec.source)
    if not path.is_file():
        raise PolicyError(f"policy: no model file {spec.source!r}", missing=True)
    try:
        with zipfile.ZipFile(path) as z:
            # the sizes the archive declares bound what zipfile will unpack (it stops there and
            # checks the CRC), so a bomb is refused before anything is decompressed
            unpacked = sum(i.file_size for i in z.infolist())
            if unpacked > MODEL_MAX_UNPACKED:
                raise PolicyError(
                    f"policy: {path.name} unpacks to {unpacked / 1e6:.0f} MB, more than the "
                    f"{MODEL_MAX_UNPACKED / 1e6:.0f} MB a model file may"
                )
            if z.getinfo("data").file_size > MODEL_MAX_DATA:
                raise PolicyError(
                    f"policy: {path.name}'s data is {z.getinfo('data').file_size / 1e6:.0f} MB, "
                    f"more than the {MODEL_MAX_DATA / 1e6:.0f} MB a model's description may"
                )
            data = json.loads(z.read("data"))
        saved = tuple(
            tuple(json.loads(str(data[key]["_shape"])))
            for key in ("observation_space", "action_space")
        )
    except PolicyError:
        raise
    except (zipfile.BadZipFile, KeyError, TypeError, ValueError, OSError, RecursionError) as exc:
        raise PolicyError(
            f"policy: {path.name} is not a Stable-Baselines3 model ({type(exc).__name__})"
        ) from None
    for what, got, want in zip(("observation", "action"), saved, spec.shapes, strict=True):
        if got != want:
            raise PolicyError(
                f"policy: {path.name} was saved for {what} shape {list(got)}, this env's is "
                f"{list(want)} (observer={spec.observer}, action={spec.action!r})"
            )
    # last: the file is checked without the library (a bad file says so, installed or not)
    if importlib.util.find_spec(SB3) is None:
        raise PolicyError(
            "policy: a saved Stable-Baselines3 model needs the optional extra "
            "(pip install 'uvms-console[learn]'); stable_baselines3 is not installed"
        )


def factory_of(spec: PolicySpec) -> PolicyFactory:
    """The policy factory of `spec` (a model file: loaded here, seconds with torch's import;
    its inference on one thread, the physics process shares two cores). PolicyError if it
    cannot be had."""
    if spec.action not in ACTIONS:
        raise PolicyError(f"policy: action must be one of {', '.join(ACTIONS)}")
    if spec.is_model:
        check_model(spec)
        import torch

        torch.set_num_threads(1)
    elif ":" not in spec.source:
        raise PolicyError(f"policy {spec.source!r}: give module:callable or a model file (.zip)")
    else:
        module = spec.source.partition(":")[0]
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise PolicyError(f"policy {spec.source!r}: no module {module!r}", missing=True)
    try:
        return load_policy(spec.source, spec.algo)[1]
    except ValueError as exc:
        raise PolicyError(str(exc)) from None


class Pilot:
    """`UVMSSimulation.pilot`: the policy of `factory` flying `sim` (see the module's doc)."""

    def __init__(
        self, sim: Any, factory: PolicyFactory, spec: PolicySpec, run: Runner = direct
    ) -> None:
        self.spec = spec
        self.run = run
        self.env = HoverEnv(sim.scenario, action=spec.action, observer=spec.observer)
        self.env.sim = sim  # the env's view of the running simulation (channel_controllers...)
        self.policy: Policy = run(factory, self.env, "build")
        self.fault: str | None = None
        self.fault_t: float | None = None

    def action(self, sim: Any) -> np.ndarray:
        """The policy's clipped action on `sim`'s observation now (the observation taken
        here, the policy called through `run`); raises what the policy raises (or `run`:
        a late answer), ValueError for NaN/inf or a wrong shape (`HoverEnv.clip`)."""
        return self.env.clip(self.run(self.policy, self.env.observation_of(sim), "act"))

    def __call__(self, sim: Any) -> tuple[str, np.ndarray] | None:
        if self.fault is not None:
            return None
        try:
            a = self.action(sim)
        except Exception as exc:  # the policy's failure is the pilot's fault, never the loop's
            self.fault = one_line(f"{type(exc).__name__}: {exc}")
            self.fault_t = float(sim.t)
            return None
        return self.env.action_kind, a


def probe(sim: Any, factory: PolicyFactory, spec: PolicySpec, run: Runner = direct) -> None:
    """PolicyError unless a fresh policy of `factory` answers `sim`'s observation now (`sim`
    sensed: a throwaway copy) with a finite action of the env's shape."""
    try:
        Pilot(sim, factory, spec, run).action(sim)
    except Exception as exc:
        raise PolicyError(
            one_line(f"policy {spec.source!r}: {type(exc).__name__}: {exc}")
        ) from None
