"""The compiled plant (chain.py, fastplant.py) against Pinocchio and the reference plant."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sim.uvms import chain as C
from sim.uvms.fastplant import FastUVMSPlant
from sim.uvms.plant import PlantOptions, UVMSPlant

TOL = 1e-9


def _random_state(model, rng) -> tuple[np.ndarray, np.ndarray]:
    q = pin.randomConfiguration(model, -2.0 * np.ones(model.nq), 2.0 * np.ones(model.nq))
    return q, rng.normal(size=model.nv)


@pytest.fixture(scope="module")
def plant() -> FastUVMSPlant:
    return FastUVMSPlant()


def test_chain_matches_pinocchio(plant: FastUVMSPlant) -> None:
    """Placements, mass matrix, RNEA with gravity and external forces, generalised gravity of
    point masses and the configuration integration, at random states, to 1e-9."""
    model = plant.dmodel
    data = model.createData()
    ch = C.chain_from_model(model)
    hm = plant.hmodel
    mass = np.array([hm.inertias[j].mass for j in range(1, 6)])
    moment = np.array([hm.inertias[j].mass * hm.inertias[j].lever for j in range(1, 6)])
    grav_model = model.copy()
    g = np.array([0.3, -0.2, 9.81])
    grav_model.gravity = pin.Motion(g, np.zeros(3))
    gdata = grav_model.createData()
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v = _random_state(model, rng)
        a = rng.normal(size=10)
        liR, lip, oR, op = C.placements(ch, q)
        pin.forwardKinematics(model, data, q)
        for k in range(5):
            assert np.allclose(oR[k], data.oMi[k + 1].rotation, atol=TOL, rtol=0)
            assert np.allclose(op[k], data.oMi[k + 1].translation, atol=TOL, rtol=0)
        M = C.crba(ch, liR, lip)
        assert np.allclose(M, pin.crba(model, data, q), atol=TOL, rtol=0)
        fext = rng.normal(size=(5, 6)) * 10
        fx = pin.StdVec_Force()
        fx.append(pin.Force.Zero())
        for k in range(5):
            fx.append(pin.Force(fext[k]))
        tau = C.rnea(ch, liR, lip, v, a, g, fext)
        # Pinocchio's rnea adds the armature times a; the chain leaves it to the mass matrix
        ref = pin.rnea(grav_model, gdata, q, v, a, fx) - model.armature * a
        assert np.allclose(tau, ref, atol=TOL, rtol=0)
        gg = C.point_mass_gravity(liR, lip, ch.axis, mass, moment, np.array([0, 0, plant.g]))
        assert np.allclose(gg, pin.computeGeneralizedGravity(hm, hm.createData(), q), atol=TOL)
        dv = rng.normal(size=10) * 0.5
        assert np.allclose(C.integrate(q, dv), pin.integrate(model, q, dv), atol=TOL, rtol=0)
        b = rng.normal(size=10)
        assert np.allclose(M @ C.cholesky_solve(M, b), b, atol=TOL, rtol=0)


def test_orientation_is_pinocchios_bit_for_bit() -> None:
    """chain.orientation and orientations_into (the compiled plant's and the lockstep's
    rotation and rpy) give Pinocchio's toRotationMatrix and matrixToRpy numbers exactly: at
    random quaternions, small tilts at any heading (the vehicle's), pitch at and near ±90°,
    yaw at ±180°, and the identity; a single run and its batch then read the same angles."""
    rng = np.random.default_rng(11)
    quats = [rng.normal(size=4) for _ in range(3000)]
    for _ in range(3000):
        e = rng.normal(0.0, [0.05, 0.05, 2.0])
        quats.append(pin.Quaternion(pin.rpy.rpyToMatrix(*e)).coeffs())
    edges = [(0.0, 0.0, 0.0), (0.0, 0.0, np.pi), (0.0, 0.0, -np.pi), (0.3, np.pi / 2, 1.0),
             (0.3, -np.pi / 2, -1.0), (0.1, np.pi / 2 - 1e-9, 2.0), (-0.2, 1.57, -3.1)]  # fmt: skip
    quats += [pin.Quaternion(pin.rpy.rpyToMatrix(*e)).coeffs() for e in edges]
    quats.append(np.array([0.0, 0.0, 0.0, 1.0]))
    q = np.zeros((len(quats), 11))
    for b, x in enumerate(quats):
        q[b, 3:7] = x / np.linalg.norm(x)
    R_all, rpy_all = np.empty((3, 3, len(q))), np.empty((3, len(q)))
    C.orientations_into(q, R_all, rpy_all)
    for b, row in enumerate(q):
        R_pin = pin.Quaternion(row[3:7]).toRotationMatrix()
        rpy_pin = pin.rpy.matrixToRpy(R_pin)
        R, rpy = C.orientation(row[3:7].copy())
        assert np.array_equal(R, R_pin) and np.array_equal(rpy, rpy_pin), row[3:7]
        assert np.array_equal(R_all[:, :, b], R_pin) and np.array_equal(rpy_all[:, b], rpy_pin)
    fast = FastUVMSPlant()
    fast.q[3:7] = q[-3, 3:7]
    assert np.array_equal(fast.rpy, pin.rpy.matrixToRpy(fast.rotation))


def test_chain_refuses_other_trees() -> None:
    model = pin.buildSampleModelManipulator()
    with pytest.raises(ValueError, match="free flyer"):
        C.chain_from_model(model)


@pytest.mark.parametrize(
    "options",
    [
        PlantOptions(),
        PlantOptions(water=False),
        PlantOptions(gravity=False, clip_joint_torque=False),
    ],
    ids=["water", "vacuum", "no-gravity"],
)
def test_accelerations_match_reference(options: PlantOptions) -> None:
    """The compiled v̇ equals UVMSPlant.accelerations (relative 1e-9) with every input: thrust,
    joint torques past their limits, current, its acceleration (also alone), external wrench,
    and the hull at the surface; and the reported damping and added-mass wrenches agree."""
    fast = FastUVMSPlant(options=options, rho=1025.0)
    ref = UVMSPlant(options=options, rho=1025.0)
    rng = np.random.default_rng(3)
    for i in range(12):
        q, v = _random_state(ref.model, rng)
        q[2] = rng.uniform(-0.3, 0.6)  # part of the time breaking the surface
        current = rng.normal(size=3) * 0.5 if i % 3 else None
        accel = rng.normal(size=3) if i % 4 in (1, 2) else None
        args = (
            rng.normal(size=6) * 20,
            rng.normal(size=4) * 20,
            current,
            rng.normal(size=6),
            accel,
        )
        a_ref = ref.accelerations(q, v, *args)
        a_fast = fast.fast_accelerations(q, v, *args)
        scale = max(1.0, float(np.abs(a_ref).max()))
        assert np.abs(a_fast - a_ref).max() <= TOL * scale
        assert np.allclose(fast._tj, ref.last_joint_torque, atol=0, rtol=0)
        if options.use_damping:
            assert np.allclose(fast._damping, ref.hydro_last.vehicle_damping, atol=TOL * scale)
            assert np.allclose(fast._added, ref.hydro_last.vehicle_added_mass, atol=TOL * scale)


def test_step_matches_reference(plant: FastUVMSPlant) -> None:
    """One second of the compiled semi-implicit Euler step equals the reference's, with a
    current and the thrust of a hover."""
    ref = UVMSPlant()
    for p in (plant, ref):
        p.reset(position_ned=(0, 0, 2.0), rpy=(0.1, -0.2, 3.0), joint_angles=(0.3, -0.5, 0.4, 0))
    wrench = np.array([10.0, 0, -5.0, 0.5, 0, 1.0])
    for _ in range(1000):
        for p in (plant, ref):
            p.step(1e-3, wrench, np.array([0.5, -1.0, 0.2, 0.0]), np.array([0.2, 0.1, 0.0]))
    assert np.allclose(plant.q, ref.q, atol=1e-12, rtol=0)
    assert np.allclose(plant.v, ref.v, atol=1e-10, rtol=0)
    assert plant.t == pytest.approx(ref.t)


@pytest.mark.parametrize("scenario", ["pool-depth", "sea"])
def test_compiled_coupling_wrench_matches_the_reference(scenario: str) -> None:
    """`FastUVMSPlant.coupling_wrench_on_vehicle` (compiled) and `UVMSPlant`'s (Pinocchio) on
    a closed loop's states, the links' drag in its current and the arm moving: equal to 1e-9
    N, N·m, and not trivially (the arm pushes on the vehicle with newtons)."""
    from sim.scenario import load_scenario
    from sim.uvms.simulation import UVMSSimulation

    sim = UVMSSimulation(load_scenario(scenario), "ndo-asmc", "ndo-asmc")
    sim.set_arm_target("reach")
    assert isinstance(sim.plant, FastUVMSPlant)
    largest = 0.0
    for _ in range(6):
        sim.run_for(4.3)
        fast = sim.plant.coupling_wrench_on_vehicle()
        ref = UVMSPlant.coupling_wrench_on_vehicle(sim.plant)
        np.testing.assert_allclose(fast, ref, atol=TOL, rtol=0)
        largest = max(largest, float(np.abs(ref[:3]).max()))
    assert largest > 0.5
