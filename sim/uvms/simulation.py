"""The closed loop of the full UVMS: one object that the CLI and the real-time engine step.

Per physics step (1 kHz): scheduled operator events; disturbances advance and give the current
and any explicit wrench; at each control step (100 Hz by default) the sensors are read, the
heave filter, hover controller and arm controller run, and their outputs are held (zero-order
hold); the thrusters lag toward their commands; the plant advances.

Data flows one way: commands → controllers → plant → measurements → telemetry. Controllers see
only sensor outputs and estimates. Same scenario and seed, same numbers.

The controllers, the PID tuning, the heave filter and the surge feed-forward share one design
model, derived once from the assembled plant (design.py), with the scenario's named
`control.model_error` on top. An ambient current's acceleration is passed to the plant with the
current; a loss-of-control monitor (alerts.py) runs at the control rate.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from pydantic import TypeAdapter

from sim.control.channel import CHANNELS, ChannelGains
from sim.control.pid import pole_placement_gains
from sim.state import Stateful
from sim.uvms import arm_kernel, signals
from sim.uvms.alerts import AlertThresholds, LossOfControlMonitor
from sim.uvms.arm_control import ArmController
from sim.uvms.config import ChannelSection, ScheduledEvent, UVMSScenario
from sim.uvms.design import DesignModel, ModelError
from sim.uvms.disturbance_specs import DisturbanceSpec, build
from sim.uvms.disturbances import DisturbanceSet
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.fastplant import FastUVMSPlant
from sim.uvms.hover import (
    ChannelSetup,
    HoverController,
    HoverSetup,
    depth_rates,
    surge_thrust,
)
from sim.uvms.params import UVMSParams, load_params
from sim.uvms.plant import UVMSPlant
from sim.uvms.sensors import Measurements, SensorSuite
from sim.uvms.thrusters import Allocator, ThrusterBank

DEG = math.pi / 180.0
_SPEC = TypeAdapter(DisturbanceSpec)
_ZERO3 = np.zeros(3)
_ZERO6 = np.zeros(6)

RECORD_COLUMNS: tuple[str, ...] = signals.NAMES  # the row's names: sim/uvms/signals.py


def _rotate(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """R x for one rotation (3, 3), or per run for B runs in lockstep: R (3, 3, B), x (3, B),
    each run's product as its single run computes it (an einsum sums in another order and
    differs in the last bit: thrusters.wrench_of)."""
    if R.ndim == 2:
        return R @ x
    out = np.empty((3, R.shape[2]))
    for i in range(R.shape[2]):
        out[:, i] = np.ascontiguousarray(R[:, :, i]) @ np.ascontiguousarray(x[:, i])
    return out


def still_water_drag(D_lin: np.ndarray, D_quad: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The vehicle's translational damping in still water, (D_lin + D_quad |v|) v (N, body
    frame; D_lin, D_quad the (6,) diagonals, negative), at v (3,) m/s, or per run at (3, B):
    what `current_drag_body` takes from the damping in the current."""
    dl, dq = D_lin[:3], D_quad[:3]
    if v.ndim == 2:
        dl, dq = dl[:, None], dq[:, None]
    return (dl + dq * np.abs(v)) * v


def channel_gains(section: ChannelSection, b: float, d: float, angular: bool) -> ChannelSetup:
    """Gains of one hover channel; PID by pole placement at the SMC bandwidth (pid.py)."""
    smc = section.smc_gains()
    omega = section.pid_omega if section.pid_omega is not None else section.k1
    pid = pole_placement_gains(b, d, omega, section.pid_zeta)
    gains = ChannelGains(section.k1, smc, section.f1, section.f2, pid)
    rate = section.ramp_rate * (DEG if angular else 1.0)
    return ChannelSetup(gains, section.tau_max, rate, section.prefilter_omega)


