"""Physics checks of the coupled UVMS plant (sim/uvms/plant.py). Deterministic."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sim.uvms import hydro
from sim.uvms.params import load_params
from sim.uvms.plant import PlantOptions, UVMSPlant
from sim.uvms.robot import URDF_PATH, build_urdf

DT = 1e-3


@pytest.fixture(scope="module")
def params():
    return load_params()


def _moving_start(plant: UVMSPlant) -> None:
    plant.reset(
        position_ned=(0.0, 0.0, 30.0),  # deep: 10 s undamped never reach the surface
        rpy=(0.05, -0.1, 0.3),
        joint_angles=(0.2, -0.4, 0.6, 0.1),
        nu=(0.3, 0.1, -0.1, 0.05, 0.1, -0.1),
        joint_rates=(0.3, -0.2, 0.4, 0.5),
    )


def test_shipped_urdf_matches_generator(params):
    assert URDF_PATH.read_text(encoding="utf-8") == build_urdf(params)


def test_model_layout(params):
    plant = UVMSPlant(params)
    assert (plant.nq, plant.nv) == (11, 10)
    assert list(plant.model.names)[2:] == params.arm.joints
    total = pin.computeTotalMass(plant.model)
    assert total == pytest.approx(params.vehicle.body_mass + sum(params.arm.link_masses))
    assert tuple(plant.model.gravity.linear) == (0.0, 0.0, params.environment.g)


def test_state_accessors_roundtrip(params):
    plant = UVMSPlant(params)
    plant.reset((1.0, 2.0, 3.0), (0.1, -0.2, 0.3), (0.1, 0.2, 0.3, 0.4), nu=np.arange(6.0))
    np.testing.assert_allclose(plant.position_ned, [1, 2, 3])
    np.testing.assert_allclose(plant.rpy, [0.1, -0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(plant.joint_angles, [0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(plant.nu, np.arange(6.0))
    assert plant.depth == 3.0


def test_mass_matrix_symmetric_positive_definite(params):
    plant = UVMSPlant(params)
    rng = np.random.default_rng(1)
    for _ in range(25):
        q = pin.randomConfiguration(plant.model, -10 * np.ones(11), 10 * np.ones(11))
        q[7:] = rng.uniform(-np.pi, np.pi, 4)
        M = plant.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0.0
    # the vehicle's added mass M_A is exactly the difference in the base block (hull submerged)
    q[2] = 5.0
    M0 = UVMSPlant(params, PlantOptions(added_mass=False)).mass_matrix(q)
    M1 = UVMSPlant(params, PlantOptions(arm_hydrodynamics=False)).mass_matrix(q)
    np.testing.assert_allclose(M1 - M0, np.pad(params.vehicle.added_mass.matrix(), (0, 4)))


def test_added_mass_coriolis_does_no_work(params):
    rng = np.random.default_rng(2)
    m = -params.vehicle.added_mass.as_array()
    for _ in range(10):
        nu = rng.normal(size=6)
        assert abs(nu @ hydro.added_mass_coriolis(m, nu)) < 1e-12
        d = hydro.damping_wrench(
            params.vehicle.linear_damping.as_array(),
            params.vehicle.quadratic_damping.as_array(),
            nu,
        )
        assert nu @ d < 0.0


def test_added_mass_coriolis_is_fossens_matrix_form(params):
    """The spatial cross product (chain.force_cross) against Fossen's C_A(ν) (2011, eq 6.43)
    built as a matrix: C_A = [[0, −S(A₁₁ν₁)], [−S(A₁₁ν₁), −S(A₂₂ν₂)]] for a diagonal M_A."""

    def skew(a):
        return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])

    rng = np.random.default_rng(3)
    m = -params.vehicle.added_mass.as_array()
    for _ in range(10):
        nu = rng.normal(size=6)
        h1, h2 = m[:3] * nu[:3], m[3:] * nu[3:]
        c_a = np.block([[np.zeros((3, 3)), -skew(h1)], [-skew(h1), -skew(h2)]])
        np.testing.assert_allclose(hydro.added_mass_coriolis(m, nu), c_a @ nu, atol=1e-12)


def test_plant_vehicle_terms_match_hydro_functions(params):
    plant = UVMSPlant(params)
    nu = np.array([0.3, -0.2, 0.1, 0.05, -0.1, 0.2])
    plant.reset((0.0, 0.0, 5.0), (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 0.0), nu=nu)
    plant.step(DT)
    m = -params.vehicle.added_mass.as_array()
    np.testing.assert_allclose(
        plant.hydro_last.vehicle_added_mass, -hydro.added_mass_coriolis(m, nu), atol=1e-12
    )
    d = hydro.damping_wrench(
        params.vehicle.linear_damping.as_array(), params.vehicle.quadratic_damping.as_array(), nu
    )
    lift = params.vehicle.lift
    d = d + hydro.lift_wrench(lift.M_uw, lift.N_uv, nu)
    np.testing.assert_allclose(plant.hydro_last.vehicle_damping, d, atol=1e-12)


def test_energy_conserved_without_damping(params):
    """Thrust off, no current, no damping; gravity, buoyancy and added mass on; arm free."""
    plant = UVMSPlant(params, PlantOptions(damping=False))
    _moving_start(plant)
    e0 = plant.energy()
    errs, kin = [], []
    for i in range(10_000):
        plant.step(DT)
        if i % 50 == 49:
            errs.append(plant.energy() - e0)
            kin.append(plant.kinetic_energy())
    scale = max(kin)
    rel = np.max(np.abs(errs)) / scale
    print(f"energy drift {np.max(np.abs(errs)):.3e} J over 10 s, {100 * rel:.4f} % of max KE")
    assert rel < 1e-3


def test_energy_decreases_with_damping(params):
    """All physics on, thrust off: energy falls monotonically (sampled every 10 ms) and never
    exceeds its initial value."""
    plant = UVMSPlant(params)
    _moving_start(plant)
    e = [plant.energy()]
    for i in range(10_000):
        plant.step(DT)
        if i % 10 == 9:
            e.append(plant.energy())
    e = np.array(e)
    increase = np.max(np.diff(e))
    print(f"largest 10 ms energy increase {increase:.3e} J; E0 {e[0]:.3f} J, E(10s) {e[-1]:.3f}")
    assert increase < 1e-6
    assert e.max() <= e[0] + 1e-9
    assert e[-1] < e[0] - 1.0


def test_terminal_rise_speed(params):
    """Positively buoyant UVMS, thrusters off, arm held by a stiff joint PD, arm drag off: it
    rises at w from (B − W) = |Z_w| w + |Z_ww| w²."""
    plant = UVMSPlant(params, PlantOptions(arm_hydrodynamics=False))
    plant.reset((0.0, 0.0, 30.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    hold = np.zeros(4)
    for _ in range(25_000):
        tau = -40.0 * (plant.joint_angles - hold) - 2.0 * plant.joint_rates
        plant.step(DT, joint_torque=tau)
    v = params.vehicle
    W = params.vehicle.mass * params.environment.g
    dB = v.buoyancy - W
    Zw, Zww = -v.linear_damping.Z_w, -v.quadratic_damping.Z_ww
    w_analytic = (-Zw + np.sqrt(Zw * Zw + 4 * Zww * dB)) / (2 * Zww)
    rise = -(plant.rotation @ plant.nu[:3])[2]  # NED vertical speed, upward positive
    heave = -plant.nu[2]
    err = abs(rise - w_analytic) / w_analytic
    print(
        f"analytic w {w_analytic:.4f} m/s, simulated rise {rise:.4f} m/s ({100 * err:.2f} %),"
        f" body heave {heave:.4f} m/s, pitch {np.degrees(plant.rpy[1]):.2f} deg"
    )
    assert err < 0.02
    assert abs(heave - w_analytic) / w_analytic < 0.02


def test_momentum_conserved_when_arm_moves_in_vacuum(params):
    """Gravity, buoyancy and water off: joint torques are internal forces, so the total
    momentum of vehicle + arm stays at zero while the vehicle recoils.

    Continuous time: dh/dt from the plant's accelerations is zero to round-off. Discrete time:
    semi-implicit Euler conserves it to O(dt) (1.6e-4 kg m/s at 1 ms, halving with dt).
    """
    plant = UVMSPlant(params, PlantOptions(gravity=False, water=False))
    plant.reset((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -0.5, 0.8, 0.0))
    rng = np.random.default_rng(3)
    d = plant.model.createData()
    for _ in range(5):
        v = rng.normal(size=10)
        a = plant.accelerations(plant.q, v, joint_torque=rng.normal(size=4))
        dh = pin.computeCentroidalMomentumTimeVariation(plant.model, d, plant.q, v, a)
        assert np.abs(dh.vector).max() < 1e-10
    results = {}
    for dt in (DT, DT / 2):
        plant.reset((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -0.5, 0.8, 0.0))
        h0 = plant.momentum_world()
        worst = np.zeros(6)
        recoil = 0.0
        m_vehicle = plant.model.inertias[1].mass
        for i in range(round(3.0 / dt)):
            t = i * dt
            qd = np.array(
                [
                    0.5 * np.sin(t),
                    -0.5 + 0.4 * np.sin(1.3 * t),
                    0.8 + 0.5 * np.sin(0.9 * t),
                    np.sin(t),
                ]
            )
            tau = 5.0 * (qd - plant.joint_angles) - 0.5 * plant.joint_rates
            plant.step(dt, joint_torque=tau)
            worst = np.maximum(worst, np.abs(plant.momentum_world() - h0))
            recoil = max(recoil, m_vehicle * np.linalg.norm(plant.nu[:3]))
        results[dt] = (worst.max(), recoil)
        print(
            f"dt {dt:.1e}: max |Δh| lin {worst[:3].max():.2e} kg m/s,"
            f" ang {worst[3:].max():.2e} kg m²/s; vehicle recoil momentum up to"
            f" {recoil:.3f} kg m/s; final vehicle ν {np.round(plant.nu, 4)}"
        )
        assert np.linalg.norm(plant.nu) > 1e-2  # the vehicle recoils
    err1, recoil = results[DT]
    err2, _ = results[DT / 2]
    assert err1 < 2e-3 * recoil  # 0.12 % measured
    assert err2 < 0.6 * err1  # first order in dt: the drift is the integrator's


def test_coupling_wrench_matches_vehicle_newton_euler(params):
    """In vacuum without gravity the vehicle body moves only by the arm's reaction:
    coupling = I_v a + v ×* (I_v v) of the root body."""
    plant = UVMSPlant(params, PlantOptions(gravity=False, water=False))
    plant.reset((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.3, -0.5, 0.8, 0.2), joint_rates=[0.2] * 4)
    for _ in range(100):
        plant.step(DT, joint_torque=[1.0, 2.0, -1.0, 0.05])
    # the last acceleration belongs to the state before the last step: recompute at now
    plant.vdot = plant.accelerations(plant.q, plant.v, joint_torque=[1.0, 2.0, -1.0, 0.05])
    inertia = plant.model.inertias[1]
    vb = pin.Motion(plant.v[:6])
    ab = pin.Motion(plant.vdot[:6])
    expected = (inertia * ab + vb.cross(inertia * vb)).vector
    np.testing.assert_allclose(plant.coupling_wrench_on_vehicle(), expected, atol=1e-9)


def test_uniform_current_is_galilean(params):
    """Without gravity and buoyancy, a UVMS moving with a uniform current at any attitude feels
    no fluid force; at rest it is carried up to the current's speed."""
    plant = UVMSPlant(params, PlantOptions(gravity=False, buoyancy=False))
    current = np.array([0.3, -0.2, 0.1])
    plant.reset((0.0, 0.0, 5.0), (0.2, -0.3, 1.0), (0.3, -0.5, 0.8, 0.2))
    nu = np.concatenate([plant.rotation.T @ current, np.zeros(3)])
    a = plant.accelerations(plant.q, np.concatenate([nu, np.zeros(4)]), current_ned=current)
    assert np.abs(a).max() < 1e-12
    plant.reset((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, -0.5, 0.8, 0.0))
    for _ in range(60_000):
        tau = -5.0 * (plant.joint_angles - [0.0, -0.5, 0.8, 0.0]) - 0.5 * plant.joint_rates
        plant.step(DT, joint_torque=tau, current_ned=current)
    v_ned = plant.rotation @ plant.nu[:3]
    print(f"velocity after 60 s in a {current} m/s current: {v_ned}")
    np.testing.assert_allclose(v_ned, current, atol=2e-3)


