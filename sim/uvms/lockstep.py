"""B closed loops of one scenario in lockstep, their per-tick work on arrays over the runs.

`Lockstep` is a `UVMSSimulation` whose controllers, heave filter, references, sensors and arm
servo hold numpy arrays with one element per run (the last axis: a vector of shape (6, B), the
arm's joints (4, B)) and run with `ARRAY_OPS` (sim/control/ops.py): the single run's own code
(`_tick`, `_sense`, `_control`, `HoverController`, `ChannelController`, `HeaveKalmanFilter`,
`ArmController.law`, the sensors' `read`), not a second copy of it. The plants and thruster
lags of all B runs advance in one compiled call (`fastplant.advance_many`) on (B, n) arrays
kept here between ticks.

Per run, in Python, the parts with per-run objects: the disturbances (each run's own items,
schedules and generators: `UVMSSimulation._disturb` of the member) and the thrust allocation
of a run beyond a thruster's limit (`Allocator.allocate`; the within-limits solution of every
run is one array expression, `ColumnAllocator`). On arrays or in one compiled call for all:
the alert monitors (`_Monitors`), the arm's model terms, the rotations and rpy from the
quaternions, the coupling wrench.

Seeded noise: each run keeps its own generators. A sensor's normals are drawn in blocks from
the run's generator (`NormalBlocks`): drawing n normals at once gives the numbers n draws of
one give, in the same order (tests/test_batch.py checks it), and `sync` puts every generator
where the single run's would be.

The members (`UVMSSimulation` of each seed) are the state outside a lockstep run: `gather`
reads them, `sync` writes the lockstep state back into them (after which each member is what
its single run would be at that step), so everything that reads a member (records, snapshots,
the batch's observations) reads it as before.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from sim.control.channel import ChannelController, ChannelOutput
from sim.control.observer import DisturbanceObserver
from sim.control.ops import ARRAY_OPS
from sim.control.pid import PID
from sim.control.reference import ShapedReference
from sim.control.smc import AdaptiveSlidingMode
from sim.uvms import arm_kernel, signals
from sim.uvms.alerts import ALERTS, LossOfControlMonitor
from sim.uvms.arm_control import ArmController
from sim.uvms.chain import orientations_into
from sim.uvms.estimator import HeaveKalmanFilter
from sim.uvms.fastplant import advance_many, coupling_many
from sim.uvms.hover import ChannelInputs, HoverController
from sim.uvms.sensors import Measurements, SensorSuite, _SampledSensor
from sim.uvms.simulation import DEG, UVMSSimulation, still_water_drag
from sim.uvms.thrusters import ThrusterBank

_SCALARS = (float, int, bool, str, type(None), np.floating, np.integer, np.bool_)
_ARRAYS: dict[type, frozenset[str]] = {
    HoverController: frozenset({"wrench", "thrust_command", "applied"}),
    ThrusterBank: frozenset({"thrust", "wrench", "_tmp"}),
}
"""Per class: its array state (one column per run); every other array is structure."""
_NESTED = (
    HoverController, ChannelController, AdaptiveSlidingMode, DisturbanceObserver, PID,
    ChannelOutput, ShapedReference, HeaveKalmanFilter, ThrusterBank,
)  # fmt: skip
"""Objects gathered attribute by attribute (their numbers become arrays over the runs)."""
_SKIP = frozenset({"ops", "inputs", "allocator"})
_HELD = ("current", "ext_wrench", "ext_force_ned", "current_accel", "_ambient_last")
"""A simulation's disturbance inputs held between control ticks (one column per run)."""


def _stack_scalars(values: list) -> Any:
    """One value if all runs have it (kept a plain number), else an array over the runs."""
    v0 = values[0]
    if all(type(v) is type(v0) and v == v0 for v in values):
        return v0
    return np.array(values)


def _element(value: Any, i: int, n: int) -> Any:
    """Run i's element of a gathered number (a plain number is every run's)."""
    if isinstance(value, np.ndarray):
        return np.broadcast_to(value, (n,))[i].item()
    return value


def _elements(value: Any, n: int) -> list:
    """Every run's element of a gathered number (`_element` of each i, in one conversion:
    `sync` scatters hundreds of numbers to each run at every record)."""
    if isinstance(value, np.ndarray):
        return np.broadcast_to(value, (n,)).tolist()
    return [value] * n


