"""The loaded policy of a session: compare mode's fourth plant (`sim.envs.pilot`).

A pilot (or admin) loads a policy while compare is off (`PUT /api/policy`); from the next
compare on it flies one more plant beside PID, ASMC and NDO-ASMC, a copy of the vehicle in its
state then like the others, scored by backend/comparison.py like them. Its plant's channel
controllers are the default mode's (NDO-ASMC), run on as observers while the policy commands
(`ChannelController.external`), so a fault hands over to them bumplessly.

Loading: a ``module:callable`` is imported, built and asked once (on a throwaway copy of the
plant) here, so a bad one is a 4xx; a model file is checked here (file, Stable-Baselines3
installed, saved shapes: no torch import) and then loaded in a thread (torch's import takes
seconds, which the physics loop must not stand still for): state ``loading`` until it is
``ready`` (or ``failed``, with the reason; compare cannot start with it meanwhile).

Faults: a policy that raises or returns NaN, inf or a wrong shape faults to a hold: that
plant's own laws fly from that tick on, holding the depth and heading it measures (surge 0, as
the failsafe's hold); its score stops there; the state says ``fault`` with the reason and the
time, the event log gets a ``policy`` event and the recording a ``policy_fault`` one. The
session goes on. A reset or the next compare on flies the policy again from a fresh instance.

Deadlines (backend/policy_calls.py): every call into the policy's code, importing and probing
a module policy at load, building an instance at attach, each control tick's action, runs on a
worker thread with a wall-clock deadline (`BUILD_DEADLINE_S`, `ACT_DEADLINE_S`). A late one is
a 4xx at load and a fault to the hold in flight (reason "the policy did not answer within
..."), so a policy that hangs stalls the loop of the other plants at most once, for one
deadline. Its thread is abandoned (stopped if it spins in Python, left if it blocks); with
`MAX_ABANDONED` such threads alive the process refuses to load (503) or fly (a fault at once)
a policy until it restarts.

The restart snapshot carries the `PolicySpec` (`Session.snapshot`); a restarted process
loads it again and attaches a fresh instance to the restored policy plant (a policy's own
internal state, e.g. a recurrent one's memory, is not carried).
"""

from __future__ import annotations

import logging
import math
import threading
from typing import Any

from backend import policy_calls
from backend.policy_calls import DeadlineRunner
from sim.control.channel import CHANNELS, DEFAULT_MODE, POLICY_MODE
from sim.envs.pilot import (
    Pilot,
    PolicyError,
    PolicySpec,
    check_model,
    factory_of,
    one_line,
    probe,
)
from sim.uvms.config import DEPTH_RANGE
from sim.uvms.simulation import UVMSSimulation

log = logging.getLogger("uvms.policy")


class PolicyUnavailable(PolicyError):
    """No policy can be loaded now: too many earlier policy calls are stuck (a 503)."""