def _hover_run(params, dt: float, T: float = 60.0) -> np.ndarray:
    plant = UVMSPlant(params)
    plant.reset((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, -0.3, 0.6, 0.0))
    n = round(T / dt)
    traj = np.empty((n // round(0.1 / dt), 3))
    k = 0
    stride = round(0.1 / dt)
    W = params.vehicle.mass * params.environment.g
    dB = params.vehicle.buoyancy - W
    wrench = np.zeros(6)
    for i in range(n):
        t = i * dt
        wrench[0] = 4.0 * np.sin(0.2 * t)
        wrench[2] = dB + 3.0 * np.sin(0.3 * t)
        wrench[5] = 0.5 * np.sin(0.1 * t)
        qd = np.array([0.3 * np.sin(0.2 * t), -0.3 + 0.2 * np.sin(0.15 * t), 0.6, 0.5 * t / T])
        tau = 20.0 * (qd - plant.joint_angles) - 2.0 * plant.joint_rates
        plant.step(dt, wrench, tau)
        if i % stride == stride - 1:
            traj[k] = plant.position_ned
            k += 1
    return traj


def test_step_halving_changes_trajectory_less_than_1mm(params):
    a = _hover_run(params, 1e-3)
    b = _hover_run(params, 5e-4)
    diff = np.linalg.norm(a - b, axis=1).max()
    travel = np.linalg.norm(a[-1] - a[0])
    print(
        f"max position difference 1 ms vs 0.5 ms over 60 s: {1e3 * diff:.4f} mm "
        f"(travel {travel:.2f} m)"
    )
    assert diff < 1e-3


def test_vertical_force_through_the_centre_does_not_pitch_the_vehicle(params):
    """Issue 23.14 / 24.5: a vertical 120 N push through the CB, for 4 s at 3 m (the vehicle sinks
    at its terminal 1.7 m/s). The CG lies on the body z-axis under the CB, so the push has no
    moment about it; in pure heave (u = 0) the Munk moment (Z_ẇ − X_u̇) u w and the lift
    M_uw u w vanish and the free surface is 3 m away: the bare vehicle must not pitch (< 0.1°).
    What pitches the UVMS under a heave kick is the arm at the bow: its links' cross-flow drag
    (on here in the second run) against the metacentric z_G W = 9.2 N·m. Thrusters off."""
    q0 = np.radians([0.0, 0.0, 135.0, 0.0])  # stowed
    runs = {}
    for arm_fluid in (False, True):
        plant = UVMSPlant(params, options=PlantOptions(arm_hydrodynamics=arm_fluid))
        plant.reset(position_ned=(0.0, 0.0, 3.0), joint_angles=q0)
        pitch, w = [], []
        for _ in range(4000):
            f = plant.rotation.T @ np.array([0.0, 0.0, 120.0])  # NED down, at the CB
            hold = -50.0 * (plant.q[7:] - q0) - 5.0 * plant.v[6:]  # joints held at stow
            plant.step(1e-3, np.zeros(6), hold, None, np.concatenate([f, np.zeros(3)]), None)
            pitch.append(plant.rpy[1])
            w.append(plant.v[2])
        runs[arm_fluid] = (np.degrees(np.abs(pitch)).max(), max(w))
    bare, with_arm = runs[False], runs[True]
    assert bare[1] > 1.5  # the push reached the terminal heave speed
    assert bare[0] < 0.1
    assert with_arm[0] > 10.0  # the arm's drag is what pitches the UVMS
