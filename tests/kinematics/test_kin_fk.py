"""Forward kinematics: every catalog robot against its URDF joint chain (the public tables), and
the compiled chain against Pinocchio."""
import numpy as np
import pytest

from robocell.errors import StationError
from robocell.kinematics import build_robot_model
from robocell.robots import catalog
from robocell.robots.build_catalog import SELECTION
from robocell.robots.urdf_table import arm_joints, chain_fk, load_urdf_joints

from _kin_helpers import DATA, ROBOTS

URDF_OF = {name: urdf for name, _v, _t, urdf, _l in SELECTION}


@pytest.mark.skipif(DATA is None, reason="../shared/data/robot_kinematics_opw not found "
                                         "(set ROBOCELL_DATA)")
@pytest.mark.parametrize("name", ROBOTS)
def test_flange_matches_urdf_chain(name, models):
    """T_urdf_link6(q) @ T_off == T_base_flange(q) for random q, with T_off fixed at q = 0 (the
    flange frame convention: a signed axis permutation, plus c4 where the table's chain ends at
    the wrist centre)."""
    m = models[name]
    joints = arm_joints(load_urdf_joints(DATA / "urdf_joints.csv")[URDF_OF[name]])
    T_off = np.linalg.inv(chain_fk(joints, np.zeros(6))) @ m.fk_flange(np.zeros(6))
    R = T_off[:3, :3]
    assert np.allclose(np.abs(R).sum(axis=0), 1) and np.allclose(np.round(R), R, atol=1e-12)
    d = np.linalg.norm(T_off[:3, 3])
    assert d < 1e-12 or abs(d - m.opw.c4) < 1e-12
    rng = np.random.default_rng(1)
    for _ in range(30):
        q = rng.uniform(m.q_min, m.q_max)
        T_u = chain_fk(joints, q) @ T_off
        T_m = m.fk_flange(q)
        assert np.abs(T_u[:3, 3] - T_m[:3, 3]).max() < 1e-9
        assert np.abs(T_u[:3, :3] - T_m[:3, :3]).max() < 1e-9


def test_wrong_parameter_is_detected():
    """The URDF check fails for a perturbed OPW parameter (it can fail)."""
    from dataclasses import replace
    from robocell.robots.build_catalog import check_against_urdf
    if DATA is None:
        pytest.skip("../shared/data/robot_kinematics_opw not found")
    joints = load_urdf_joints(DATA / "urdf_joints.csv")["irb2400"]
    p = catalog.get_spec("abb_irb2400").opw
    assert max(check_against_urdf(p, joints)[:2]) < 1e-12
    assert check_against_urdf(replace(p, a2=0.135), joints)[0] > 1e-3
    assert check_against_urdf(replace(p, signs=(1, 1, -1, 1, 1, 1)), joints)[0] > 1e-3


def test_abb_irb2400_zero_pose_is_the_datasheet_one(models):
    """At the manufacturer's zero the IRB 2400 flange is at x = 0.1 + 0.755 + 0.085, z = 0.615 +
    0.705 + 0.135 and points along +x (ABB tool0 convention)."""
    T = models["abb_irb2400"].fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.94, 0.0, 1.455], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1, 0, 0], atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_chain_equals_pinocchio(name, placed_models):
    m = placed_models[name]
    d = m.create_data()
    rng = np.random.default_rng(2)
    Q = rng.uniform(m.q_min, m.q_max, size=(10, 6))
    P = m.link_poses_batch(Q)
    F = m.fk_batch(Q)
    for q, poses, T in zip(Q, P, F):
        np.testing.assert_allclose(m.fk(q, d), m.pin_fk(q, d, "tcp"), atol=1e-12)
        np.testing.assert_allclose(T, m.fk(q, d), atol=1e-14)
        np.testing.assert_allclose(poses, m.link_poses(q, d), atol=1e-14)
        np.testing.assert_allclose(poses[0], m.T_world_base, atol=1e-14)
        for i in range(1, 7):
            np.testing.assert_allclose(poses[i], m.pin_fk(q, d, f"link_{i}"), atol=1e-12)
        np.testing.assert_allclose(poses[7], m.pin_fk(q, d, "flange"), atol=1e-12)
        np.testing.assert_allclose(poses[7] @ m.T_flange_tcp, T, atol=1e-12)


@pytest.mark.parametrize("name", ["abb_irb2400", "kuka_kr16_2", "fanuc_m20ia", "staubli_tx2_90"])
def test_jacobian_matches_finite_differences(name, placed_models):
    m = placed_models[name]
    d = m.create_data()
    q = np.random.default_rng(3).uniform(m.q_min, m.q_max)
    J = m.jacobian(q, d)
    T0 = m.fk(q, d)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        T1 = m.fk(q + dq, d)
        v = (T1[:3, 3] - T0[:3, 3]) / h
        W = (T1[:3, :3] - T0[:3, :3]) / h @ T0[:3, :3].T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(J[:3, j], v, atol=1e-5)
        np.testing.assert_allclose(J[3:, j], w, atol=1e-5)


def test_bad_setups_are_clear_errors():
    setup = catalog.default_setup("abb_irb2400", name="R1")
    from dataclasses import replace
    with pytest.raises(StationError, match="R1.*mechanical limits"):
        build_robot_model(replace(setup, q_max=setup.q_max + 0.5))
    with pytest.raises(StationError, match="unknown robot model.*abb_irb2400"):
        build_robot_model(replace(setup, model="abb_irb9999"))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(StationError, match="R1.base.*rigid"):
        build_robot_model(replace(setup, T_world_base=bad))
    with pytest.raises(StationError, match="q_home"):
        build_robot_model(replace(setup, q_home=np.zeros(5)))


def test_model_is_immutable(models):
    m = models["abb_irb2400"]
    with pytest.raises(AttributeError):
        m.q_min = np.zeros(6)
    with pytest.raises(ValueError):
        m.q_min[0] = 1.0
    with pytest.raises(ValueError):
        m.capsules[0].p0[0] = 1.0


@pytest.mark.parametrize("name", ROBOTS)
def test_home_points_the_flange_down(name, models):
    """The catalog home: flange z axis straight down, flange above the base, in front of it."""
    m = models[name]
    T = m.fk(m.q_home)
    assert T[2, 2] < -0.999
    assert T[2, 3] > 0.2 and T[0, 3] > 0.2
