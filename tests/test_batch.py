"""The batched closed loop (sim/uvms/batch.py): every member is the single run of its seed,
external actions act through the channel limits, the loss-of-control flag follows the alerts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sim.scenario import load_scenario, with_seed
from sim.uvms.batch import OBS_NAMES, BatchedUVMS
from sim.uvms.simulation import RECORD_COLUMNS, UVMSSimulation


def _short(name: str, seconds: float):
    sc = load_scenario(name)
    return sc.model_copy(
        update={"simulation": sc.simulation.model_copy(update={"duration": seconds})}
    )


def test_members_equal_their_single_runs() -> None:
    """pool-depth past its first water-jet bursts (t ≈ 20-28 s), sensor noise on: each member's
    state, measurements and record are the single `UVMSSimulation` of its seed's, bit for
    bit (the same compiled arithmetic, each run's products as its single run computes them,
    the same draws)."""
    sc = load_scenario("pool-depth")
    assert sc.disturbances and sc.sensors.noise
    seeds = [0, 5, 9]
    batch = BatchedUVMS(sc, len(seeds), "ndo-asmc", "ndo-asmc")
    batch.reset(seeds)
    n = 28_000
    for _ in range(n // 1000):
        out = batch.step(None, 1000)
    assert not out.failed.any()
    depths = []
    for seed, member in zip(seeds, batch.sims, strict=True):
        single = UVMSSimulation(with_seed(sc, seed), "ndo-asmc", "ndo-asmc")
        single.advance(n)
        assert member.k == single.k == n
        assert np.array_equal(member.plant.q, single.plant.q)
        assert np.array_equal(member.plant.v, single.plant.v)
        assert member.meas.depth == single.meas.depth
        assert np.array_equal(member.hover.thrust_command, single.hover.thrust_command)
        assert member.record_row() == single.record_row()
        depths.append(single.plant.q[2])
    assert len(set(depths)) == len(seeds)  # the seeds give different runs (jets, noise)
    row = dict(zip(OBS_NAMES, out.obs[0], strict=True))
    assert row["depth_meas_m"] == pytest.approx(batch.sims[0].meas.depth)
    assert out.depth_error[0] == pytest.approx(
        batch.sims[0].plant.q[2] - batch.sims[0].hover.depth_ref.x0
    )


def test_members_that_saturate_and_members_that_do_not_equal_their_single_runs() -> None:
    """Members given their own setpoints, one a surge and turn that saturate the thrusters
    after ~2.4 s, one a turn that does not, one none: the lockstep solves the unsaturated
    columns on arrays and sends the saturated ones to their runs' allocators
    (lockstep.ColumnAllocator), and the alert monitors run on arrays; each member's rows,
    allocator and alerts equal its single run's, bit for bit, synced and unsynced."""
    sc = _short("pool-depth", 5.0)
    seeds = [2, 3, 7]
    setpoints = [{"surge": 1.7, "heading_deg": 120.0}, {"heading_deg": 120.0}, {}]
    batch = BatchedUVMS(sc, len(seeds), "asmc", "asmc", seeds=seeds)
    singles = [UVMSSimulation(with_seed(sc, s), "asmc", "asmc") for s in seeds]
    for sims in (batch.sims, singles):
        for sim, sp in zip(sims, setpoints, strict=True):
            sim.set_setpoints(**sp)
    rows: list[list] = [[] for _ in seeds]
    for _ in range(400):  # 4 s at the record rate, the members never synced
        batch._lockstep(10, keep=True, sync=False)
        for i, row in enumerate(batch._loop.record_rows()):
            rows[i].append(list(row))
    sat_cols = [j for j, c in enumerate(RECORD_COLUMNS) if c.startswith("sat_")]
    alert_cols = [j for j, c in enumerate(RECORD_COLUMNS) if c.startswith("alert_")]
    for i, single in enumerate(singles):
        want = []
        for _ in range(400):
            single.advance(10)
            want.append(single.record_row())
        assert rows[i] == want, seeds[i]
    sat = [[any(r[j] for j in sat_cols) for r in rows[i]] for i in range(3)]
    assert not any(sat[0][:200]) and all(sat[0][300:])  # within, then beyond the limits
    assert not any(sat[1]) and not any(sat[2])
    assert any(r[j] for r in rows[0] + rows[1] for j in alert_cols)  # the turns raise alerts
    batch._loop.sync()
    batch._loop = None
    batch.advance(100)  # synced: the members' allocators and monitors are their runs'
    for member, single in zip(batch.sims, singles, strict=True):
        single.advance(100)
        assert member.record_row() == single.record_row()
        for name in ("scales", "saturated"):
            assert getattr(member.allocator, name) == getattr(single.allocator, name)
        assert np.array_equal(member.allocator.thrust, single.allocator.thrust)
        assert member.monitor.active == single.monitor.active
        assert member.monitor.flags() == single.monitor.flags()