def gather(objs: Sequence[Any]) -> Any:
    """The object of B runs from the runs' objects: a shallow copy of the first with its
    numbers stacked over the runs, its array state stacked on a last axis, `ops` = ARRAY_OPS,
    nested controllers gathered alike; the rest (gains, models) shared."""
    o0 = objs[0]
    vec = copy.copy(o0)
    arrays = _ARRAYS.get(type(o0), frozenset())
    for name, v0 in vars(o0).items():
        if name == "ops":
            vec.ops = ARRAY_OPS
        elif name in _SKIP:
            continue
        elif name in arrays:
            setattr(vec, name, np.stack([vars(o)[name] for o in objs], axis=-1))
        elif isinstance(v0, _SCALARS):
            setattr(vec, name, _stack_scalars([vars(o)[name] for o in objs]))
        elif isinstance(v0, _NESTED):
            setattr(vec, name, gather([vars(o)[name] for o in objs]))
    return vec


def scatter(vec: Any, objs: Sequence[Any]) -> None:
    """`gather` backwards: each run's object gets its elements (arrays in place)."""
    n = len(objs)
    arrays = _ARRAYS.get(type(objs[0]), frozenset())
    for name, v0 in vars(objs[0]).items():
        if name in _SKIP:
            continue
        value = vars(vec)[name]
        if name in arrays:
            full = np.broadcast_to(value, (*v0.shape, n))
            for i, o in enumerate(objs):
                vars(o)[name][...] = full[..., i]
        elif isinstance(v0, _SCALARS):
            for o, x in zip(objs, _elements(value, n), strict=True):
                setattr(o, name, x)
        elif isinstance(v0, _NESTED):
            scatter(value, [vars(o)[name] for o in objs])


def gather_lanes(lanes: Sequence[Sequence[Any]]) -> Any:
    """One object of J lanes (joints) × B runs from ``lanes[i][j]`` (run i, joint j): its
    numbers (J, B) arrays (a plain number when all agree), `ops` = ARRAY_OPS."""
    J = len(lanes[0])
    vec = copy.copy(lanes[0][0])
    for name, v0 in vars(lanes[0][0]).items():
        if name == "ops":
            vec.ops = ARRAY_OPS
        elif isinstance(v0, _SCALARS) and not isinstance(v0, str | type(None)):
            values = [[vars(run[j])[name] for run in lanes] for j in range(J)]
            flat = [v for row in values for v in row]
            stacked = _stack_scalars(flat)
            setattr(vec, name, np.array(values) if isinstance(stacked, np.ndarray) else stacked)
    return vec


def scatter_lanes(vec: Any, lanes: Sequence[Sequence[Any]]) -> None:
    n, J = len(lanes), len(lanes[0])
    for name, v0 in vars(lanes[0][0]).items():
        if name == "ops" or not isinstance(v0, _SCALARS) or isinstance(v0, str | type(None)):
            continue
        value = vars(vec)[name]
        full = np.broadcast_to(value, (J, n)).tolist() if isinstance(value, np.ndarray) else None
        for i, run in enumerate(lanes):
            for j in range(J):
                setattr(run[j], name, value if full is None else full[j][i])


class NormalBlocks:
    """Standard normals of B runs for one sensor of `size` channels, each run's from its own
    generator, drawn `block` samples at a time: a call gives the (size, B) normals of one
    sample, the numbers each run's sensor would draw from its generator in the single run.
    `release` leaves each generator exactly where those draws leave it."""

    def __init__(self, rngs: Sequence[np.random.Generator], size: int, block: int = 64) -> None:
        self.rngs = list(rngs)
        self.size = size
        self.block = block
        self._end = [r.bit_generator.state for r in self.rngs]
        self._start = self._end
        self._buf = np.empty((size, len(self.rngs), 0))
        self._pos = 0

    def __call__(self) -> np.ndarray:
        if self._pos >= self._buf.shape[2]:
            self._refill()
        out = self._buf[:, :, self._pos]
        self._pos += 1
        return out

    def _refill(self) -> None:
        rows = []
        self._start = self._end
        for r, state in zip(self.rngs, self._end, strict=True):
            r.bit_generator.state = state
            rows.append(r.standard_normal(self.size * self.block))
        self._end = [r.bit_generator.state for r in self.rngs]
        # run i's draws in order: sample k, channel c is draw k·size + c
        self._buf = np.stack(rows).reshape(len(self.rngs), self.block, self.size).transpose(2, 0, 1)
        self._pos = 0

    def release(self) -> None:
        """Each generator where its run's draws so far leave it."""
        if self._buf.shape[2] == 0:
            return
        for r, state in zip(self.rngs, self._start, strict=True):
            r.bit_generator.state = state
            if self._pos:
                r.standard_normal(self.size * self._pos)


