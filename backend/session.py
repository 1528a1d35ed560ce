"""A session: the plant(s) of the loaded scenario, the operator state and the methods that
apply commands (the `backend.commands.COMMANDS` table names them). Compare mode runs three
copies in lockstep, one per controller.

Only the physics loop calls the mutating methods (it runs in its own process, `backend.physics`,
and the engine routes every command through its pipe). The event log is the web process's
(`backend.events`).
"""

from __future__ import annotations

import copy
import logging
import math
import time
from array import array
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
from pydantic import ValidationError

from backend.comparison import Comparison
from backend.failsafe import FailsafeAction, FailsafeState, PilotWatchdog
from backend.policy import PolicyError, PolicySlot, PolicySpec, PolicyUnavailable
from backend.settings import DEFAULTS
from backend.snapshot import SessionSnapshot
from backend.view import ViewState, plant_view
from sim.control.channel import MODES, POLICY_MODE
from sim.scenario import SCENARIO_DIR, load_scenario
from sim.uvms.config import DEPTH_RANGE, UVMSScenario
from sim.uvms.simulation import CHANNELS, DEG, RECORD_COLUMNS, UVMSSimulation

log = logging.getLogger("uvms.session")
MAX_DISTURBANCES = 64  # per plant: scenario ones included (each costs a share of the 1 kHz step)
# what a command can change in a plant (the rest changes only by stepping): `checkpoint`
_COMMANDED = ("hover", "arm", "monitor", "disturbances", "gains")


class CommandError(Exception):
    """A command that cannot apply: HTTP status, error code and a one-line message."""

    def __init__(self, status: int, error: str, message: str) -> None:
        super().__init__(message)
        self.status, self.error, self.message = status, error, message


@cache
def uvms_scenarios() -> dict[str, str]:
    """Shipped `uvms` scenarios: name → description."""
    out = {}
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        sc = load_scenario(path)
        if isinstance(sc, UVMSScenario):
            out[path.stem] = sc.description
    return out


def _label(depth_mode: str, heading_mode: str) -> str:
    """A single plant's label: its controller, or `depth/heading` when they differ."""
    return depth_mode if depth_mode == heading_mode else f"{depth_mode}/{heading_mode}"


def _finite_or_none(x: float) -> float | None:
    return None if math.isinf(x) else float(x)