def test_the_lockstep_monitors_raise_and_clear_as_each_runs_own() -> None:
    """`_Monitors` on arrays against B `LossOfControlMonitor`s fed the same random errors,
    crossing their limits and back (raising and clearing, each alert's timer), thresholds per
    run: the same flags at every update and the same states after `scatter`."""
    from sim.uvms.alerts import AlertThresholds, LossOfControlMonitor
    from sim.uvms.lockstep import _Monitors

    rng = np.random.default_rng(3)
    th = [AlertThresholds(), AlertThresholds(depth_error_m=0.2, raise_after_s=0.1)]
    singles = [LossOfControlMonitor(th[i % 2]) for i in range(4)]
    vec = _Monitors([LossOfControlMonitor(th[i % 2]) for i in range(4)])
    limit = np.array(
        [[t.depth_error_m, t.heading_error_deg, t.pitch_deg, t.roll_deg, t.surfaced_m]
         for t in (th[i % 2] for i in range(4))]
    ).T  # fmt: skip
    period = rng.uniform(12.0, 20.0, (5, 4))  # s: beyond the limit, then under the clear
    phase = rng.uniform(0.0, 2 * np.pi, (5, 4))  # level for longer than clear_after_s
    raised = cleared = 0
    for k in range(4000):
        t = k * 0.01
        x = limit * (1.5 * np.sin(2 * np.pi * t / period + phase) + rng.normal(0, 0.05, (5, 4)))
        before = vec.flags()
        vec.update(0.01, *x[:4], np.abs(x[4]))
        for i, m in enumerate(singles):
            m.update(0.01, *(float(v) for v in x[:, i][:4]), abs(float(x[4, i])))
        flags = vec.flags()
        assert flags.T.tolist() == [m.flags() for m in singles]
        raised += int(((flags == 1) & (before == 0)).sum())
        cleared += int(((flags == 0) & (before == 1)).sum())
    assert raised > 10 and cleared > 10
    vec.scatter()
    for m, s in zip(vec.monitors, singles, strict=True):
        assert [(st.active, st._timer) for st in m._states.values()] == [
            (st.active, st._timer) for st in s._states.values()
        ]


def test_channel_actions_push_through_the_limits() -> None:
    """A full-down depth force sinks the vehicle, full-up raises it, against the hover trim;
    the loss flag rises with the depth alert; a single run given the same action matches."""
    sc = _short("pool-depth", 10.0)
    batch = BatchedUVMS(sc, 2)
    z0 = batch.observe().obs[:, OBS_NAMES.index("depth_hat_m")].copy()
    act = np.array([[1.0, 0.0], [-1.0, 0.0]])
    loss_seen = np.zeros(2, dtype=bool)
    for _ in range(300):  # 3 s
        out = batch.step(act)
        loss_seen |= out.loss
    z = out.obs[:, OBS_NAMES.index("depth_hat_m")]
    assert z[0] > z0[0] + 0.3 and z[1] < z0[1] - 0.3  # NED: z down
    assert loss_seen.all()
    assert out.effort == pytest.approx([1.0, 1.0], abs=1e-6)  # |τ_z| = τ_max, τ_n = 0
    single = UVMSSimulation(with_seed(sc, batch.seeds[0]))
    single.action = ("channels", act[0])
    single.advance(3000)
    assert np.max(np.abs(single.plant.q - batch.sims[0].plant.q)) <= 1e-9