def _sensor(members: Sequence[_SampledSensor]) -> _SampledSensor:
    s0 = members[0]
    vec = copy.copy(s0)
    vec.ops = ARRAY_OPS
    vec.shape = (s0.size, len(members))
    vec.value = np.stack([m.value for m in members], axis=-1)
    vec._next_k = _stack_scalars([m._next_k for m in members])
    vec.sample_time = _stack_scalars([m.sample_time for m in members])
    vec.normals = NormalBlocks([m.rng for m in members], s0.size)
    return vec


class ColumnAllocator:
    """The runs' own allocators for `HoverController.act` on B runs: column i of a (6, B)
    wrench is allocated as run i's allocator would (saturation is per run). A run whose
    allocation raises (a non-finite demand) is recorded in `failed` and gets zero thrust.

    `Allocator.allocate`'s fast path (the minimum-norm thrusts within the limits) runs on
    all columns at once, its sums in its order; only the columns beyond a limit go to their
    run's allocator. `scatter` leaves each run's allocator as its own calls would have."""

    def __init__(self, allocators: Sequence[Any], failed: set[int]) -> None:
        self.allocators = list(allocators)
        a0 = self.allocators[0]
        self.B, self.n = a0.B, a0.n
        self.max_forward, self.max_reverse = a0.max_forward, a0.max_reverse
        self.failed = failed
        self._shared = all(
            al._pinv_rows == a0._pinv_rows and al._rows == a0._rows
            and (al._lo, al._hi) == (a0._lo, a0._hi) for al in self.allocators
        )  # fmt: skip
        self._pinv = np.array(a0._pinv_rows)  # (n, len(controlled))
        B = len(self.allocators)
        self._sat = np.array([al.saturated for al in self.allocators], dtype=float).T
        self._fast = np.zeros(B, dtype=bool)  # the columns the last call solved here
        self._thrust = np.zeros((self.n, B))

    @property
    def saturated(self) -> np.ndarray:
        """(n, B) each run's `Allocator.saturated` of its last allocation, 1.0/0.0."""
        return self._sat.copy()

    def allocate_columns(self, wrench: np.ndarray, out: np.ndarray) -> np.ndarray:
        B = len(self.allocators)
        if self._shared:
            tc = np.broadcast_to(wrench, (6, B))[list(self.allocators[0]._rows)]
            full = np.zeros((self.n, B))
            for j in range(tc.shape[0]):  # Allocator.allocate's sums, term by term from 0
                full += self._pinv[:, j : j + 1] * tc[j]
            a0 = self.allocators[0]
            fast = (full.min(axis=0) >= a0._lo) & (full.max(axis=0) <= a0._hi)
        else:
            fast = np.zeros(B, dtype=bool)
        self._fast = fast
        if fast.any():
            out[:, fast] = full[:, fast]
            self._thrust[:, fast] = full[:, fast]
            self._sat[:, fast] = 0.0
        for i in np.flatnonzero(~fast).tolist():
            al = self.allocators[i]
            try:
                out[:, i] = al.allocate(wrench[:, i])
                self._sat[:, i] = al.saturated
            except Exception:  # that run is lost; the others go on
                self.failed.add(i)
                out[:, i] = 0.0
        return out

    def scatter(self) -> None:
        """Each run's allocator as its last call left it (the columns solved here)."""
        for i in np.flatnonzero(self._fast).tolist():
            al = self.allocators[i]
            al.thrust[:] = self._thrust[:, i]
            al.scales = [1.0] * len(al._levels)
            al.saturated = [False] * al.n