@dataclass(frozen=True, slots=True)
class SimState:
    """Everything of a `UVMSSimulation` that changes as it runs (`UVMSSimulation.snapshot`):
    a simulation built from the same scenario that restores it continues exactly as this one
    would have. Plain data (arrays, numbers, random generators, small objects): it pickles,
    ~15 kB a plant."""

    k: int  # steps taken
    t: float  # sim time, s
    plant: dict[str, Any]  # the plant's `snapshot()`: q, v, v̇, ...
    arm: dict[str, Any]  # the arm controller's references, adaptive states, model terms
    loop: dict[str, Any]  # the rest: hover controllers (SMC, observer, PID, references,
    # modes, setpoints), estimator, allocator, thrusters, sensors and disturbances with their
    # generators, the alert monitor, gains, the held inputs and the clock


class UVMSSimulation(Stateful):
    """Plant + thrusters + sensors + estimator + hover and arm control + disturbances.

    `snapshot()` → `SimState`, `restore(state)`: the run-time state out and back in (for a
    restart that continues where a run was); what `STRUCTURE` names is built from the scenario
    and kept.

    ``fast`` (default): the plant and the thruster lag run compiled (fastplant.py), several
    physics steps per call between the control ticks (:meth:`advance`); False: the
    reference path, Pinocchio's calls and numpy, one step at a time. The controllers, sensors,
    estimator and disturbances are the same Python objects on both paths, so the seeded draws
    are the same draw for draw. On the compiled path the arm servo's ticks run inside the
    plant's call too (arm_kernel.py: the same law; its state stays in the arm's objects), so a
    call spans a whole control period."""

    STRUCTURE = frozenset({
        "scenario", "params", "dt", "control_every", "control_dt", "rho", "plant", "presets",
        "design", "arm", "arm_every", "_schedule", "fast", "plant_class", "pilot",
        "_arm_par", "_arm_work",
    })  # fmt: skip
    KERNEL_SERVO: ClassVar[bool] = True
    """On the compiled path the arm servo runs inside the plant's multi-step call
    (arm_kernel.py), so only control ticks and events end a call; False (sim/uvms/lockstep.py):
    `_servo` runs it in Python at each servo tick."""

    def __init__(
        self,
        scenario: UVMSScenario,
        depth_mode: str | None = None,
        heading_mode: str | None = None,
        params: UVMSParams | None = None,
        fast: bool = True,
    ) -> None:
        self.scenario = sc = scenario
        self.params = p = params if params is not None else load_params()
        raw = p.model_dump()
        self.dt = 1.0 / sc.simulation.rate_hz
        self.control_every = round(sc.simulation.rate_hz / sc.control.rate_hz)
        self.control_dt = self.dt * self.control_every
        rho = sc.rho_water if sc.rho_water is not None else p.environment.rho_water
        self.rho = rho

        self.fast = bool(fast)
        self.plant_class = FastUVMSPlant if self.fast else UVMSPlant
        self.plant = self.plant_class(p, rho=rho)
        self.presets = {k: np.radians(v) for k, v in sc.arm.presets.items()}
        q_arm0 = self._joints(sc.initial.joints_deg)
        self.plant.reset(
            position_ned=(0.0, 0.0, sc.initial.depth),
            rpy=(0.0, 0.0, sc.initial.heading_deg * DEG),
            joint_angles=q_arm0,
            nu=(sc.initial.surge, 0, 0, 0, 0, 0),
        )
        self._seed_streams(sc.seed)
        self.allocator = Allocator.from_params(raw["thrusters"])
        self.bank = ThrusterBank.from_params(raw["thrusters"])

        # the design model, derived once from the assembled UVMS (design.py)
        me = sc.control.model_error
        self.design = d = DesignModel.from_plant(
            self.plant, error=ModelError(me.heave_mass, me.yaw_inertia, me.damping, me.buoyancy)
        )
        self.estimator = HeaveKalmanFilter(
            mass=d.m_eff, Z_wdot=0.0, Z_w=d.Z_w, Z_ww=d.Z_ww, weight=d.weight,
            buoyancy=d.buoyancy, depth_noise_std=max(p.sensors.depth_noise_std, 1e-4),
            z0=sc.initial.depth,
        )  # fmt: skip
        setup = HoverSetup(
            depth=self._channel_setup("depth", sc.control.depth),
            heading=self._channel_setup("heading", sc.control.heading),
            roll_kp=sc.control.roll.kp,
            roll_kd=sc.control.roll.kd,
        )
        self.hover = HoverController(
            d, setup, self.allocator, self.estimator, self.control_dt,
            depth_mode=depth_mode or sc.control.depth_mode,
            heading_mode=heading_mode or sc.control.heading_mode,
            depth0=sc.initial.depth, heading0=sc.initial.heading_deg * DEG,
            thruster_model=ThrusterBank.from_params(raw["thrusters"]),
        )  # fmt: skip
        self.hover.set_depth(sc.setpoints.depth)
        self.hover.set_heading(sc.setpoints.heading_deg * DEG)
        self.hover.surge_setpoint = sc.setpoints.surge
        self.arm = ArmController(
            self.plant.model, self.plant.bmodel, self.plant.effort_limit, p.arm.velocity_limit,
            sc.arm, 1.0 / sc.arm.rate_hz, q_arm0,
        )  # fmt: skip
        if self.fast:  # the arm's model terms on chain.py, compiled, not Pinocchio's calls
            self.arm.compiled = arm_kernel.model_arrays(self.arm)
        self.arm_every = round(sc.simulation.rate_hz / sc.arm.rate_hz)
        self._arm_par = arm_kernel.parameters(self.arm)
        self._arm_work = (np.zeros((len(self.arm.cores), arm_kernel.N_STATE)), np.zeros(4))
        # start the thrusters at their hover trim so a run does not begin with a lag transient
        trim = self.allocator.allocate([surge_thrust(d, sc.initial.surge), 0, 0, 0, 0, 0]).copy()
        self.bank.reset(trim)
        self.hover.reset_thrust(trim)

        self.gains: dict[str, ChannelSection] = {
            "depth": sc.control.depth,
            "heading": sc.control.heading,
        }
        self._schedule = sorted(sc.schedule, key=lambda e: e.t)
        self._next_event = 0
        self.k = 0
        self.t = 0.0
        self.meas: Measurements | None = None
        self.thrust_command: np.ndarray | None = None  # the last control tick's, N (`_actuate`)
        self.joint_torque = np.zeros(4)
        self.current = np.zeros(3)
        self.current_accel = np.zeros(3)
        self._ambient_last = np.zeros(3)
        self.ext_wrench = np.zeros(6)
        self.ext_force_ned = np.zeros(3)
        self.k_true = [0.0, 0.0]
        self._plant_inputs: tuple[np.ndarray | None, ...] = (None, None, None)
        self._commanded = -1  # the step whose tick `command` did (an outside controller)
        self.monitor = LossOfControlMonitor(sc.alerts)
        self.action: tuple[str, np.ndarray] | None = None
        """An external action in place of the built-in controllers' output at every control
        tick (the batched plant, sim/uvms/batch.py): (kind, values) as
        `HoverController.normalised` reads them; None: the built-in controllers."""
        self.pilot: Callable[[UVMSSimulation], tuple[str, np.ndarray] | None] | None = None
        """A policy flying this simulation (sim/envs/pilot.py): asked at every control tick,
        after the sensing, for `action` (None: the built-in controllers this tick). Structure,
        not state: a snapshot does not carry it (its owner attaches it again)."""

    def _seed_streams(self, seed: int) -> None:
        """The parts drawn from the scenario's seed, fresh: the disturbances (and their
        generators) and the sensors (their noise)."""
        sc = self.scenario
        self.disturbances = DisturbanceSet(seed, [build(s) for s in sc.disturbances])
        self.sensors = SensorSuite.from_params(
            self.params.model_dump()["sensors"], seed=seed, noise=sc.sensors.noise
        )

    def set_alert_thresholds(self, thresholds: AlertThresholds) -> None:
        """New loss-of-control limits (the raised alerts carry over, hysteresis applies)."""
        self.monitor.set_thresholds(thresholds)

    def _channel_setup(self, channel: str, section: ChannelSection) -> ChannelSetup:
        """Gains of a channel on the design model: b = 1/m_eff, d = −Z_w/m_eff (or yaw's)."""
        d = self.design
        if channel == "depth":
            return channel_gains(section, 1 / d.m_eff, -d.Z_w / d.m_eff, False)
        return channel_gains(section, 1 / d.i_eff, -d.N_r / d.i_eff, True)

    # commands ----------------------------------------------------------------------------
    def _joints(self, joints: Iterable[float] | str) -> np.ndarray:
        if isinstance(joints, str):
            if joints not in self.presets:
                raise ValueError(f"unknown arm preset {joints!r}; have {sorted(self.presets)}")
            return self.presets[joints].copy()
        return np.radians(np.asarray(list(joints), dtype=float))

    def set_setpoints(
        self,
        depth: float | None = None,
        heading_deg: float | None = None,
        surge: float | None = None,
    ) -> None:
        if depth is not None:
            self.hover.set_depth(depth)
        if heading_deg is not None:
            self.hover.set_heading(heading_deg * DEG)
        if surge is not None:
            self.hover.surge_setpoint = float(surge)

    def set_mode(self, channel: str, mode: str) -> None:
        """Switch a channel's controller (bumpless). Before the first control step the mode is
        simply set."""
        if channel not in CHANNELS:
            raise ValueError(f"unknown channel {channel!r}; choose {' or '.join(CHANNELS)}")
        if self.meas is None:
            ctrl = self.hover.depth if channel == "depth" else self.hover.heading
            ctrl.set_mode(mode, 0.0, 0.0, (0.0, 0.0, 0.0), 0.0)
        else:
            self.hover.set_mode(channel, mode, self.meas)

    def modes(self) -> dict[str, str]:
        return {"depth": self.hover.depth.mode, "heading": self.hover.heading.mode}

    def set_arm_target(self, joints: Iterable[float] | str) -> None:
        """Joint targets in degrees, or a preset name; clipped to the joint position limits."""
        q = self._joints(joints)
        lo = self.plant.model.lowerPositionLimit[7:]
        hi = self.plant.model.upperPositionLimit[7:]
        self.arm.set_target(np.clip(q, lo, hi))

    def add_disturbance(self, spec: dict | object) -> str:
        """Add a disturbance from a spec (a validated model or a plain dict); returns its id."""
        if isinstance(spec, dict):
            spec = _SPEC.validate_python(spec)
        return self.disturbances.add(build(spec))

    def remove_disturbance(self, id: str) -> None:
        self.disturbances.remove(id)

    def clear_disturbances(self) -> None:
        self.disturbances.clear()

    def set_gains(self, channel: str, section: ChannelSection) -> None:
        """Replace a channel's gains while running (states are kept; bumpless as far as the
        new gains allow)."""
        if channel not in CHANNELS:
            raise ValueError(f"unknown channel {channel!r}; choose {' or '.join(CHANNELS)}")
        setup = self._channel_setup(channel, section)
        if channel == "depth":
            ctrl, ref = self.hover.depth, self.hover.depth_ref
        else:
            ctrl, ref = self.hover.heading, self.hover.heading_ref
        ctrl.set_gains(setup.gains, setup.tau_max)
        ref.rate = setup.ramp_rate
        self.gains[channel] = section

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position NED m, quaternion [x, y, z, w]) of the body and the joint angles (rad)."""
        q = self.plant.q
        return q[:7].copy(), q[7:].copy()

    def _apply(self, e: ScheduledEvent) -> None:
        self.set_setpoints(e.depth, e.heading_deg, e.surge)
        if e.arm is not None:
            self.set_arm_target(e.arm)

    # state out and in ----------------------------------------------------------------------
    def snapshot(self, copies: bool = True) -> SimState:  # type: ignore[override]
        """The run-time state (copies; this simulation goes on unchanged). `copies=False`:
        the controllers' and disturbances' live objects, for a caller that pickles it at once
        (the pickle is the copy; half the cost) and steps no more before."""
        arm, loop = self.arm.live_state(), self.live_state()
        if copies:  # the arm's and the loop's state in one copy: shared objects stay shared
            arm, loop = copy.deepcopy((arm, loop))
        return SimState(self.k, self.t, self.plant.snapshot(), arm, loop)

    def restore(self, state: SimState) -> None:  # type: ignore[override]
        """Continue from `state` (of a simulation of the same scenario); `state` stays
        reusable. A state whose parts name other attributes than this simulation's (another
        build's) is a ValueError, and nothing of it is restored."""
        self.plant.check_state(state.plant)
        self.arm.check_state(state.arm)
        self.check_state(state.loop)
        arm, loop = copy.deepcopy((state.arm, state.loop))
        self.plant.restore(state.plant)
        vars(self.arm).update(arm)
        vars(self).update(loop)

    # stepping ----------------------------------------------------------------------------
    def _control(self) -> None:
        self._sense()
        if self.pilot is not None:
            self.action = self.pilot(self)
        if self.action is None:
            self._actuate(*self.hover.laws())
        else:
            self._external(*self.hover.normalised(*self.action))

    def _sense(self) -> None:
        """The first half of a control tick: sensors, the true lumped disturbances, the heave
        filter and the references (`HoverController.observe`)."""
        plant, hover = self.plant, self.hover
        rpy = plant.rpy
        omega = plant.v[3:6]
        self.meas = meas = self.sensors.measure(self.t, plant.q[2], rpy, omega)
        # the true lumped disturbance of each channel on the channel's own model, its states
        # evaluated with the plant's truth: K = ẋ₂ − F(x) − b τ_applied with depth x₂ = ż (NED
        # depth rate; F at the w the channel's kinematics give for ż at the surge setpoint) and
        # yaw x₂ = r, and the thrust actually applied in the last step (lag is no disturbance)
        applied = self.bank.wrench
        z_dot, z_ddot = depth_rates(plant.rotation, plant.v, plant.vdot, hover.ops)
        self.k_true[0] = hover.heave.disturbance(
            z_dot, z_ddot, rpy[0], rpy[1], hover.surge_setpoint, applied[2], hover.ops
        )
        self.k_true[1] = hover.yaw.disturbance(plant.vdot[5], plant.v[5], applied[5])
        hover.observe(meas)

    def _actuate(self, tau_z: float, tau_n: float, thrust: np.ndarray | None = None) -> None:
        """The second half: τ_z (N) and τ_n (N·m) allocated with roll and surge (or, with
        `thrust`, these thruster commands as they are), the alert monitor, the arm's model."""
        self.thrust_command = self.hover.act(self.meas, tau_z, tau_n)
        if thrust is not None:
            self.thrust_command[:] = thrust
        self._supervise()

    def _monitor_inputs(self) -> tuple[Any, Any, Any, Any]:
        """What the alert monitor sees (alerts.py): depth error of the estimate (m), heading
        error of the measurement (deg), measured pitch and roll (deg)."""
        hover = self.hover
        roll_m, pitch_m, yaw_m = self.meas.rpy
        return (
            hover.estimator.state[0] - hover.depth_ref.x0,
            hover.ops.wrap(yaw_m - hover.heading_ref.x0) / DEG,
            pitch_m / DEG,
            roll_m / DEG,
        )

    def _measured_velocity(self) -> np.ndarray:
        """The generalised velocity the arm's model terms use: the joints' rates (encoders),
        the vehicle's measured rotation rates and the heave filter's ŵ (u = v = 0)."""
        v_meas = self.plant.v.copy()
        v_meas[0] = v_meas[1] = 0.0
        v_meas[2] = self.hover.w_hat
        v_meas[3:6] = self.meas.omega
        return v_meas

    def _supervise(self) -> None:
        """The end of a control tick: the alert monitor and the arm's model terms."""
        plant = self.plant
        self.monitor.update(
            self.control_dt,
            *self._monitor_inputs(),
            (1.0 - plant.submerged_fraction()) * plant.hull_height,
        )
        self.arm.update_model(plant.q, self._measured_velocity())

    def _disturb(self) -> None:
        """Disturbances at the control rate, held in between: the slowest of them (waves,
        currents) are far below 100 Hz, every process is discretised exactly for any step,
        and it keeps them off the 1 kHz path (they cost as much as the plant otherwise)."""
        dist = self.disturbances
        if len(dist):
            dist.advance(self.t, self.control_dt)
            R = self.plant.rotation
            self.current = dist.current_ned(self.t)
            ambient = dist.ambient_current_ned()
            self.ext_wrench = dist.wrench_body(self.t, R)
            self.ext_force_ned = _rotate(R, self.ext_wrench[:3])
        else:
            ambient = np.zeros(3)
            if np.count_nonzero(self.current) or np.count_nonzero(self.ext_wrench):
                self.current = np.zeros(3)
                self.ext_wrench = np.zeros(6)
                self.ext_force_ned = np.zeros(3)
        # the ambient current's acceleration, held with it: the change of the held current over
        # the control period it is held for, so the impulse (M_A + ρV) Δv_c reaches the plant in
        # full; none at t = 0 (a scenario starts in its current, not with a jump into it).
        # Water jets are local free jets (Disturbance.ambient_flow): their drag only.
        if self.k == 0:
            self.current_accel = np.zeros(3)
        else:
            self.current_accel = (ambient - self._ambient_last) / self.control_dt
        self._ambient_last = ambient
        # what the plant steps with until the next control tick: None for a zero input, so the
        # 1 kHz path does not test the same zeros ten times
        self._plant_inputs = tuple(
            x if np.count_nonzero(x) else None
            for x in (self.current, self.ext_wrench, self.current_accel)
        )

    def _tick(self) -> None:
        """What happens at the start of step k before the physics: due operator events, the
        control tick (disturbances, sensors, controllers), the arm servo tick. Skipped when
        `sense` and `command` already did it at this step."""
        if self._commanded == self.k:
            return
        self._events()
        if self.k % self.control_every == 0:
            self._disturb()
            self._control()
        if not (self.fast and self.KERNEL_SERVO):
            self._servo()

    def _events(self) -> None:
        sched = self._schedule
        while self._next_event < len(sched) and sched[self._next_event].t <= self.t + 1e-12:
            self._apply(sched[self._next_event])
            self._next_event += 1

    def _servo(self) -> None:
        """The arm servo's tick if one is due at k, in Python (`_tick` leaves it to the
        compiled call when `KERNEL_SERVO`; `command` runs it here, so a `Lockstep` built
        after it finds it done, as it expects)."""
        if self.k % self.arm_every == 0:
            self.joint_torque = self.arm.update(self.plant.q[7:], self.plant.v[6:])

    # an outside controller (sim/envs): a control tick in two halves ---------------------
    def sense(self) -> None:
        """The first half of the control tick due at this step (k a multiple of
        `control_every`): events, disturbances, sensors and estimates; the channels' inputs
        are then in `hover.inputs`. `command` completes the tick, `advance` goes on from it."""
        if self.k % self.control_every:
            raise ValueError(f"step {self.k} is not a control tick (every {self.control_every})")
        self._events()
        self._disturb()
        self._sense()

    def command(
        self, tau_z: float | None, tau_n: float | None, thrust: np.ndarray | None = None
    ) -> None:
        """The second half after `sense`: the channels' τ from outside (N, N·m; clipped to
        their τ_max, the channels' observers run on), None for a channel's own law; or, with
        `thrust`, the thruster commands (N) as given (the channels then see the τ they give)."""
        self._external(tau_z, tau_n, thrust)
        self._servo()
        self._commanded = self.k

    def _external(
        self, tau_z: float | None, tau_n: float | None, thrust: np.ndarray | None
    ) -> None:
        """`command`'s tick without the servo: the channels' τ from outside or their laws."""
        hover = self.hover
        d, h = hover.inputs
        dt = hover.dt
        if thrust is not None:
            wrench = hover.allocator.B @ thrust
            tau_z, tau_n = hover.ops.value(wrench[2]), hover.ops.value(wrench[5])
        tz = (
            hover.depth.update(d.x1, d.x2, d.ref, d.F, dt, d.applied) if tau_z is None
            else hover.depth.external(d.x1, d.x2, d.ref, d.F, dt, d.applied, tau_z)
        )  # fmt: skip
        tn = (
            hover.heading.update(h.x1, h.x2, h.ref, h.F, dt, h.applied) if tau_n is None
            else hover.heading.external(h.x1, h.x2, h.ref, h.F, dt, h.applied, tau_n)
        )  # fmt: skip
        self._actuate(tz, tn, thrust)

    def _quiet_steps(self, limit: int) -> int:
        """How many steps from k (at least 1, at most ``limit``) run with the inputs held:
        up to the next control tick or scheduled event, and the next servo tick unless the
        servo runs inside the compiled call (`KERNEL_SERVO`)."""
        k, ce = self.k, self.control_every
        ae = 1 << 62 if self.fast and self.KERNEL_SERVO else self.arm_every
        sched, i = self._schedule, self._next_event
        t_next = sched[i].t if i < len(sched) else math.inf
        m = 1
        while m < limit:
            j = k + m
            if j % ce == 0 or j % ae == 0 or t_next <= j * self.dt + 1e-12:
                break
            m += 1
        return m

    def step(self) -> None:
        """Advance one physics step."""
        self.advance(1)

    def advance(self, n: int) -> None:
        """Advance ``n`` physics steps (the same numbers as ``n`` calls of :meth:`step`)."""
        end = self.k + n
        plant = self.plant
        while self.k < end:
            self._tick()
            current, ext_wrench, current_accel = self._plant_inputs
            if self.fast:
                m = self._quiet_steps(end - self.k)
                jt, servo = self.joint_torque, None
                if self.KERNEL_SERVO:
                    arm, (state, jt) = self.arm, self._arm_work
                    jt[:] = self.joint_torque
                    first = int(self._commanded == self.k)  # `command` ran k's servo tick
                    servo = (self.k, first, self.arm_every, arm_kernel.pack(arm, state),
                             self._arm_par, arm.bias, arm.inertia, arm.torque, arm.S)  # fmt: skip
                plant.advance(
                    m, self.dt, None, jt,
                    _ZERO3 if current is None else current,
                    _ZERO6 if ext_wrench is None else ext_wrench,
                    _ZERO3 if current_accel is None else current_accel,
                    self.bank, self.thrust_command, servo,
                )  # fmt: skip
                if servo is not None:
                    arm_kernel.unpack(arm, state)
                    if -(-(self.k + first) // self.arm_every) * self.arm_every < self.k + m:
                        self.joint_torque = arm.torque  # a servo tick ran, as `_servo` sets it
            else:
                m = 1
                wrench = self.bank.step(self.thrust_command, self.dt)
                plant.step(self.dt, wrench, self.joint_torque, current, ext_wrench, current_accel)
            self.k += m
            self.t = self.k * self.dt

    def run_for(self, seconds: float) -> None:
        self.advance(round(seconds / self.dt))

    # telemetry ---------------------------------------------------------------------------
    def current_drag_body(self) -> np.ndarray:
        """The part of the vehicle's damping force due to the current, D(ν_r) − D(ν): body
        frame [X, Y, Z], N, from the last dynamics evaluation. With `ext_wrench[:3]` it is the
        true disturbance force the 3D view draws (recorded as `current_drag_{X,Y,Z}_N`)."""
        plant = self.plant
        if not np.count_nonzero(self.current):
            return np.zeros(3)
        still = still_water_drag(plant.D_lin, plant.D_quad, plant.v[:3])
        return np.asarray(plant.hydro_last.vehicle_damping[:3], float) - still

    def record_row(self) -> list[float]:
        """The row at the current state: `record_values` laid out in RECORD_COLUMNS order
        (sim/uvms/signals.py; SI, angles in degrees)."""
        return signals.row(self.record_values())

    def record_values(self) -> dict[str, Any]:
        """Every source of the signal catalogue by name (sim/uvms/signals.py `SOURCES`): a
        scalar, or a vector whose elements are consecutive signals there."""
        plant, hover = self.plant, self.hover
        meas = self.meas
        rpy = plant.rpy
        q, v = plant.q, plant.v
        dref = hover.depth_ref.x0
        wrap, value = hover.ops.wrap, hover.ops.value  # floats; arrays over the runs in lockstep
        href = wrap(hover.heading_ref.x0)
        heading = rpy[2]
        d, h = hover.depth.out, hover.heading.out
        m_eff, i_eff = hover.heave.m_eff, hover.yaw.i_eff
        wr = hover.wrench
        return {
            "t_s": self.t,
            "depth_m": q[2],
            "depth_ref_m": dref,
            "depth_setpoint_m": hover.depth_ref.target,
            "depth_meas_m": meas.depth if meas else q[2],
            "depth_hat_m": self.estimator.state[0],
            "w_mps": v[2],
            "w_hat_mps": hover.w_hat,
            "heading_deg": heading / DEG,
            "heading_ref_deg": href / DEG,
            "heading_setpoint_deg": hover.heading_setpoint / DEG,
            "heading_meas_deg": (meas.rpy[2] if meas else heading) / DEG,
            "roll_deg": rpy[0] / DEG,
            "pitch_deg": rpy[1] / DEG,
            "r_dps": v[5] / DEG,
            "north_m": q[0],
            "east_m": q[1],
            "u_mps": v[0],
            "v_mps": v[1],
            "surge_setpoint_mps": hover.surge_setpoint,
            "depth_error_m": q[2] - dref,
            "heading_error_deg": wrap(heading - href) / DEG,
            "tau_x_N": wr[0],
            "tau_z_N": wr[2],
            "tau_k_Nm": wr[3],
            "tau_n_Nm": wr[5],
            "sigma_depth": d.sigma,
            "sigma_heading": h.sigma,
            "j_hat_depth_N": d.j_hat * m_eff,
            "j_hat_heading_Nm": h.j_hat * i_eff,
            "k_hat_depth_N": d.k_hat * m_eff,
            "k_true_depth_N": self.k_true[0] * m_eff,
            "k_hat_heading_Nm": h.k_hat * i_eff,
            "k_true_heading_Nm": self.k_true[1] * i_eff,
            "thrust_cmd_N": hover.thrust_command,
            "thrust_N": self.bank.thrust,
            "sat": np.asarray(hover.allocator.saturated, dtype=float),
            "joint_deg": q[7:] / DEG,
            "joint_rate_dps": v[6:] / DEG,
            "joint_target_deg": self.arm.target / DEG,
            "joint_torque_Nm": self.joint_torque,
            "coupling": plant.coupling_wrench_on_vehicle() if self.k else _ZERO6,
            "dist": self.ext_wrench,
            "dist_ned_N": self.ext_force_ned,
            "current_mps": self.current,
            "current_drag_N": self.current_drag_body(),
            "chan_sat_depth": value(d.saturated),
            "chan_sat_heading": value(h.saturated),
            "submerged_fraction": plant.submerged_fraction(),
            "alert": self.monitor.flags(),
        }


def simulate(
    scenario: UVMSScenario,
    depth_mode: str | None = None,
    heading_mode: str | None = None,
    plant_params: UVMSParams | None = None,
    fast: bool = True,
) -> dict[str, np.ndarray]:
    """Run a scenario to its end; recorded columns at `record_rate_hz` (first row at t = 0).

    `plant_params` (a `UVMSParams`) builds the plant from other parameters than the scenario's
    while the estimator and the controllers keep the nominal vehicle: a model error, as the
    campaigns' `plant.…` keys draw it. `fast`: the compiled path (UVMSSimulation)."""
    sim = UVMSSimulation(scenario, depth_mode, heading_mode, fast=fast)
    if plant_params is not None:
        true_plant = sim.plant_class(plant_params, rho=sim.rho)
        true_plant.q, true_plant.v = sim.plant.q.copy(), sim.plant.v.copy()
        sim.plant = true_plant
    rows = []
    for chunk, record in scenario.simulation.record_chunks():
        sim.advance(chunk)
        if record:
            rows.append(sim.record_row())
    table = np.array(rows, dtype=float)
    return {name: table[:, i] for i, name in enumerate(RECORD_COLUMNS)}