def test_thruster_actions_and_validation() -> None:
    sc = _short("pool-depth", 5.0)
    batch = BatchedUVMS(sc, 2)
    with pytest.raises(ValueError, match="shape"):
        batch.step(np.zeros((2, 3)), kind="thrusters")
    with pytest.raises(ValueError, match="kind"):
        batch.step(np.zeros((2, 2)), kind="wrench")
    with pytest.raises(ValueError, match="seeds"):
        batch.reset([1])
    out = batch.step(np.full((2, 4), 0.5), 10, kind="thrusters")
    cmd = out.obs[:, OBS_NAMES.index("thrust_cmd_1_N") :]
    al = batch.sims[0].allocator
    assert np.allclose(cmd, 0.5 * np.broadcast_to(al.max_forward, (2, 4)))
    out = batch.step(np.full((2, 4), -2.0), 10, kind="thrusters")  # clipped to −1
    cmd = out.obs[:, OBS_NAMES.index("thrust_cmd_1_N") :]
    assert np.allclose(cmd, -np.broadcast_to(al.max_reverse, (2, 4)))


# pool-depth for 2 s (settling from its start, noise on), 3 seeds; with and without a model
# error drawn per seed (the batch then steps per member: the plants differ)
CAMPAIGN = """
name = "pool-batch"
scenarios = ["pool-depth"]
controllers = ["asmc"]
seeds = 3
{chunk}
[set]
"simulation.duration" = 2.0
"simulation.settle_time" = 0.5
{draws}
"""
PLANT_DRAW = '[draws]\n"plant.vehicle.added_mass.Z_wdot" = { scale = [0.8, 1.2] }'


@pytest.mark.parametrize("draws", ["", PLANT_DRAW], ids=["same-plant", "model-error"])
def test_batched_campaign_gives_the_unbatched_rows_and_summary(tmp_path, draws) -> None:
    from sim.campaign.plan import build_plan
    from sim.campaign.runs import run_task
    from sim.campaign.spec import load_campaign
    from sim.campaign.summary import build_summary

    def run(chunk: str):
        path = tmp_path / f"c{len(chunk)}.toml"
        path.write_text(CAMPAIGN.format(chunk=chunk, draws=draws), encoding="utf-8")
        c, p = load_campaign(path)
        plan = build_plan(c, p)
        tasks = plan.tasks()
        rows = [row for task in tasks for row in run_task(task)]
        return plan, tasks, rows

    plan1, tasks1, single = run("chunk = 1")
    plan, tasks, batched = run("chunk = 3")  # fewer seeds than UVMS_BATCH_FROM: when asked
    assert len(tasks1) == 3 and len(tasks) == 1 and len(tasks[0].runs) == 3  # batched: one task
    assert all(r["status"] == "ok" for r in batched)

    def strip(rows):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]

    # equal: every run's numbers are its single run's, bit for bit (chunks cannot change a
    # number); _assert_close holds the structure and the summary
    _assert_close(strip(batched), strip(single), exact=True)
    s1 = build_summary(single, plan1, len(plan1.runs))
    s2 = build_summary(batched, plan, len(plan.runs))
    for key in ("runs", "groups", "comparisons", "claims"):
        _assert_close(
            json.loads(json.dumps(s2[key])), json.loads(json.dumps(s1[key])), key, exact=True
        )