class _Monitors:
    """The runs' alert monitors (sim/uvms/alerts.py) as one: a `LossOfControlMonitor` with
    ARRAY_OPS whose alerts' states (raised, timer) and thresholds are arrays over the runs, so
    `update` is its own rule on the columns; `scatter` writes the states back into the runs'
    monitors."""

    def __init__(self, monitors: Sequence[LossOfControlMonitor]) -> None:
        self.monitors = list(monitors)
        vec = self._vec = copy.copy(self.monitors[0])
        vec.ops = ARRAY_OPS
        th = [m.thresholds for m in self.monitors]
        vec.thresholds = SimpleNamespace(
            **{f: np.array([getattr(t, f) for t in th]) for f in type(th[0]).model_fields}
        )
        vec._states = {}
        for a in ALERTS:
            st = copy.copy(self.monitors[0]._states[a])
            st.active = np.array([m._states[a].active for m in self.monitors])
            st._timer = np.array([m._states[a]._timer for m in self.monitors])
            vec._states[a] = st

    def flags(self) -> np.ndarray:
        """(n_alerts, B) 1.0/0.0, `LossOfControlMonitor.flags` of each run."""
        return np.array([self._vec._states[a].active for a in ALERTS], dtype=float)

    def update(self, dt: float, depth_error_m, heading_error_deg, pitch_deg, roll_deg,
               hull_out_m) -> None:  # fmt: skip
        """`LossOfControlMonitor.update` of every run, (B,) inputs."""
        self._vec.advance(dt, depth_error_m, heading_error_deg, pitch_deg, roll_deg, hull_out_m)

    def scatter(self) -> None:
        """Each run's monitor at these states."""
        for a in ALERTS:
            st = self._vec._states[a]
            for m, active, timer in zip(
                self.monitors, st.active.tolist(), st._timer.tolist(), strict=True
            ):
                m._states[a].active, m._states[a]._timer = active, timer


class _Disturbances:
    """The runs' own `DisturbanceSet`s as `UVMSSimulation._disturb` uses one: each run's
    items, schedules and generators, the sums as (3, B) or (6, B) columns. A run whose set
    raises is recorded in `failed` and gets zeros."""

    def __init__(self, sets: Sequence[Any], failed: set[int]) -> None:
        self.sets = list(sets)
        self.failed = failed
        B = len(self.sets)
        self._current, self._wrench = np.zeros((3, B)), np.zeros((6, B))

    def __len__(self) -> int:
        return max(len(s) for s in self.sets)

    def _each(self, out: np.ndarray | None, fn) -> np.ndarray | None:
        for i, s in enumerate(self.sets):
            try:
                value = fn(i, s)
                if out is not None:
                    out[:, i] = value
            except Exception:  # that run is lost; the others go on
                self.failed.add(i)
                if out is not None:
                    out[:, i] = 0.0
        return out

    def advance(self, t: float, dt: float) -> None:
        self._each(None, lambda i, s: s.advance(t, dt))

    def current_ned(self, t: float) -> np.ndarray:
        return self._each(self._current, lambda i, s: s.current_ned(t))

    def ambient_current_ned(self) -> np.ndarray:
        # a new array each call, as `DisturbanceSet.ambient_current_ned` (the caller keeps it)
        return self._each(np.zeros((3, len(self.sets))), lambda i, s: s.ambient_current_ned())

    def wrench_body(self, t: float, R: np.ndarray) -> np.ndarray:
        # each run's rotation contiguous, as its single run's: products with a strided
        # matrix take another BLAS path and differ in the last bit
        return self._each(
            self._wrench, lambda i, s: s.wrench_body(t, np.ascontiguousarray(R[:, :, i]))
        )


class _Bank:
    """The thrusters of B runs as `_sense` reads them: `wrench` (6, B), `thrust` (n, B)."""

    def __init__(self, thrust: np.ndarray, wrench: np.ndarray) -> None:
        self.thrust, self.wrench = thrust.T, wrench.T


