"""B runs of one UVMS scenario stepped in lockstep: the batched closed loop, for campaigns over
seeds and for vector environments (a Gymnasium `VectorEnv` builds on `BatchedUVMS`).

Contract (what a caller may rely on)
------------------------------------
``BatchedUVMS(scenario, size, depth_mode=None, heading_mode=None, params=None)``
    B = ``size`` members, every one the scenario's closed loop (`UVMSSimulation`, compiled
    plant). Member i is exactly the single run ``UVMSSimulation(scenario with seed=seeds[i])``:
    the same seeded generators (disturbances, sensor noise), the same numbers draw for draw
    (tests/test_batch.py holds them equal).
``reset(seeds) -> BatchObservation``
    All B members back at t = 0 with these B seeds (ints ≥ 0), each exactly as if built with
    its seed (the members are built once; a reset restores them and reseeds their streams).
``step(actions=None, n_steps=None, kind="channels") -> BatchStep``
    Advance every member ``n_steps`` physics steps (default: one control period,
    ``control_every`` steps = 10 ms at the default rates). ``actions``:
      * None: the built-in controllers (the scenario's or the constructor's modes) act;
      * kind "channels", shape (B, 2): (depth force, heading moment), each in [−1, 1] as a
        fraction of that channel's limit τ_max (`CHANNEL_LIMITS`), replacing the depth and
        heading controllers' output; roll hold and surge feed-forward stay built in; the wrench
        is allocated to the thrusters as the controllers' would be;
      * kind "thrusters", shape (B, 4): one command per thruster in [−1, 1], as a fraction of
        its forward (> 0) or reverse (< 0) limit, applied as given.
    Values outside [−1, 1] are clipped; the action is held (zero-order) over the ``n_steps``
    and applied at every control tick in them. Members that lost numerical control (a
    non-finite state, or the plant raised) are frozen and flagged ``failed``; the others go on.
``observe() -> BatchObservation``: the observation now, without stepping.

Arrays returned (float64 unless said; B rows, one per member, in member order)
    ``BatchObservation.obs``: (B, len(OBS_NAMES)), what the controllers see: the measured
    depth, attitude and rates, the heave filter's estimates, the shaped references, the tracking
    errors on the estimates, the observers' and adaptive gains' states, the last demanded
    channel efforts (normalised) and the thrust commands (N). Columns named in ``OBS_NAMES``
    (SI units, angles in rad).
    ``BatchObservation.t``: (B,) sim time, s.
    ``BatchStep``: ``obs``/``t`` as above after the step, and the per-member metric terms over
    the step (sampled at each control tick in it, mean over the ticks):
      ``depth_sq``: mean (z − z_ref)² of the TRUE depth, m²; ``heading_sq``: mean wrapped
      (ψ − ψ_ref)² of the true heading, rad²; ``effort``: mean (τ_z/τ_z,max)² + (τ_n/τ_n,max)²
      of the demanded channel efforts (dimensionless, 0..2);
      ``depth_error``/``heading_error``: the true errors at the end of the step (m, rad);
      ``loss``: (B,) bool, any loss-of-control alert raised (alerts.py: depth, heading, pitch,
      roll, surfaced) at the end of the step, or ``failed``; ``failed``: (B,) bool, frozen.
    The references are the scenario's (its schedule applies); `set_setpoints` changes them
    for all members.

Why members are `UVMSSimulation` objects: each is the single run of its seed, the state a
record, a snapshot or an observation reads. `advance` runs them in lockstep
(sim/uvms/lockstep.py): the controllers, heave filter, references, sensors and arm servo of
all members as the single run's code on arrays over the members, each member's noise from its
own generators, and the plant and thruster lag of all B members in ONE compiled call between
control and servo ticks (`fastplant.advance_many`); members with different true plants
(``plant_params``) step one by one. Still per member, in Python, at the 100 Hz ticks: the
disturbances, the thrust allocation, the alert monitor and the arm's model terms.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from sim.angles import wrap_angle
from sim.scenario import with_seed
from sim.uvms.config import UVMSScenario
from sim.uvms.lockstep import Lockstep
from sim.uvms.params import UVMSParams, load_params
from sim.uvms.simulation import UVMSSimulation

OBS_NAMES: tuple[str, ...] = (
    "depth_meas_m", "depth_hat_m", "depth_rate_hat_mps", "w_hat_mps",
    "roll_meas_rad", "pitch_meas_rad", "heading_meas_rad",
    "p_meas_rps", "q_meas_rps", "r_meas_rps",
    "depth_ref_m", "depth_ref_rate_mps", "depth_ref_acc_mps2",
    "heading_ref_rad", "heading_ref_rate_rps", "heading_ref_acc_rps2",
    "depth_error_hat_m", "heading_error_meas_rad",
    "sigma_depth", "j_hat_depth_mps2", "k_hat_depth_mps2",
    "sigma_heading", "j_hat_heading_rps2", "k_hat_heading_rps2",
    "effort_depth", "effort_heading",
    "thrust_cmd_1_N", "thrust_cmd_2_N", "thrust_cmd_3_N", "thrust_cmd_4_N",
)  # fmt: skip
"""Observation columns (`BatchObservation.obs`). ``*_hat``: the heave Kalman filter's; ``*_ref``:
the shaped references the controllers track; ``sigma``/``j_hat``/``k_hat``: the channel's
integral sliding term, adaptive gain and observer estimate (smc.py, observer.py; 0 when the
channel's mode has none); ``effort_*``: last demanded τ_z/τ_z,max, τ_n/τ_n,max."""

ACTION_KINDS = ("channels", "thrusters")


class BatchObservation(NamedTuple):
    obs: np.ndarray  # (B, len(OBS_NAMES))
    t: np.ndarray  # (B,) s


class BatchStep(NamedTuple):
    obs: np.ndarray  # (B, len(OBS_NAMES))
    t: np.ndarray  # (B,) s
    depth_sq: np.ndarray  # (B,) m², mean over the step's control ticks
    heading_sq: np.ndarray  # (B,) rad²
    effort: np.ndarray  # (B,) dimensionless
    depth_error: np.ndarray  # (B,) m, end of step
    heading_error: np.ndarray  # (B,) rad, end of step
    loss: np.ndarray  # (B,) bool
    failed: np.ndarray  # (B,) bool


class BatchedUVMS:
    """B lockstep runs of one scenario (module docstring: the contract)."""

    def __init__(
        self,
        scenario: UVMSScenario,
        size: int,
        depth_mode: str | None = None,
        heading_mode: str | None = None,
        params: UVMSParams | None = None,
        plant_params: Sequence[UVMSParams | None] | None = None,
        seeds: Sequence[int] | None = None,
    ) -> None:
        if size < 1:
            raise ValueError(f"a batch needs at least one member, got {size}")
        self.scenario = scenario
        self.size = int(size)
        self.modes = (depth_mode, heading_mode)
        self.params = params if params is not None else load_params()
        self.plant_params = plant_params
        """Per member: the true plant's parameters (a model error, as `simulate` takes them;
        the controllers keep the nominal model), or None."""
        self.sims: list[UVMSSimulation] = []
        self._loop: Lockstep | None = None
        self._live: list[int] = []
        self.reset(seeds if seeds is not None else [scenario.seed + i for i in range(self.size)])

    # set-up ------------------------------------------------------------------------------
    def reset(self, seeds: Sequence[int]) -> BatchObservation:
        """All members back at t = 0 with these seeds (one per member). The members are built
        once; a reset restores each one's state at t = 0 and draws its seeded parts
        (disturbances, sensor noise) afresh from the new seed, which is what building it with
        that seed does (tests/test_batch.py)."""
        seeds = [with_seed(self.scenario, int(s)).seed for s in seeds]  # validated
        if len(seeds) != self.size:
            raise ValueError(f"{len(seeds)} seeds for a batch of {self.size}")
        if not self.sims:
            for i, s in enumerate(seeds):
                self.sims.append(self._build(i, s))
            self._initial = [s.snapshot() for s in self.sims]
        else:
            for sim, state, seed in zip(self.sims, self._initial, seeds, strict=True):
                sim.restore(state)
                sim.scenario = with_seed(self.scenario, seed)
                sim._seed_streams(seed)
        self.seeds = seeds
        self.failed = np.zeros(self.size, dtype=bool)
        self._loop = None
        return self.observe()

    def _build(self, i: int, seed: int) -> UVMSSimulation:
        sim = UVMSSimulation(with_seed(self.scenario, seed), *self.modes, params=self.params)
        pp = self.plant_params[i] if self.plant_params is not None else None
        if pp is not None:  # as `simulate` builds a model-error run
            true_plant = sim.plant_class(pp, rho=sim.rho)
            true_plant.q, true_plant.v = sim.plant.q.copy(), sim.plant.v.copy()
            sim.plant = true_plant
        if i == 0:
            self.dt, self.control_every = sim.dt, sim.control_every
            self._shared_plant = True
        else:  # one compiled call for all members needs one set of plant arrays
            self._shared_plant &= _same_flat(sim.plant.flat, self.sims[0].plant.flat)
        return sim

    @property
    def channel_limits(self) -> np.ndarray:
        """(2,) τ_max of depth (N) and heading (N m): what a "channels" action of ±1 means."""
        h = self.sims[0].hover
        return np.array([h.depth.tau_max, h.heading.tau_max])

    def set_setpoints(
        self, depth: float | None = None, heading_deg: float | None = None, surge=None
    ) -> None:
        for s in self.sims:
            s.set_setpoints(depth, heading_deg, surge)

    # stepping ----------------------------------------------------------------------------
    def step(
        self,
        actions: np.ndarray | None = None,
        n_steps: int | None = None,
        kind: str = "channels",
    ) -> BatchStep:
        """Advance all members (module docstring); returns the observation and metric terms."""
        n = self.control_every if n_steps is None else int(n_steps)
        if n < 0:
            raise ValueError(f"n_steps must be ≥ 0, got {n}")
        if actions is None:
            for s in self.sims:
                s.action = None
        else:
            if kind not in ACTION_KINDS:
                raise ValueError(
                    f"unknown action kind {kind!r}; choose {' or '.join(ACTION_KINDS)}"
                )
            a = np.asarray(actions, dtype=float)
            width = 2 if kind == "channels" else self.sims[0].allocator.n
            if a.shape != (self.size, width):
                raise ValueError(f"{kind} actions of shape {(self.size, width)}, got {a.shape}")
            a = np.where(np.isfinite(a), a, 0.0)
            for s, row in zip(self.sims, a, strict=True):
                s.action = (kind, row.copy())
        B = self.size
        dsq, hsq, eff = np.zeros(B), np.zeros(B), np.zeros(B)
        ticks = 0
        done = 0
        ce = self.control_every
        while done < n:
            k = self.sims[0].k
            chunk = min(ce - k % ce, n - done)
            self.advance(chunk)
            done += chunk
            if (k + chunk) % ce == 0 or done == n:  # sample once a control period, and at the end
                de, he, ef = self._terms()
                dsq += de * de
                hsq += he * he
                eff += ef
                ticks += 1
        de, he, _ = self._terms()
        if ticks:
            dsq, hsq, eff = dsq / ticks, hsq / ticks, eff / ticks
        ob = self.observe()
        loss = np.array([bool(s.monitor.active) for s in self.sims]) | self.failed
        return BatchStep(ob.obs, ob.t, dsq, hsq, eff, de, he, loss, self.failed.copy())

    def advance(self, n: int) -> None:
        """n physics steps of every live member: `UVMSSimulation.advance`'s loop for all of
        them at once (sim/uvms/lockstep.py: the control, sensor, filter and servo ticks on
        arrays over the members, the plants in one compiled call); each member then is its
        single run at the new step. Members with different true plants step one by one, and
        a batch of one runs its member's own loop (plain floats are faster for one run)."""
        live = [i for i in range(self.size) if not self.failed[i]]
        if not live:
            return
        if not self._shared_plant or len(live) == 1:  # one member: its own (float) loop
            for i in live:
                self._guarded(i, lambda s=self.sims[i]: s.advance(n))
            return
        self._lockstep(n, keep=False)

    def _lockstep(self, n: int, keep: bool, sync: bool = True) -> None:
        """n steps of the live members in lockstep, synced into them at the end; a member
        lost on the way (raised, non-finite) is frozen there and the rest go on. ``keep``:
        the lockstep state is kept for the next call (the members were not changed from
        outside since: `simulate_batch`), else gathered from the members afresh. With
        ``keep`` and not ``sync`` the members are left behind (synced only when one is
        lost): the caller reads the lockstep (`Lockstep.record_rows`), never the members."""
        loop = self._loop if keep else None
        while n > 0:
            live = [i for i in range(self.size) if not self.failed[i]]
            if not live:
                break
            if loop is None:
                try:
                    loop = Lockstep([self.sims[i] for i in live])
                except ValueError:  # members not in lockstep (outside commands differ)
                    for i in live:
                        self._guarded(i, lambda s=self.sims[i], n=n: s.advance(n))
                    return
                self._live = live
            n -= loop.advance(n)
            if sync or not keep or loop.lost:
                loop.sync()
            if loop.lost:
                for j in loop.lost:
                    self.failed[self._live[j]] = True
                for i in self._live:  # a member that came back non-finite from the sync
                    s = self.sims[i]
                    if not (np.isfinite(s.plant.q).all() and np.isfinite(s.plant.v).all()):
                        self.failed[i] = True
                loop = None
        self._loop = loop if keep else None

    def _guarded(self, i: int, fn) -> None:
        try:
            fn()
        except Exception:  # a member's loop raised: it is frozen, the batch goes on
            self.failed[i] = True
            return
        s = self.sims[i]
        if not (np.isfinite(s.plant.q).all() and np.isfinite(s.plant.v).all()):
            self.failed[i] = True

    # observations ------------------------------------------------------------------------
    def _terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """True depth and heading errors (m, rad) and the normalised effort, per member."""
        B = self.size
        de, he, ef = np.zeros(B), np.zeros(B), np.zeros(B)
        for i, s in enumerate(self.sims):
            if self.failed[i]:
                continue
            h = s.hover
            de[i] = s.plant.q[2] - h.depth_ref.x0
            he[i] = wrap_angle(s.plant.rpy[2] - h.heading_ref.x0)
            w = h.wrench
            ef[i] = (w[2] / h.depth.tau_max) ** 2 + (w[5] / h.heading.tau_max) ** 2
        return de, he, ef

    def observe(self) -> BatchObservation:
        obs = np.zeros((self.size, len(OBS_NAMES)))
        t = np.zeros(self.size)
        for i, s in enumerate(self.sims):
            t[i] = s.t
            obs[i] = _observation(s)
        return BatchObservation(obs, t)


def _observation(s: UVMSSimulation) -> list[float]:
    """One member's `OBS_NAMES` row: only what its controllers see."""
    h = s.hover
    meas = s.meas
    if meas is None:  # before the first control tick: the initial readings, noise-free
        rpy = s.plant.rpy
        depth, omega = float(s.plant.q[2]), s.plant.v[3:6]
    else:
        depth, rpy, omega = meas.depth, meas.rpy, meas.omega
    z_hat = float(s.estimator.state[0])
    dr = h.depth_ref.outputs()
    hr = h.heading_ref.outputs()
    d, hd = h.depth.out, h.heading.out
    w = h.wrench
    return [
        depth, z_hat, h.z_dot_hat, h.w_hat,
        rpy[0], rpy[1], wrap_angle(rpy[2]),
        omega[0], omega[1], omega[2],
        dr[0], dr[1], dr[2],
        wrap_angle(hr[0]), hr[1], hr[2],
        z_hat - dr[0], wrap_angle(rpy[2] - hr[0]),
        d.sigma, d.j_hat, d.k_hat, hd.sigma, hd.j_hat, hd.k_hat,
        w[2] / h.depth.tau_max, w[5] / h.heading.tau_max,
        *h.thrust_command,
    ]  # fmt: skip


def _same_flat(a: tuple, b: tuple) -> bool:
    """Two plants' compiled arrays equal (the same parameters)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            if not (isinstance(y, np.ndarray) and x.shape == y.shape and np.array_equal(x, y)):
                return False
        elif x != y and not (isinstance(x, float) and math.isnan(x) and math.isnan(y)):
            return False
    return True


def simulate_batch(
    scenario: UVMSScenario,
    seeds: Sequence[int],
    depth_mode: str | None = None,
    heading_mode: str | None = None,
    plant_params: Sequence[UVMSParams | None] | None = None,
    on_progress: Callable[[float], None] | None = None,
) -> list[dict[str, np.ndarray] | None]:
    """`simulation.simulate` for each seed, the runs batched: per seed the recorded columns
    (the same numbers as ``simulate(with_seed(scenario, seed), ...)``), or None for a member
    that raised or diverged. ``on_progress(fraction)``: told the fraction of the run's steps
    done after each second of sim time (a campaign's bar between its tasks' ends)."""
    from sim.uvms.simulation import RECORD_COLUMNS

    batch = BatchedUVMS(
        scenario, len(seeds), depth_mode, heading_mode, plant_params=plant_params, seeds=seeds
    )
    rows: list[list[Any]] = [[] for _ in seeds]
    total, done, told = scenario.simulation.n_steps, 0, 0
    for chunk, record in scenario.simulation.record_chunks():
        loop = None
        if batch._shared_plant and batch.size > 1:  # nothing changes the members from outside
            batch._lockstep(chunk, keep=True, sync=False)
            loop = batch._loop
        else:
            batch.advance(chunk)
        done += chunk
        if on_progress is not None and done - told >= scenario.simulation.rate_hz:
            told = done
            on_progress(done / total)
        if not record:
            continue
        if loop is not None and loop._stepped:  # the rows from the lockstep, members unsynced
            for i, row in zip(batch._live, loop.record_rows(), strict=True):
                rows[i].append(row)
        else:
            for i, s in enumerate(batch.sims):
                if not batch.failed[i]:
                    rows[i].append(s.record_row())
    out: list[dict[str, np.ndarray] | None] = []
    for i, r in enumerate(rows):
        if batch.failed[i]:
            out.append(None)
            continue
        table = np.array(r, dtype=float)
        out.append({name: table[:, j] for j, name in enumerate(RECORD_COLUMNS)})
    return out