def _assert_close(a, b, where: str = "", exact: bool = False) -> None:
    """Equal structures, numbers to 1e-9 relative or with `exact` equal (NaN equals NaN),
    everything else exactly."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _assert_close(a[k], b[k], f"{where}.{k}", exact)
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_close(x, y, f"{where}[{i}]", exact)
    elif isinstance(a, float) and not isinstance(a, bool):
        assert isinstance(b, float | int), where
        tol = 0.0 if exact else 1e-9
        assert (math.isnan(a) and math.isnan(b)) or math.isclose(
            a, b, rel_tol=tol, abs_tol=0.0 if exact else 1e-12
        ), (where, a, b)
    else:
        assert a == b, (where, a, b)


def test_block_draws_are_the_single_draws() -> None:
    """A sensor's normals drawn in blocks per run (lockstep.NormalBlocks) are the numbers the
    single run draws one sample at a time, in its order, and `release` leaves each generator
    where those draws leave it."""
    from sim.uvms.lockstep import NormalBlocks

    def rngs():
        return [np.random.Generator(np.random.PCG64(np.random.SeedSequence(s))) for s in (3, 8)]

    single, batched = rngs(), rngs()
    blocks = NormalBlocks(batched, size=3, block=5)
    for k in range(12):  # across two block boundaries
        got = blocks()
        assert got.shape == (3, 2)
        for i, r in enumerate(single):
            assert np.array_equal(got[:, i], r.standard_normal(3)), (k, i)
    blocks.release()
    for a, b in zip(single, batched, strict=True):
        assert a.bit_generator.state == b.bit_generator.state
        assert a.standard_normal() == b.standard_normal()


# The equality of a batch member and its single run, every UVMS scenario and controller mode:
# windows (sim s) shorter than the scenarios (40-300 s) to keep the suite quick, each holding a
# disturbance acting at full strength for seconds: pool-depth's first jet (on at 20 s, full
# from 20.5 s), pool-heading's (15 s, full from 16 s), kick's whole kick (10-12 s) and 2 s of
# its recovery, grasp's arm moves (10, 20 s), tide (from 0 s) and push (25 s, full from 25.3 s),
# sea's waves (period 7.9 s) and current (from 0 s); metrics from the scenario's settle time,
# or from half the window (pool-depth 11.5 s, pool-heading 9 s, sea 5 s). Each sim second here
# is two lockstep members (1.3-2.2x a single run's cost each, commit abd2d2c) and two single
# runs.
SPANS = {"pool-depth": 23.0, "pool-heading": 18.0, "kick": 14.0, "grasp": 26.0, "sea": 10.0}


def test_the_spans_cover_every_shipped_uvms_scenario() -> None:
    from pathlib import Path

    from sim.uvms.config import UVMSScenario

    here = Path(__file__).resolve().parents[1] / "sim" / "scenarios"
    names = {p.stem for p in here.glob("*.toml")}
    uvms = {n for n in names if isinstance(load_scenario(n), UVMSScenario)}
    assert uvms == set(SPANS)


def _span(name: str):
    sc = _short(name, SPANS[name])
    settle = min(sc.simulation.settle_time, SPANS[name] / 2)
    return sc.model_copy(
        update={"simulation": sc.simulation.model_copy(update={"settle_time": settle})}
    )


# (scenario, mode) pairs: every shipped scenario once, every mode in two scenarios. What the
# lockstep runs on arrays depends on the mode (the control laws) and on the scenario (its
# disturbances, arm moves and schedule) separately, so a cover of both catches what the full
# 5 x 3 matrix would, at 6 of its 15 runs (the matrix cost ~3 min of the suite's CPU).
COVER = [("pool-depth", "ndo-asmc"), ("pool-depth", "pid"), ("pool-heading", "asmc"),
         ("kick", "pid"), ("grasp", "ndo-asmc"), ("sea", "asmc")]  # fmt: skip


def test_the_cover_has_every_scenario_and_every_mode_twice() -> None:
    from collections import Counter

    from sim.control.channel import MODES

    assert {n for n, _ in COVER} == set(SPANS)
    assert Counter(m for _, m in COVER) == dict.fromkeys(MODES, 2)


@pytest.mark.parametrize(("name", "mode"), COVER)
def test_every_scenario_and_mode_member_equals_single_run(name: str, mode: str) -> None:
    """Two seeds in lockstep (the controllers, filter, sensors and servo on arrays over the
    members, lockstep.py; the rows from `Lockstep.record_rows`, the members never synced)
    against each seed's single run: every recorded column bit for bit, so max |Δz|, |Δψ|
    ≤ 1e-6 over the span and every metric equal to 4 significant digits."""
    from sim.scenario import load_scenario as _load
    from sim.uvms.batch import simulate_batch
    from sim.uvms.metrics import uvms_metrics
    from sim.uvms.params import load_params
    from sim.uvms.simulation import simulate

    assert name in {n for n in SPANS}
    sc = _span(name)
    assert _load(name).simulation.duration >= SPANS[name]
    seeds = [1, 4]
    limits = list(load_params().arm.effort_limit)
    runs = simulate_batch(sc, seeds, mode, mode)
    for seed, got in zip(seeds, runs, strict=True):
        assert got is not None
        want = simulate(with_seed(sc, seed), mode, mode)
        assert np.array_equal(got["t_s"], want["t_s"])
        differ = [c for c in want if not np.array_equal(got[c], want[c], equal_nan=True)]
        assert not differ, (seed, differ)
        assert np.max(np.abs(got["depth_m"] - want["depth_m"])) <= 1e-6
        dpsi = np.radians(got["heading_deg"] - want["heading_deg"])
        assert np.max(np.abs((dpsi + np.pi) % (2 * np.pi) - np.pi)) <= 1e-6
        mg, mw = (uvms_metrics(d, sc.simulation.settle_time, limits) for d in (got, want))
        assert mg.keys() == mw.keys()
        for key in mw:
            a, b = np.atleast_1d(mg[key]), np.atleast_1d(mw[key])
            assert np.allclose(a, b, rtol=5e-5, atol=1e-12, equal_nan=True), (key, a, b)
    assert not np.array_equal(runs[0]["depth_m"], runs[1]["depth_m"])  # the seeds differ


def test_a_lost_member_is_frozen_and_the_others_go_on() -> None:
    """A member whose state turns non-finite in the lockstep is frozen (`failed`) at that
    step; the other members go on as their single runs."""
    sc = _short("pool-depth", 5.0)
    batch = BatchedUVMS(sc, 3, seeds=[0, 1, 2])
    batch.advance(500)
    batch.sims[1].plant.v[0] = np.nan
    batch.advance(1500)
    assert batch.failed.tolist() == [False, True, False]
    assert batch.sims[1].k <= 510
    for i in (0, 2):
        single = UVMSSimulation(with_seed(sc, i))
        single.advance(2000)
        assert batch.sims[i].k == 2000
        assert np.max(np.abs(batch.sims[i].plant.q - single.plant.q)) <= 1e-9


def test_gather_and_scatter_carry_every_state() -> None:
    """The lockstep's state written back into fresh members makes them continue as the
    originals (nothing of a run's state is left behind in the gathering), gathered between two
    control ticks with disturbances acting (sea: waves and current from the start)."""
    from sim.uvms.lockstep import Lockstep

    sc = _short("sea", 5.0)
    a = [UVMSSimulation(with_seed(sc, s)) for s in (2, 3)]
    b = [UVMSSimulation(with_seed(sc, s)) for s in (2, 3)]
    for s in a:
        s.advance(1237)
    loop = Lockstep(a)
    loop.advance(1000)
    loop.sync()
    for s in b:
        s.advance(2237)
    for x, y in zip(a, b, strict=True):
        x.advance(1000)
        y.advance(1000)
        assert np.max(np.abs(x.plant.q - y.plant.q)) <= 1e-9
        assert x.sensors.gyro.rng.bit_generator.state == y.sensors.gyro.rng.bit_generator.state
        assert x.hover.heading.core.j_hat == pytest.approx(y.hover.heading.core.j_hat, abs=1e-9)


def test_a_restored_run_keeps_its_float_controllers() -> None:
    """A snapshot's controllers come back on the float `Ops` (one instance per kind through
    deepcopy and pickle): a restored run and a reset batch go on as the original."""
    import pickle

    from sim.control.ops import FLOAT_OPS

    sc = _short("pool-depth", 2.0)
    a = UVMSSimulation(sc, "pid", "pid")
    a.advance(300)
    b = UVMSSimulation(sc, "pid", "pid")
    b.restore(pickle.loads(pickle.dumps(a.snapshot())))
    assert b.hover.ops is FLOAT_OPS and b.hover.depth.pid.ops is FLOAT_OPS
    a.advance(300)
    b.advance(300)
    assert np.array_equal(a.plant.q, b.plant.q)
    assert isinstance(b.hover.depth.pid.integral, float)
    batch = BatchedUVMS(sc, 2, "pid", "pid", seeds=[0, 1])
    batch.advance(200)
    batch.reset([0, 1])  # restores the members' t = 0 snapshots
    batch.advance(200)
    single = UVMSSimulation(with_seed(sc, 0), "pid", "pid")
    single.advance(200)
    assert np.max(np.abs(batch.sims[0].plant.q - single.plant.q)) <= 1e-9