class _Plant:
    """The plants of B runs as the loop reads them: q, v, v̇ (n, B) views of the (B, n)
    arrays the compiled call steps; rotation (3, 3, B) and rpy (3, B) from each run's
    quaternion as `FastUVMSPlant.rotation` (chain.orientations_into), refreshed by
    `refresh`."""

    def __init__(self, lockstep: Lockstep, plant0: Any) -> None:
        self._ls = lockstep
        self._plant0 = plant0
        self.model, self.bmodel = plant0.model, plant0.bmodel
        self.effort_limit = plant0.effort_limit
        self.hull_height = plant0.hull_height
        self.D_lin, self.D_quad = plant0.D_lin, plant0.D_quad
        self._refreshed: np.ndarray | None = None  # the q of the last `refresh`

    def submerged_fraction(self) -> np.ndarray:
        """(B,) each run's `UVMSPlant.submerged_fraction` at the lockstep's q (its formula on
        the column of depths)."""
        h = self.hull_height
        return np.minimum(1.0, np.maximum(0.0, (self._ls.q[:, 2] + 0.5 * h) / h))

    def coupling_wrench_on_vehicle(self) -> np.ndarray:
        """(6, B) each run's `FastUVMSPlant.coupling_wrench_on_vehicle` after the last compiled
        call: its q, v, v̇ and held current (the rows the call stepped with)."""
        ls, p0 = self._ls, self._plant0
        if p0._coupling_arrays is None:
            p0.coupling_wrench_on_vehicle()  # builds the constant arrays
        out = np.empty((len(ls.q), 6))
        coupling_many(ls.flat, ls.q, ls.v, ls.vdot, ls.v_c, *p0._coupling_arrays, out)
        return out.T

    @property
    def q(self) -> np.ndarray:
        return self._ls.q.T

    @property
    def v(self) -> np.ndarray:
        return self._ls.v.T

    @property
    def vdot(self) -> np.ndarray:
        return self._ls.vdot.T

    def refresh(self, members: Sequence[UVMSSimulation]) -> None:
        """Each member's plant at the lockstep's q; rotation and rpy from them. Skipped at
        the q of the last refresh (a record and the next tick's disturbances read one q)."""
        if self._refreshed is not None and np.array_equal(self._refreshed, self._ls.q):
            return
        q = self._refreshed = self._ls.q.copy()
        for i, m in enumerate(members):
            m.plant.q = q[i].copy()
        B = len(members)
        self.rotation, self.rpy = np.empty((3, 3, B)), np.empty((3, B))
        orientations_into(q, self.rotation, self.rpy)  # FastUVMSPlant.rotation, .rpy