class Session:
    """The plant(s) and the operator state. Mutators run in the physics loop only."""

    def __init__(
        self, scenario_name: str, telemetry_hz: float = DEFAULTS.telemetry_hz, fast: bool = True
    ) -> None:
        self.telemetry_hz = float(telemetry_hz)
        self.fast = bool(fast)  # the compiled plant (UVMSSimulation); False: the reference path
        self.compare = False
        self.running = True
        self.time_scale: float | None = 1.0
        self.version = 0  # bumped whenever the state summary changes
        # recording (backend.physics.Core switches it): every control tick's rows, and a
        # segment start whenever sim time restarts, in order, until the Core takes them
        self.record_rows = False
        # Unix time of the current step's sample (the physics loop sets its due time)
        self.clock: Callable[[], float] = time.time
        self.recorded: list[Any] = []
        self._rows_key: tuple = ()
        self._rows: list[tuple[str, dict[str, str], list[float]]] = []
        self.watchdog = PilotWatchdog()  # the pilot's heartbeat (`arm_watchdog`)
        self.policy = PolicySlot()  # compare's fourth plant (backend/policy.py)
        self._load(scenario_name, "start")

    # construction ------------------------------------------------------------------------
    def _load(self, name: str, reason: str = "load_scenario") -> None:
        if name not in uvms_scenarios():
            raise CommandError(404, "not_found", f"name: unknown uvms scenario {name!r}")
        self.scenario_name = name
        self.scenario: UVMSScenario = load_scenario(name)  # type: ignore[assignment]
        self._single_modes = self.scenario.control.depth_mode, self.scenario.control.heading_mode
        self._build(reason)

    def _build(self, reason: str = "reset") -> None:
        """New plant(s) at t = 0 from the scenario (three in compare mode); a new recording
        segment (`reason`: start, reset, load_scenario)."""
        sc = self.scenario
        if self.compare:
            plants = [(m, UVMSSimulation(sc, m, m, fast=self.fast)) for m in MODES]
            if self.policy.ready:
                plants.append((POLICY_MODE, self.policy.attach(UVMSSimulation(sc, fast=self.fast))))
        else:
            dm, hm = self._single_modes
            plants = [(_label(dm, hm), UVMSSimulation(sc, dm, hm, fast=self.fast))]
        self._set_plants(plants, reason)

    def _set_plants(self, plants: list[tuple[str, UVMSSimulation]], reason: str) -> None:
        """These plants from now on (and no faults); in compare mode a new score from now."""
        self.plants = plants
        if reason != "compare":  # compare on/off carries them with the plants' state
            self._operator_disturbances: dict[str, Any] = {}
        self.faults: dict[str, str] = {}  # plant label → the cause that stopped it
        self._rows_key = ()
        self.comparison = self._new_score()
        self.version += 1
        self._record_every = self.sim.control_every
        if self.record_rows:
            self.mark_segment(reason)

    def _new_score(self) -> Comparison | None:
        """In compare mode, a score of the plants from now on; else None."""
        if not self.compare:
            return None
        labels = tuple(label for label, _ in self.plants)
        return Comparison(labels, self.t, Comparison.last_onset(self.sim))

    def mark_segment(self, reason: str) -> None:
        """A segment start in the recording, then the rows of this instant."""
        from backend.messages import SegmentStart
        from backend.recording.meta import segment_meta

        labels = tuple(label for label, _ in self.plants)
        self.recorded.append(
            SegmentStart(reason, self.scenario_name, labels, self.compare, segment_meta(self))
        )
        self.recorded.append(self.recorded_rows())

    def packed_rows(self) -> list[tuple[str, dict[str, str], array]]:
        """`rows()` with each row as an `array('d')`: the rows hold numpy scalars, which
        pickle ~20 times slower than one buffer of doubles."""
        return [(label, modes, array("d", row)) for label, modes, row in self.rows()]

    def recorded_rows(self) -> list[tuple[str, dict[str, str], array]]:
        """`packed_rows()` with the Unix time at which the sample was taken (`clock()`)
        appended: the recording's `wall_s`."""
        wall = self.clock()
        out = self.packed_rows()
        for _, _, row in out:
            row.append(wall)
        return out

    @property
    def sim(self) -> UVMSSimulation:
        """The first plant: the reference for the summary."""
        return self.plants[0][1]

    @property
    def k(self) -> int:
        for label, sim in self.plants:
            if label not in self.faults:
                return sim.k
        return self.plants[0][1].k

    def step(self) -> None:
        """One physics step of every plant that has not faulted (`advance`)."""
        self.advance(1)

    def quiet_steps(self, scale: float | None) -> int:
        """How many steps from k (at least 1) `advance` may run as one: up to the next
        control-rate boundary (where rows are recorded, the comparison scored and the policy
        checked) and, with the pilot's watchdog armed, to the step at which it runs out
        (`scale`: the time scale the watchdog is spent at)."""
        every = self._record_every
        m = every - self.k % every
        left = self.watchdog.left_s
        if left != math.inf and scale is not None:
            m = min(m, max(1, math.ceil(left * max(1.0, scale) / self.sim.dt)))
        return m

    def advance(self, n: int = 1) -> int:
        """`n` physics steps of every plant that has not faulted, each plant's in one call
        (`UVMSSimulation.advance`: the compiled plant runs the steps between two ticks at
        once; the numbers are those of `n` single steps). `n` must not cross the boundary
        `quiet_steps` gives (the caller keeps it within). A plant whose steps raise (a
        disturbance, the allocator, the observer...) or whose state stops being finite is
        stopped where it is, with the cause in `faults`; the others go on; `reset` (or
        loading a scenario, or compare on/off) builds it again. Returns the steps run (at
        least 1; fewer than `n` when the plants faulted on the way)."""
        k0 = self.k
        faults = self.faults
        for label, sim in self.plants:
            if label in faults:
                continue
            try:
                sim.advance(n)
            except Exception as exc:
                self._fault(label, f"{type(exc).__name__}: {exc}"[:300])
                continue
            if not (math.isfinite(sim.plant.q.sum()) and math.isfinite(sim.plant.v.sum())):
                self._fault(label, "non-finite state (NaN or infinity: diverged)")
        if self.policy.state == "loading" and self.policy.poll():
            sim = self.policy_plant()  # restored before its model had loaded again
            if sim is not None and sim.pilot is None and self.policy.ready:
                self.policy.attach(sim)
            self.version += 1
        if self.k % self._record_every == 0:
            self._check_policy()
            if self.comparison is not None:  # the control rate: ~10 µs a plant
                self.comparison.update(self.plants, self.scored_out())
            if self.record_rows:
                self.recorded.append(self.recorded_rows())  # the control rate: ~0.1 ms a plant
        if self.watchdog.spend(n * self.sim.dt, self.time_scale):
            self.engage_failsafe("the pilot's heartbeat stopped")
        return max(1, self.k - k0)

    # the pilot's watchdog (`backend.failsafe`) -------------------------------------------
    @property
    def failsafe(self) -> FailsafeState:
        """The pilot's failsafe: off, armed or engaged."""
        return self.watchdog.state

    def arm_watchdog(self, epoch: int, timeout_s: float | None, action: FailsafeAction) -> None:
        """(Re)arm: the failsafe acts after `timeout_s` of sim time at real time (stretched
        by the time scale when faster: heartbeats come by the wall clock) unless renewed;
        `timeout_s` None disarms it (the pilot released control); see
        `PilotWatchdog.arm`."""
        self.watchdog.arm(epoch, timeout_s, action, self.t)

    def engage_failsafe(self, reason: str) -> None:
        """Act as configured, once: `warn` changes nothing, `hold` holds the depth and heading
        the vehicle measures (surge 0): the heave estimator's depth and the attitude sensor's
        heading, what its controllers act on, never the plant's true state (before the first
        measurement the heading setpoint is kept); `surface` sets depth 0 (surge 0). No
        command is replayed."""
        action = self.watchdog.engage(self.t, reason)
        if action is None:
            return
        sim = next((sim for label, sim in self.plants if label not in self.faults), self.sim)
        if action == "hold":
            lo, hi = DEPTH_RANGE
            depth = min(max(float(sim.estimator.state[0]), lo), hi)
            meas = sim.meas
            heading = None if meas is None else math.degrees(float(meas.rpy[2]))
            self.set_setpoints(depth, heading, 0.0)
        elif action == "surface":
            self.set_setpoints(0.0, None, 0.0)
        self.version += 1
        log.warning("failsafe %s at t = %.3f s: %s", action, self.t, reason)

    @property
    def halted(self) -> bool:
        """Every plant has faulted: time stands still until a reset."""
        return len(self.faults) >= len(self.plants)

    def _fault(self, label: str, cause: str) -> None:
        log.error("plant %s stopped at t = %.3f s: %s", label, self.t, cause)
        self.faults[label] = cause
        self.version += 1

    @property
    def t(self) -> float:
        """Sim time: of the first plant still running (a faulted plant's clock stops)."""
        for label, sim in self.plants:
            if label not in self.faults:
                return sim.t
        return self.plants[0][1].t

    # the restart snapshot ------------------------------------------------------------------
    def snapshot(self, copies: bool = True) -> SessionSnapshot:
        """Everything a restarted physics process needs to continue from this instant
        (`copies=False`: see `UVMSSimulation.snapshot`, for a pickle taken at once)."""
        return SessionSnapshot(
            scenario=self.scenario_name, compare=self.compare, single_modes=self._single_modes,
            running=self.running, time_scale=self.time_scale, t=self.t,
            plants=tuple((label, sim.snapshot(copies)) for label, sim in self.plants),
            faults=dict(self.faults), operator_disturbances=dict(self._operator_disturbances),
            policy=self.policy.spec if self.policy.state in ("loading", "ready") else None,
        )  # fmt: skip

    def restore(self, snap: SessionSnapshot, drop_disturbances: bool = False) -> int:
        """Continue from `snap` (this session's plants are replaced by the snapshot's, in
        their state then); a new recording segment (`restore`) starts at its sim time.
        `drop_disturbances`: leave out the ones the operator added (returns how many)."""
        if snap.scenario != self.scenario_name:
            self._load(snap.scenario)
        self.compare = snap.compare
        self._single_modes = tuple(snap.single_modes)
        # this session's plants are of the same scenario: restored, they are the snapshot's
        spare = [sim for _, sim in self.plants]
        plants = []
        for i, (label, state) in enumerate(snap.plants):
            sim = spare[i] if i < len(spare) else UVMSSimulation(self.scenario, fast=self.fast)
            sim.restore(state)
            plants.append((label, sim))
        self.plants = plants
        self._restore_policy(snap)
        self._operator_disturbances = dict(snap.operator_disturbances)
        self._rows_key = ()
        self.faults = dict(snap.faults)
        self.comparison = self._new_score()  # the score is not in the snapshot
        dropped = 0
        if drop_disturbances:
            for id_ in list(self._operator_disturbances):
                if id_ in self.sim.disturbances:
                    for _, sim in self.plants:
                        sim.remove_disturbance(id_)
                    dropped += 1
            self._operator_disturbances.clear()
        self.time_scale = snap.time_scale
        self.running = snap.running
        self.version += 1
        self._record_every = self.sim.control_every
        if self.record_rows:
            self.mark_segment("restore")
        return dropped

    # atomic commands ----------------------------------------------------------------------
    def checkpoint(self) -> tuple[dict[str, Any], list[tuple[Any, dict[str, Any]]], int]:
        """What a command other than `step` can change, copied so that `rollback` puts it back
        exactly: the session's own attributes (a command that rebuilds the plants rebinds
        them) and, per plant, the parts commands change in place (`_COMMANDED`: controllers
        and references, arm target, alert monitor, disturbances with their random streams,
        gains). The plants' physical state and models are shared, not copied: only stepping
        changes them. ~1 ms a plant."""
        own = dict(self.__dict__)
        for key in ("_operator_disturbances", "faults", "watchdog"):
            own[key] = copy.copy(own[key])
        own["policy"] = copy.copy(self.policy)  # its slot changes in place (backend/policy.py)
        shared: dict[int, Any] = {}
        for _, sim in self.plants:
            for obj in (sim.plant, sim.plant.model, sim.plant.bmodel, sim.scenario, sim.params,
                        sim.design, sim.sensors, sim.estimator, sim.bank, sim.allocator,
                        self.scenario):  # fmt: skip
                shared[id(obj)] = obj
        plants = [
            (sim, copy.deepcopy({a: getattr(sim, a) for a in _COMMANDED}, shared))
            for _, sim in self.plants
        ]
        return own, plants, len(self.recorded)

    def rollback(self, cp: tuple[dict[str, Any], list[tuple[Any, dict[str, Any]]], int]) -> None:
        """Back to `checkpoint` `cp`: a command that failed part way changes nothing."""
        own, plants, recorded = cp
        rec = self.recorded
        self.__dict__.clear()
        self.__dict__.update(own)
        for sim, attrs in plants:
            for a, value in attrs.items():
                setattr(sim, a, value)
        del rec[recorded:]
        self.recorded = rec
        self.version += 1

    # commands (physics loop) --------------------------------------------------------------
    def start(self) -> dict:
        return self._set_running(True)

    def pause(self) -> dict:
        return self._set_running(False)

    def _set_running(self, running: bool) -> dict:
        self.running = running
        self.version += 1
        return {"running": running}

    def set_time_scale(self, scale: float | None) -> dict:
        self.time_scale = scale
        self.version += 1
        return {"time_scale": scale}

    def reset(self) -> dict:
        self._single_modes = self.scenario.control.depth_mode, self.scenario.control.heading_mode
        self._build("reset")
        return {"sim_time": self.t}

    def load(self, name: str) -> dict:
        self._load(name)
        return {"scenario": name, "sim_time": self.t}

    def set_compare(self, enabled: bool) -> dict:
        """Compare on: three plants, one per controller, each a copy of the running plant in
        its state now (the vehicle, the references, the disturbances with their random
        streams, the controllers' states), switched bumplessly to its controller; sim time
        goes on. Off: the plant of the controller the single plant had goes on alone (its
        depth and heading controllers as they were before compare). A faulted plant cannot
        be copied: from a fault, both start again from the scenario at t = 0."""
        if enabled == self.compare:
            return {"compare": enabled, "plants": [label for label, _ in self.plants]}
        if enabled:
            if self.policy.state == "loading":
                raise CommandError(
                    409, "conflict", "policy: still loading; compare once it is ready"
                )
            modes = self.sim.modes()
            self._single_modes = modes["depth"], modes["heading"]
            src, wanted = self.sim, MODES + ((POLICY_MODE,) if self.policy.ready else ())
        else:
            src, wanted = dict(self.plants).get(self._single_modes[0], self.sim), (None,)
        if self.faults:  # a faulted state cannot go on: the scenario's start instead
            src = UVMSSimulation(self.scenario, *self._single_modes, fast=self.fast)
            self._operator_disturbances = {}
        plants = self._copies(src, wanted)
        if not enabled:
            sim = plants[0][1]
            for channel, mode in zip(CHANNELS, self._single_modes, strict=True):
                if sim.modes()[channel] != mode:
                    sim.set_mode(channel, mode)
            plants = [(_label(*self._single_modes), sim)]
        self.compare = enabled
        self._set_plants(plants, "compare")
        return {"compare": enabled, "plants": [label for label, _ in self.plants]}

    def _copies(
        self, src: UVMSSimulation, modes: tuple[str | None, ...]
    ) -> list[tuple[str, UVMSSimulation]]:
        """A copy of `src` in its current state per mode (both channels switched to it,
        bumpless; None: as `src` has them), labelled by the mode."""
        state = src.snapshot()
        out = []
        for mode in modes:
            sim = UVMSSimulation(self.scenario, fast=self.fast)
            sim.restore(state)
            if mode == POLICY_MODE:
                self.policy.attach(sim)
            elif mode is not None:
                for channel in CHANNELS:
                    if sim.modes()[channel] != mode:
                        sim.set_mode(channel, mode)
            out.append((mode or "", sim))
        return out

    def set_setpoints(self, depth=None, heading_deg=None, surge=None) -> dict:
        for _, sim in self.plants:
            sim.set_setpoints(depth, heading_deg, surge)
        self.version += 1
        return self.setpoints()

    def set_mode(self, channel: str, mode: str) -> dict:
        if self.compare:
            raise CommandError(
                409, "conflict", "mode: controllers are fixed in compare mode (turn it off first)"
            )
        self.sim.set_mode(channel, mode)
        modes = self.sim.modes()
        self._single_modes = modes["depth"], modes["heading"]
        label = _label(*self._single_modes)
        self.faults = {label: c for c in list(self.faults.values())[:1]}  # noqa: B035 (one plant)
        self.plants = [(label, self.sim)]
        self.version += 1
        return {"channel": channel, "mode": mode}

    def set_gains(self, channel: str, gains: Any) -> dict:
        """`gains`: a `backend.commands.GainsBody` (any subset; the rest are kept)."""
        section = gains.merged(self.sim.gains[channel])
        for _, sim in self.plants:
            sim.set_gains(channel, section)
        return {"channel": channel, "gains": section.model_dump(by_alias=True)}

    def set_alerts(self, thresholds: Any) -> dict:
        """Change some loss-of-control thresholds (the others are kept) on every plant."""
        thresholds = thresholds.merged(self.sim.monitor.thresholds)
        for _, sim in self.plants:
            sim.set_alert_thresholds(thresholds)
        self.version += 1
        return self.alerts()

    def alerts(self) -> dict:
        """Thresholds and, per plant, the raised loss-of-control alerts."""
        return {
            "thresholds": self.sim.monitor.thresholds.model_dump(),
            "active": {label: sim.monitor.active for label, sim in self.plants},
        }

    def _add(self, spec: Any) -> str:
        s = self.sim
        if spec.id is not None and spec.id in s.disturbances:
            raise CommandError(409, "conflict", f"id: a disturbance {spec.id!r} already exists")
        if len(s.disturbances) >= MAX_DISTURBANCES:
            raise CommandError(
                409, "conflict",
                f"disturbances: at most {MAX_DISTURBANCES} at a time (remove or clear some)",
            )  # fmt: skip
        id_ = s.add_disturbance(spec)
        spec = spec.model_copy(update={"id": id_})
        for _, other in self.plants[1:]:
            other.add_disturbance(spec)
        self._operator_disturbances[id_] = spec
        return id_

    def add_disturbance(self, spec: Any) -> dict:
        """Add a disturbance whose t_on/t_off count from now. The spec is validated again over
        the window in sim time in which it will act (an expression of t sees absolute sim
        time: `100*t` for 3 s from 47 s reaches 5,000 N, not the 300 N of t in [0, 3]); 422 if
        it cannot be evaluated or exceeds its limits there."""
        t = self.t
        moved = {"t_on": spec.t_on + t, "t_off": None if spec.t_off is None else spec.t_off + t}
        try:
            shifted = type(spec).model_validate({**spec.model_dump(), **moved})
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(str(p) for p in err["loc"]) or "spec"
            msg = err["msg"].removeprefix("Value error, ")
            raise CommandError(
                422, "validation_error", f"{where}: {msg} (added at sim time {t:g} s)"
            ) from None
        id_ = self._add(shifted)
        # keep the relative form for restarts (compare on/off start again at t = 0)
        self._operator_disturbances[id_] = spec.model_copy(update={"id": id_})
        self.version += 1
        return {"id": id_, "t_on": shifted.t_on, "t_off": shifted.t_off}

    def remove_disturbance(self, id: str) -> dict:
        if id not in self.sim.disturbances:
            have = sorted(d.id for d in self.sim.disturbances)
            raise CommandError(404, "not_found", f"id: no disturbance {id!r}; have {have}")
        for _, sim in self.plants:
            sim.remove_disturbance(id)
        self._operator_disturbances.pop(id, None)
        self.version += 1
        return {"removed": [id]}

    def clear_disturbances(self) -> dict:
        ids = [d.id for d in self.sim.disturbances]
        for _, sim in self.plants:
            sim.clear_disturbances()
        self._operator_disturbances.clear()
        self.version += 1
        return {"removed": ids}

    def set_arm(self, joints_deg: Any) -> dict:
        """Joint targets, deg (clipped to the joint limits by the simulation)."""
        return self._arm_target(list(joints_deg))

    def set_arm_preset(self, name: str) -> dict:
        if name not in self.sim.presets:
            names = ", ".join(sorted(self.sim.presets))
            raise CommandError(
                422, "validation_error", f"name: unknown arm preset {name!r}; choose {names}"
            )
        return self._arm_target(name)

    def _arm_target(self, joints: list[float] | str) -> dict:
        for _, sim in self.plants:
            sim.set_arm_target(joints)
        self.version += 1
        return {"target_deg": (self.sim.arm.target / DEG).tolist()}

    def step_n(self, steps: int) -> dict:
        """`steps` physics steps while paused. They do not count against the pilot's
        watchdog: the physics process answers no heartbeat while it steps, so the pilot could
        not have renewed it (the web process's wall-clock expiry still guards a pilot who is
        gone). A step request is bounded (`backend.commands.MAX_STEPS`) so that it ends well
        within a command's deadline. All plants faulted: it stops there, and says so."""
        if self.running:
            raise CommandError(409, "conflict", "steps: pause the session before stepping")
        wd = self.watchdog
        left, wd.left_s = wd.left_s, math.inf
        done = 0
        try:
            while done < steps and not self.halted:
                done += self.advance(min(steps - done, self.quiet_steps(None)))
        finally:
            wd.left_s = left
        return {"steps": done, "sim_time": self.t}

    # the policy: compare's fourth plant (backend/policy.py) ------------------------------
    def load_policy(self, source: str, algo: str, observer: bool, action: str) -> dict:
        """Load a policy to fly from the next compare on (compare off: 409 otherwise); a bad
        one is a 4xx and changes nothing (404: no such file or module)."""
        if self.compare:
            raise CommandError(
                409, "conflict", "policy: load it while compare is off (turn compare off first)"
            )
        spec = PolicySpec(source, algo, observer, action)
        try:
            self.policy.load(spec, self.sim, self.scenario, self.fast)
        except PolicyUnavailable as exc:
            raise CommandError(503, "unavailable", str(exc)) from None
        except PolicyError as exc:
            status, code = (404, "not_found") if exc.missing else (422, "validation_error")
            raise CommandError(status, code, str(exc)) from None
        self.version += 1
        return self.policy.public() or {}

    def unload_policy(self) -> dict:
        """Compare flies the three controllers again (compare off: 409 otherwise)."""
        if self.compare:
            raise CommandError(
                409, "conflict", "policy: unload it while compare is off (turn compare off first)"
            )
        self.policy.unload()
        self.version += 1
        return {"policy": None}

    def policy_plant(self) -> UVMSSimulation | None:
        return dict(self.plants).get(POLICY_MODE) if self.compare else None

    def _check_policy(self) -> None:
        """At each control tick: a fault of the flying policy, new since the last tick, turns
        into its plant's hold, an entry in the state and in the recording."""
        sim = self.policy_plant()
        if sim is None or POLICY_MODE in self.faults:
            return
        fault = self.policy.check(sim)
        if fault is None:
            return
        self.version += 1
        if self.record_rows:
            from backend.messages import SessionEvent

            self.recorded.append(
                SessionEvent("policy_fault", fault["at"], f"policy holds: {fault['reason']}",
                             {"reason": fault["reason"], "source": self.policy.spec.source})
            )  # fmt: skip

    def scored_out(self) -> dict[str, str]:
        """The plants the score leaves out: the faulted ones and a policy plant that no
        longer flies its policy (a fault, or not attached again yet after a restart)."""
        sim = self.policy_plant()
        if sim is None or (sim.pilot is not None and self.policy.fault is None):
            return self.faults
        reason = self.policy.fault["reason"] if self.policy.fault else "policy not attached"
        return {**self.faults, POLICY_MODE: f"policy: {reason}"}

    def _restore_policy(self, snap: SessionSnapshot) -> None:
        """The snapshot's policy loaded again and attached to its plant (a fresh instance);
        one that no longer loads stays off (its plant then holds on its own laws)."""
        spec = snap.policy
        if spec is None:
            self.policy.unload()
            return
        try:
            self.policy.load(spec, self.sim, self.scenario, self.fast)
        except PolicyError as exc:
            log.error("restore: the policy %s no longer loads: %s", spec.source, exc)
            self.policy.unload()
        sim = dict(self.plants).get(POLICY_MODE)
        if sim is not None:
            sim.pilot = None
            if self.policy.ready:
                self.policy.attach(sim)
            # else a model still loading (`step` attaches it when ready), or none: the
            # plant's own laws fly it meanwhile, out of the score

    # queries -----------------------------------------------------------------------------
    def setpoints(self) -> dict:
        h = self.sim.hover
        return {
            "depth": float(h.depth_ref.target),
            "heading_deg": float(h.heading_setpoint / DEG),
            "surge": float(h.surge_setpoint),
        }

    def disturbances(self) -> list[dict]:
        s = self.sim
        t = s.t
        return [
            {
                "id": d.id,
                "kind": d.kind,
                "t_on": d.t_on,
                "t_off": _finite_or_none(d.t_off),
                "remaining_s": _finite_or_none(d.remaining(t)),
                "active": d.is_active(t),
                "pending": t < d.t_on,
            }
            for d in s.disturbances
        ]

    def controllers(self) -> dict:
        s = self.sim
        return {
            "compare": self.compare,
            "plants": {label: sim.modes() for label, sim in self.plants},
            "channels": {
                ch: {"mode": s.modes()[ch], "gains": s.gains[ch].model_dump(by_alias=True)}
                for ch in CHANNELS
            },
        }

    def arm(self) -> dict:
        s = self.sim
        model = s.plant.model
        return {
            "joints_deg": (s.plant.q[7:] / DEG).tolist(),
            "target_deg": (s.arm.target / DEG).tolist(),
            "torques_Nm": np.asarray(s.joint_torque, float).tolist(),
            "limits_deg": {
                "lower": (model.lowerPositionLimit[7:] / DEG).tolist(),
                "upper": (model.upperPositionLimit[7:] / DEG).tolist(),
            },
            "velocity_limit_dps": (np.asarray(s.params.arm.velocity_limit) / DEG).tolist(),
            "effort_limit_Nm": s.plant.effort_limit.tolist(),
            "presets": {k: list(v) for k, v in self.scenario.arm.presets.items()},
        }

    def clock(self) -> dict:
        """Sim time (s) and the step count."""
        return {"sim_time": self.t, "k": self.k}

    def state(self) -> dict:
        sc = self.scenario
        return {
            "scenario": self.scenario_name,
            "running": self.running,
            "sim_time": self.t,
            "time_scale": self.time_scale,
            "compare": self.compare,
            "plants": [label for label, _ in self.plants],
            "modes": self.sim.modes(),
            "plant_modes": {label: sim.modes() for label, sim in self.plants},
            "setpoints": self.setpoints(),
            "disturbances": [
                {k: d[k] for k in ("id", "kind", "remaining_s", "active")}
                for d in self.disturbances()
            ],
            "arm": {"target_deg": (self.sim.arm.target / DEG).tolist()},
            "faults": dict(self.faults),
            "failsafe": self.failsafe.as_dict(),
            "alerts": {label: sim.monitor.active for label, sim in self.plants},
            "comparison": self.comparison and self.comparison.as_dict(self.t, self.scored_out()),
            "policy": self.policy.public(),
            "telemetry_hz": self.telemetry_hz,
            "physics_hz": sc.simulation.rate_hz,
            "control_hz": sc.control.rate_hz,
        }

    def rows(self) -> list[tuple[str, dict[str, str], list[float]]]:
        """(label, modes, record_row) per plant: ~0.1-0.3 ms each. Cached for the step and
        state version it was built at, so a telemetry frame and the recording at the same
        control tick build it once."""
        key = (self.sim.k, self.version, id(self.plants))
        if self._rows_key != key:
            self._rows = [(label, sim.modes(), sim.record_row()) for label, sim in self.plants]
            self._rows_key = key
        return self._rows

    def view(self) -> ViewState:
        return ViewState(self.t, tuple(plant_view(label, sim) for label, sim in self.plants))


assert RECORD_COLUMNS[0] == "t_s"
