"""Loading and validation of sim/data/uvms.toml (sim/uvms/params.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.uvms.params import DEFAULT_PARAMS_PATH, ParamsError, load_params


def _write(tmp_path, old: str, new: str):
    text = DEFAULT_PARAMS_PATH.read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "bad_uvms.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    return p


def test_default_file_loads():
    p = load_params()
    assert p.vehicle.mass == 18.7
    assert p.vehicle.body_mass == pytest.approx(18.7 - 1.41)
    assert p.vehicle.body_buoyancy == pytest.approx(190.0 - 10.4)
    assert p.vehicle.added_mass.Z_wdot == -14.57
    assert p.vehicle.quadratic_damping.N_rr == -1.55
    assert p.arm.joints == ["base_yaw", "shoulder_pitch", "elbow_pitch", "wrist_roll"]
    assert "gains" in p.reduced
    np.testing.assert_allclose(
        np.diag(p.vehicle.added_mass.matrix()), [5.5, 12.7, 14.57, 0.3, 0.5, 0.5]
    )


def test_thruster_geometry_matches_toml_comment():
    t = load_params().thrusters
    a, b = math.radians(15.0), math.radians(15.0)
    np.testing.assert_allclose(
        t.positions,
        [[-0.25, -0.15, 0.0], [-0.25, 0.15, 0.0], [-0.05, -0.15, -0.05], [-0.05, 0.15, -0.05]],
    )
    np.testing.assert_allclose(
        t.directions,
        [
            [math.cos(a), -math.sin(a), 0],
            [math.cos(a), math.sin(a), 0],
            [0, -math.sin(b), -math.cos(b)],
            [0, math.sin(b), -math.cos(b)],
        ],
    )
    B = t.allocation_matrix
    assert B.shape == (6, 4)
    np.testing.assert_allclose(B[3:], np.cross(t.positions, t.directions).T)
    # docs/errata.md 1: rank 4 (X, Z, K, N controllable)
    assert np.linalg.matrix_rank(B) == 4


def test_bad_value_names_file_and_key(tmp_path):
    path = _write(tmp_path, "Z_wdot = -14.57", 'Z_wdot = "heavy"')
    with pytest.raises(ParamsError) as err:
        load_params(path)
    msg = str(err.value)
    assert str(path) in msg
    assert "vehicle.added_mass.Z_wdot" in msg


def test_unknown_key_is_rejected(tmp_path):
    path = _write(tmp_path, "X_u = -4.03", "X_u = -4.03\nX_uu_typo = -1.0")
    with pytest.raises(ParamsError) as err:
        load_params(path)
    assert "vehicle.linear_damping.X_uu_typo" in str(err.value)
    assert str(path) in str(err.value)


def test_missing_key_and_sign_checks(tmp_path):
    path = _write(tmp_path, "buoyancy = 190.0 ", "")
    with pytest.raises(ParamsError, match=r"vehicle\.buoyancy"):
        load_params(path)
    path = _write(tmp_path, "N_r = -0.5", "N_r = 0.5")
    with pytest.raises(ParamsError, match=r"vehicle\.linear_damping\.N_r"):
        load_params(path)
    path = _write(
        tmp_path, 'joint_axes = ["z", "y", "y", "x"]', 'joint_axes = ["z", "y", "q", "x"]'
    )
    with pytest.raises(ParamsError, match=r"arm\.joint_axes"):
        load_params(path)


def test_toml_syntax_error_names_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[vehicle\nmass = 1\n", encoding="utf-8")
    with pytest.raises(ParamsError, match=r"broken\.toml"):
        load_params(p)
    with pytest.raises(ParamsError, match="cannot read"):
        load_params(tmp_path / "nope.toml")