class Lockstep(UVMSSimulation):
    """The closed loops of `members` (one scenario, one parameter set, at one step k) advanced
    together (module docstring). `advance(n)` stops early, after the step in which a run was
    lost (raised or went non-finite): `lost` then names them (indices into `members`); `sync`
    writes the state back into the members."""

    KERNEL_SERVO = False  # the servo of B runs on (4, B) arrays (`_servo`)

    def __init__(self, members: Sequence[UVMSSimulation]) -> None:
        self.members = ms = list(members)
        m0 = ms[0]
        if len({m.k for m in ms}) != 1:
            raise ValueError("lockstep members must be at the same step")
        B = len(ms)
        # structure shared by all runs (the same scenario and parameters)
        for name in ("scenario", "params", "dt", "control_every", "control_dt", "rho",
                     "presets", "design", "arm_every", "_schedule", "fast", "plant_class",
                     "gains"):  # fmt: skip
            setattr(self, name, getattr(m0, name))
        if any(m.pilot is not None for m in ms):  # a console's policy flies one run alone
            raise ValueError("lockstep members must not have a pilot (sim/envs/pilot.py)")
        self.pilot = None
        self.k, self.t = m0.k, m0.t
        self._next_event = m0._next_event
        self._commanded = _stack_scalars([m._commanded for m in ms])
        if isinstance(self._commanded, np.ndarray):
            raise ValueError("lockstep members must all have had an outside command, or none")
        self.lost: set[int] = set()
        # plant and thruster state, (B, n) rows for the compiled call
        p0 = m0.plant
        self.flat = p0.flat
        self.q = np.stack([m.plant.q for m in ms])
        self.v = np.stack([m.plant.v for m in ms])
        self.vdot = np.stack([m.plant.vdot for m in ms])
        self.thrust = np.stack([m.bank.thrust for m in ms])
        self.wrench = np.stack([m.bank.wrench for m in ms])
        bank0 = m0.bank
        if bank0._dt != self.dt:
            bank0._dt, bank0._gain = self.dt, -math.expm1(-self.dt / bank0.time_constant)
        self._B, self._gain = bank0.B, bank0._gain
        self.cmd = np.empty_like(self.thrust)
        self.jt = np.empty((B, 4))
        self.v_c, self.a_c, self.ext = np.zeros((B, 3)), np.zeros((B, 3)), np.zeros((B, 6))
        self._damping, self._added = np.zeros((B, 6)), np.zeros((B, 6))
        self._tj, self._s_sub = np.zeros((B, 4)), np.ones(B)
        self._plant_steps = 0
        self._stepped = False  # the damping rows `record_rows` reads are the last call's
        self._plant_t = p0.t  # as each plant sums it: n·dt per compiled call
        self.plant = _Plant(self, p0)
        self.bank = _Bank(self.thrust, self.wrench)
        self.allocator = ColumnAllocator([m.allocator for m in ms], self.lost)
        # the loop's own state, gathered over the runs
        self.hover = gather([m.hover for m in ms])
        self.hover.allocator = self.allocator
        self.hover.inputs = None
        self.estimator = self.hover.estimator
        suite = copy.copy(m0.sensors)
        suite.depth = _sensor([m.sensors.depth for m in ms])
        suite.attitude = _sensor([m.sensors.attitude for m in ms])
        suite.gyro = _sensor([m.sensors.gyro for m in ms])
        self.sensors: SensorSuite = suite
        arm = copy.copy(m0.arm)
        arm.refs = [gather_lanes([m.arm.refs for m in ms])]
        arm.cores = [gather_lanes([m.arm.cores for m in ms])]
        for name in ("bias", "inertia", "torque", "S"):
            setattr(arm, name, np.stack([getattr(m.arm, name) for m in ms], axis=-1))
        self.arm: ArmController = arm
        self._arm_limits = np.asarray(m0.arm._limits)[:, None]
        self.joint_torque = np.stack([m.joint_torque for m in ms], axis=-1)
        self.thrust_command = self.hover.thrust_command
        self.meas = _gather_meas([m.meas for m in ms])
        self.k_true = [np.array([m.k_true[c] for m in ms]) for c in (0, 1)]
        self.action = _gather_action([m.action for m in ms])
        self.disturbances = _Disturbances([m.disturbances for m in ms], self.lost)
        self._monitors = _Monitors([m.monitor for m in ms])
        for name in _HELD:
            setattr(self, name, np.stack([getattr(m, name) for m in ms], axis=-1))
        self._plant_inputs = tuple(
            x if x.any() else None for x in (self.current, self.ext_wrench, self.current_accel)
        )
        self._hold_inputs()

    # records -------------------------------------------------------------------------------
    @property
    def monitor(self) -> _Monitors:
        """The runs' alert monitors as one (`_Monitors`), as `record_values` reads one."""
        return self._monitors

    def current_drag_body(self) -> np.ndarray:
        """(3, B) `UVMSSimulation.current_drag_body` of each run (zeros for a run in still
        water) from the last compiled call's damping rows."""
        current = np.broadcast_to(self.current, (3, len(self.members)))
        still = still_water_drag(self.plant.D_lin, self.plant.D_quad, self.plant.v[:3])
        return np.where(np.count_nonzero(current, axis=0) > 0, self._damping.T[:3] - still, 0.0)

    def record_values(self) -> dict[str, Any]:
        """`UVMSSimulation.record_values` of the B runs: numbers (B,) and vectors (k, B), or
        one value for all (the rows `signals.rows` lays out)."""
        values = super().record_values()
        target = np.broadcast_to(self.arm.refs[0].target, (4, len(self.members)))  # (4, 1) set
        values["joint_target_deg"] = target / DEG
        return values

    def record_rows(self) -> np.ndarray:
        """(B, n) each run's `record_row` at the lockstep's state, without a `sync`: what a
        campaign records at every control tick (sync writes hundreds of numbers into each
        run). Row i equals run i's `record_row` after a sync, number for number
        (tests/test_batch.py); call it after `advance`, not before the first."""
        if not self._stepped:
            raise ValueError("record_rows: the lockstep has not stepped since it was built")
        self.plant.refresh(self.members)
        return signals.rows(self.record_values(), len(self.members))

    # the parts per run ---------------------------------------------------------------------
    def _guard(self, i: int, fn) -> None:
        try:
            fn()
        except Exception:  # that run is lost; the batch goes on
            self.lost.add(i)

    def _disturb(self) -> None:
        """`UVMSSimulation._disturb` on the runs' own disturbance sets (`_Disturbances`), at
        the lockstep's state; its held inputs into the compiled call's rows."""
        self.plant.refresh(self.members)
        super()._disturb()
        self._hold_inputs()

    def _hold_inputs(self) -> None:
        """The held disturbance inputs into the compiled call's (B, 3) and (B, 6) rows."""
        for rows, x in zip((self.v_c, self.ext, self.a_c), self._plant_inputs, strict=True):
            rows[:] = 0.0 if x is None else x.T

    def _supervise(self) -> None:
        """The alert monitor and the arm's model terms, per run (their objects)."""
        B = len(self.members)
        plant = self.plant
        self._monitors.update(
            self.control_dt,
            *(np.broadcast_to(x, (B,)) for x in self._monitor_inputs()),
            (1.0 - plant.submerged_fraction()) * plant.hull_height,
        )
        v_meas = self._measured_velocity()
        arm = self.arm
        compiled = arm.compiled is not None
        if not compiled:
            for i, m in enumerate(self.members):
                self._guard(i, lambda m=m, i=i: m.arm.update_model(
                    m.plant.q, np.ascontiguousarray(v_meas[:, i])))  # fmt: skip
        if compiled:  # every run's model terms in one compiled call (the runs' own numbers)
            arm.bias, arm.inertia = np.empty((4, B)), np.empty((4, B))
            arm_kernel.model_terms_many(
                *arm.compiled, self.q, np.ascontiguousarray(v_meas.T), arm.bias, arm.inertia
            )
        else:
            arm.bias = np.stack([m.arm.bias for m in self.members], axis=-1)
            arm.inertia = np.stack([m.arm.inertia for m in self.members], axis=-1)

    def _servo(self) -> None:
        if self.k % self.arm_every == 0:
            arm = self.arm
            q, v = self.plant.q, self.plant.v
            arm.torque, arm.S = arm.law(
                arm.refs[0], arm.cores[0], q[7:], v[6:], arm.bias, arm.inertia,
                self._arm_limits,
            )  # fmt: skip
            self.joint_torque = arm.torque

    def set_arm_target(self, joints) -> None:
        q = self._joints(joints)
        lo = self.plant.model.lowerPositionLimit[7:]
        hi = self.plant.model.upperPositionLimit[7:]
        self.arm.refs[0].target = np.clip(q, lo, hi)[:, None]

    # stepping ------------------------------------------------------------------------------
    def advance(self, n: int) -> int:
        """Up to ``n`` steps of every run; returns the steps taken (fewer once a run is
        lost: `lost`)."""
        end = self.k + n
        start = self.k
        while self.k < end and not self.lost:
            self._tick()
            m = self._quiet_steps(end - self.k)
            self.cmd[:] = self.thrust_command.T
            self.jt[:] = np.asarray(self.joint_torque).T
            try:
                advance_many(
                    self.flat, m, self.dt, self.q, self.v, self.vdot, self.thrust, self.cmd,
                    self._B, self._gain, self.wrench, self.jt, self.v_c, self.a_c, self.ext,
                    self._damping, self._added, self._tj, self._s_sub,
                )  # fmt: skip
            except Exception:  # numerically lost: find the runs below
                self.lost.update(range(len(self.members)))
            self.k += m
            self.t = self.k * self.dt
            self._plant_steps += m
            self._stepped = True
            self._plant_t += m * self.dt
            bad = ~(np.isfinite(self.q).all(axis=1) & np.isfinite(self.v).all(axis=1))
            self.lost.update(np.flatnonzero(bad).tolist())
        return self.k - start

    def sync(self) -> None:
        """Write the lockstep state into the members: each is then its single run at step k."""
        ms, B = self.members, len(self.members)
        scatter(self.hover, [m.hover for m in ms])
        self._monitors.scatter()
        self.allocator.scatter()
        inputs = self.hover.inputs
        for s in (self.sensors.depth, self.sensors.attitude, self.sensors.gyro):
            s.normals.release()
        for name in ("depth", "attitude", "gyro"):
            vec = getattr(self.sensors, name)
            for i, m in enumerate(ms):
                sm = getattr(m.sensors, name)
                sm.value = vec.value[:, i].copy()
                sm._next_k = _element(vec._next_k, i, B)
                sm.sample_time = _element(vec.sample_time, i, B)
        scatter_lanes(self.arm.refs[0], [m.arm.refs for m in ms])
        scatter_lanes(self.arm.cores[0], [m.arm.cores for m in ms])
        jt = np.broadcast_to(self.joint_torque, (4, B))
        k_true = [_elements(self.k_true[c], B) for c in (0, 1)]
        meas = None if self.meas is None else _meas_each(self.meas, B)
        each = None if inputs is None else [_inputs_each(x, B) for x in inputs]
        for i, m in enumerate(ms):
            for name in ("bias", "inertia", "torque", "S"):
                getattr(m.arm, name)[...] = getattr(self.arm, name)[:, i]
            # after a servo tick the member's joint torque is its arm's (as the single run's)
            m.joint_torque = m.arm.torque if self.k > 0 else jt[:, i].copy()
            m.k, m.t = self.k, self.t
            m._next_event, m._commanded = self._next_event, self._commanded
            m.thrust_command = m.hover.thrust_command
            for name in _HELD:
                v = getattr(self, name)
                setattr(m, name, (v if v.ndim == 1 else v[:, i]).copy())
            m._plant_inputs = tuple(
                x if np.count_nonzero(x) else None
                for x in (m.current, m.ext_wrench, m.current_accel)
            )
            m.k_true = [float(k_true[0][i]), float(k_true[1][i])]
            if meas is not None:
                m.meas = meas[i]
            if each is not None:
                m.hover.inputs = tuple(x[i] for x in each)
            p = m.plant
            p.q = self.q[i].copy()
            p.v[:] = self.v[i]
            p.vdot[:] = self.vdot[i]
            m.bank.thrust[:] = self.thrust[i]
            m.bank.wrench[:] = self.wrench[i]
            if self._plant_steps:
                p._damping[:] = self._damping[i]
                p._added[:] = self._added[i]
                p._tj[:] = self._tj[i]
                cur, _, acc = m._plant_inputs
                p.finish(0, self.dt, float(self._s_sub[i]), cur, acc)
                p.t = self._plant_t
        self._plant_steps = 0


