"""The compiled arm servo (sim/uvms/arm_kernel.py) against `ArmController.update`, bit for bit,
and the closed loop with the servo inside the compiled call against the one that runs it in
Python at each servo tick."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sim.scenario import load_scenario
from sim.uvms import arm_kernel
from sim.uvms.simulation import UVMSSimulation


def _arm_pair():
    sc = load_scenario("grasp")
    return UVMSSimulation(sc).arm, UVMSSimulation(sc).arm


def _scramble(arm, rng: np.random.Generator, tau_max: float) -> None:
    """A random state of every joint: reference, integrators, model terms; `tau_max` the
    cores' acceleration limit (inf as built; finite exercises the anti-windup branches)."""
    for r, c in zip(arm.refs, arm.cores, strict=True):
        r.ramp, r.target, r.x0, r.x1, r.x2 = (float(x) for x in rng.normal(0, 1.5, 5))
        c.integral, c.j_hat = (float(x) for x in rng.normal(0, 2.0, 2))
        c.tau_max = tau_max
    arm.bias = rng.normal(0, 3.0, 4)
    arm.inertia = rng.uniform(0.01, 0.5, 4)


@pytest.mark.parametrize("tau_max", [math.inf, 2.0])
def test_the_compiled_servo_tick_is_the_python_law_bit_for_bit(tau_max: float) -> None:
    py, nb_arm = _arm_pair()
    rng = np.random.default_rng(7)
    saturated = 0
    for _ in range(300):
        seed = int(rng.integers(1 << 31))
        _scramble(py, np.random.default_rng(seed), tau_max)
        _scramble(nb_arm, np.random.default_rng(seed), tau_max)
        q, v = rng.normal(0, 1.0, 11), rng.normal(0, 2.0, 10)  # nq = 7 + 4, nv = 6 + 4
        for _ in range(3):  # consecutive ticks: the advanced state feeds the next
            want = py.update(q[7:], v[6:]).copy()
            state = arm_kernel.pack(nb_arm, np.zeros((4, arm_kernel.N_STATE)))
            arm_kernel.servo_tick(
                state, arm_kernel.parameters(nb_arm), q, v, nb_arm.bias, nb_arm.inertia,
                nb_arm.torque, nb_arm.S,
            )  # fmt: skip
            arm_kernel.unpack(nb_arm, state)
            assert nb_arm.torque.tolist() == want.tolist()
            assert nb_arm.S.tolist() == py.S.tolist()
            for r, rn in zip(py.refs, nb_arm.refs, strict=True):
                assert (r.ramp, r.x0, r.x1, r.x2) == (rn.ramp, rn.x0, rn.x1, rn.x2)
            for c, cn in zip(py.cores, nb_arm.cores, strict=True):
                assert (c.integral, c.j_hat, c.sigma, c.tau_unsat, c.saturated) == (
                    cn.integral, cn.j_hat, cn.sigma, cn.tau_unsat, cn.saturated,
                )  # fmt: skip
                saturated += bool(c.saturated)
    # the limits bind in part of the cases (effort limits always may)
    assert (saturated > 0) == (tau_max < math.inf)


def _python_servo(sim: UVMSSimulation) -> UVMSSimulation:
    sim.KERNEL_SERVO = False
    return sim


@pytest.mark.parametrize("chunk", [1, 7, 1000])
def test_the_servo_inside_the_compiled_call_gives_the_same_run(chunk: int) -> None:
    """grasp: the arm moves at 10 s and 20 s and a push and cross-flow act; an arm target set
    mid-run between ticks; calls of one step, of a few (crossing servo ticks at odd places)
    and of a second: every recorded number equal, not close."""
    sc = load_scenario("grasp")
    fused, ref = UVMSSimulation(sc), _python_servo(UVMSSimulation(sc))
    assert fused.KERNEL_SERVO and not ref.KERNEL_SERVO
    steps = 21_500
    done = 0
    while done < steps:
        n = min(chunk, steps - done)
        for s in (fused, ref):
            s.advance(n)
            if done <= 15_003 < done + n:
                s.set_arm_target([20, -35, 50, 10])
        done += n
        if done % 500 < n:
            assert fused.record_row() == ref.record_row(), fused.t
    assert fused.plant.q.tolist() == ref.plant.q.tolist()
    assert fused.joint_torque is fused.arm.torque
    assert np.any(fused.arm.torque != 0.0)


def test_an_outside_command_runs_the_servo_once_at_its_step() -> None:
    """`sense` and `command` (an outside controller, sim/envs) run step k's servo tick in
    Python; the compiled call that follows must not run it again: the same run as the
    Python servo's, equal."""
    sc = load_scenario("grasp")
    fused, ref = UVMSSimulation(sc), _python_servo(UVMSSimulation(sc))
    for tick in range(300):
        for s in (fused, ref):
            s.sense()
            s.command(None if tick % 3 else 40.0, None)
            s.advance(s.control_every)
    assert fused.record_row() == ref.record_row()


def test_compiled_model_terms_match_pinocchios() -> None:
    """`ArmController.update_model` compiled (arm_kernel.model_terms, the fast path's) and on
    Pinocchio (the reference path's): h(q, v) − g_B(q) and M_jj at random states, to 1e-12
    N·m and kg·m²; the batched call gives each run the single call's numbers bit for bit."""
    sim = UVMSSimulation(load_scenario("pool-depth"), fast=False)
    arm = sim.arm
    arrays = arm_kernel.model_arrays(arm)
    rng = np.random.default_rng(3)
    model = arm.model
    Q, V, B = [], [], []
    for _ in range(8):
        q = pin.randomConfiguration(model, -2.0 * np.ones(model.nq), 2.0 * np.ones(model.nq))
        v = rng.normal(size=model.nv)
        arm.compiled = None
        arm.update_model(q, v)
        ref = (arm.bias.copy(), arm.inertia.copy())
        arm.compiled = arrays
        arm.update_model(q, v)
        assert np.allclose(arm.bias, ref[0], atol=1e-12, rtol=0)
        assert np.allclose(arm.inertia, ref[1], atol=1e-12, rtol=0)
        assert np.abs(ref[0]).max() > 0.01  # a state with real coupling and gravity (N·m)
        Q.append(q)
        V.append(v)
        B.append((arm.bias.copy(), arm.inertia.copy()))
    bias, inertia = np.empty((4, 8)), np.empty((4, 8))
    arm_kernel.model_terms_many(*arrays, np.array(Q), np.array(V), bias, inertia)
    for i, (b, m) in enumerate(B):
        assert np.array_equal(bias[:, i], b) and np.array_equal(inertia[:, i], m)