class PolicySlot:
    """The session's policy: its spec, its factory once loaded, its state and fault."""

    def __init__(self) -> None:
        self.spec: PolicySpec | None = None
        self.factory: Any = None
        self.state = "none"  # none | loading | ready | failed
        self.reason: str | None = None
        self.fault: dict[str, Any] | None = None  # {"reason", "at"} of the flying instance
        self._thread: threading.Thread | None = None
        self._box: dict[str, Any] = {}  # the loading thread's result: "done" → (factory, error)

    # loading ---------------------------------------------------------------------------
    def load(self, spec: PolicySpec, sim: UVMSSimulation, scenario: Any, fast: bool) -> None:
        """Load `spec` to fly `scenario`'s plants (PolicyError: not loaded, nothing changed);
        a callable is imported and probed on a copy of `sim` in its state now, each within
        `BUILD_DEADLINE_S`; `PolicyUnavailable` when too many policy threads are stuck."""
        busy = policy_calls.at_limit()
        if busy is not None:
            raise PolicyUnavailable(busy)
        if spec.is_model:
            check_model(spec)
            scratch = sensed_copy(sim, scenario, fast)
            self._start(spec, scratch)
            return
        scratch = sensed_copy(sim, scenario, fast)
        try:
            factory = DeadlineRunner()(lambda _: factory_of(spec), None, "build")
        except PolicyError:
            raise
        except Exception as exc:  # its import raised, or hung: the load's fault, one line
            raise PolicyError(
                one_line(f"policy {spec.source!r}: {type(exc).__name__}: {exc}")
            ) from None
        probe(scratch, factory, spec, DeadlineRunner(act_s=policy_calls.BUILD_DEADLINE_S))
        self._set(spec, factory, "ready", None)

    def _start(self, spec: PolicySpec, scratch: UVMSSimulation) -> None:
        self._set(spec, None, "loading", None)
        box: dict[str, Any] = {}

        def work() -> None:
            try:
                factory = factory_of(spec)
                probe(scratch, factory, spec, DeadlineRunner(act_s=policy_calls.BUILD_DEADLINE_S))
                box["done"] = (factory, None)
            except Exception as exc:  # reported as the slot's state, never raised
                box["done"] = (None, one_line(str(exc)))

        thread = threading.Thread(target=work, name="policy-load", daemon=True)
        self._thread, self._box = thread, box
        thread.start()

    def poll(self) -> bool:
        """Take a finished load (the physics loop, every step: cheap); True if the state
        changed."""
        t = self._thread
        if t is None or t.is_alive():
            return False
        self._thread = None
        factory, error = self._box.get("done", (None, "the loader stopped"))
        if error is None:
            self._set(self.spec, factory, "ready", None)
        else:
            self._set(self.spec, None, "failed", error)
            log.error("policy %s failed to load: %s", self.spec, error)
        return True

    def _set(self, spec: PolicySpec | None, factory: Any, state: str, reason: str | None) -> None:
        self.spec, self.factory, self.state, self.reason = spec, factory, state, reason
        self.fault = None

    def unload(self) -> None:
        self._thread = None  # a load still running is dropped when it ends
        self._set(None, None, "none", None)

    @property
    def ready(self) -> bool:
        return self.state == "ready"

    # flying ------------------------------------------------------------------------------
    def attach(self, sim: UVMSSimulation) -> UVMSSimulation:
        """`sim` flown by a fresh instance of the policy (its channels in the default mode,
        bumpless); a policy whose construction raises faults at once."""
        for channel in CHANNELS:
            if sim.modes()[channel] != DEFAULT_MODE:
                sim.set_mode(channel, DEFAULT_MODE)
        self.fault = None
        busy = policy_calls.at_limit()
        if busy is not None:
            sim.pilot = None
            self._faulted(sim, busy)
            return sim
        try:
            sim.pilot = Pilot(sim, self.factory, self.spec, DeadlineRunner())
        except Exception as exc:
            sim.pilot = None
            self._faulted(sim, one_line(f"{type(exc).__name__}: {exc}"))
        return sim

    def check(self, sim: UVMSSimulation) -> dict[str, Any] | None:
        """After a step of the policy plant: its pilot's fault, new since the last check,
        turned into the hold (returned: {"reason", "at"}); None otherwise."""
        pilot = sim.pilot
        if pilot is None or pilot.fault is None or self.fault is not None:
            return None
        return self._faulted(sim, pilot.fault, pilot.fault_t)

    def _faulted(self, sim: UVMSSimulation, reason: str, at: float | None = None) -> dict:
        hold(sim)
        self.fault = {"reason": reason, "at": float(sim.t if at is None else at)}
        log.error("policy plant holds at t = %.3f s: %s", self.fault["at"], reason)
        return self.fault

    def public(self) -> dict[str, Any] | None:
        """The state's `policy` (None: no policy loaded)."""
        if self.spec is None:
            return None
        s = self.spec
        return {
            "label": POLICY_MODE, "source": s.source, "algo": s.algo, "observer": s.observer,
            "action": s.action, "state": self.state, "reason": self.reason, "fault": self.fault,
        }  # fmt: skip


def hold(sim: UVMSSimulation) -> None:
    """Hold the depth and heading `sim` measures (surge 0): the heave estimator's depth and
    the attitude sensor's heading, never the true state (the failsafe's hold, on one plant)."""
    lo, hi = DEPTH_RANGE
    depth = min(max(float(sim.estimator.state[0]), lo), hi)
    meas = sim.meas
    heading = None if meas is None else math.degrees(float(meas.rpy[2]))
    sim.set_setpoints(depth, heading, 0.0)


def sensed_copy(sim: UVMSSimulation, scenario: Any, fast: bool) -> UVMSSimulation:
    """A throwaway copy of `sim` at its next control tick, sensed: an observation to probe a
    policy with, `sim` untouched."""
    scratch = UVMSSimulation(scenario, fast=fast)
    scratch.restore(sim.snapshot())
    rest = -scratch.k % scratch.control_every
    if rest:
        scratch.advance(rest)
    scratch.sense()
    return scratch


__all__ = ["PolicyError", "PolicySlot", "PolicySpec", "PolicyUnavailable", "hold"]