def _gather_meas(meas: Sequence[Measurements | None]) -> Measurements | None:
    if meas[0] is None:
        return None
    m0 = meas[0]
    return Measurements(
        m0.t, np.array([m.depth for m in meas]), np.stack([m.rpy for m in meas], axis=-1),
        np.stack([m.omega for m in meas], axis=-1), m0.new_depth, m0.new_attitude, m0.new_gyro,
    )  # fmt: skip


def _meas_each(meas: Measurements, n: int) -> list[Measurements]:
    """Each run's measurements of the gathered ones."""
    rpy = np.broadcast_to(meas.rpy, (3, n)).T.copy()
    omega = np.broadcast_to(meas.omega, (3, n)).T.copy()
    flags = (meas.new_depth, meas.new_attitude, meas.new_gyro)
    return [
        Measurements(meas.t, d, rpy[i].copy(), omega[i].copy(), *flags)
        for i, d in enumerate(_elements(meas.depth, n))
    ]


def _inputs_each(x: ChannelInputs, n: int) -> list[ChannelInputs]:
    """Each run's channel inputs of the gathered ones."""
    refs = [_elements(r, n) for r in x.ref]
    return [
        ChannelInputs(x1, x2, tuple(r[i] for r in refs), F, applied)
        for i, (x1, x2, F, applied) in enumerate(
            zip(*(_elements(v, n) for v in (x.x1, x.x2, x.F, x.applied)), strict=True)
        )
    ]


def _gather_action(actions: Sequence[tuple[str, np.ndarray] | None]):
    if actions[0] is None:
        if any(a is not None for a in actions):
            raise ValueError("lockstep runs take actions all or none")
        return None
    kinds = {a[0] for a in actions}
    if len(kinds) != 1:
        raise ValueError(f"lockstep runs take one kind of action, got {sorted(kinds)}")
    return actions[0][0], np.stack([a[1] for a in actions], axis=-1)
