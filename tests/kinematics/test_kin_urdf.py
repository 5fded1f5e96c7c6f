"""URDF robots: a URDF written from the published IRB 2400 joint chain (urdf_joints.csv) with
primitive and mesh collision geometry loads through Pinocchio and matches the catalog robot."""
import numpy as np
import pytest

from robocell.errors import StationError
from robocell.kinematics import build_robot_model
from robocell.robots import catalog
from robocell.robots.urdf_table import arm_joints, load_urdf_joints
from robocell.station.model import RobotSetup, Tool

from _kin_helpers import DATA

pytestmark = pytest.mark.skipif(DATA is None, reason="../shared/data/robot_kinematics_opw not "
                                                     "found (set ROBOCELL_DATA)")


def _v(vec) -> str:
    return " ".join(repr(float(v)) for v in vec)


def write_urdf(tmp_path, with_meshes=True, dx4=0.0, dy5=0.0, robot="irb2400"):
    """A URDF joint chain from the table; dx4 lengthens the forearm (joint_4 origin x), dy5
    shifts joint 5 sideways (the wrist is then no longer spherical)."""
    import trimesh
    from dataclasses import replace
    joints = arm_joints(load_urdf_joints(DATA / "urdf_joints.csv")[robot])
    joints[3] = replace(joints[3], xyz=joints[3].xyz + [dx4, 0, 0])
    joints[4] = replace(joints[4], xyz=joints[4].xyz + [0, dy5, 0])
    mesh = tmp_path / "meshes" / "upper_arm.stl"
    mesh.parent.mkdir()
    trimesh.creation.box(extents=(0.12, 0.14, 0.8)).apply_translation((0, 0, 0.35)).export(mesh)
    coll = {
        "base_link": '<cylinder radius="0.2" length="0.4"/>',
        "link_1": '<box size="0.3 0.3 0.3"/>',
        "link_2": '<mesh filename="meshes/upper_arm.stl"/>' if with_meshes else None,
        "link_3": '<sphere radius="0.12"/>',
    }
    links = ["base_link"] + [f"link_{i}" for i in range(1, 7)] + ["tool0"]
    out = ['<?xml version="1.0"?>', '<robot name="irb2400_test">']
    for ln in links:
        g = coll.get(ln)
        c = (f'<collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry>{g}</geometry></collision>'
             if g else "")
        out.append(f'<link name="{ln}">{c}</link>')
    for i, j in enumerate(joints):
        out.append(
            f'<joint name="{j.name}" type="revolute"><parent link="{links[i]}"/>'
            f'<child link="{links[i + 1]}"/><origin xyz="{_v(j.xyz)}" rpy="{_v(j.rpy)}"/>'
            f'<axis xyz="{_v(j.axis)}"/>'
            f'<limit lower="{j.lower}" upper="{j.upper}" velocity="{j.velocity}" effort="0"/>'
            f'</joint>')
    out.append('<joint name="joint_6-tool0" type="fixed"><parent link="link_6"/>'
               '<child link="tool0"/><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/></joint>')
    out.append("</robot>")
    path = tmp_path / "irb2400.urdf"
    path.write_text("\n".join(out))
    return path


def setup_for(path, spec, T_world_base=np.eye(4)):
    from robocell.kinematics.urdf import urdf_defaults
    d = urdf_defaults(path)
    np.testing.assert_allclose(d["q_min"], spec.q_min, atol=2e-5)
    return RobotSetup(name="U", model=str(path), T_world_base=T_world_base,
                      tool=Tool("none", np.eye(4)), urdf_path=str(path), **d)


def test_urdf_robot_matches_catalog(tmp_path):
    path = write_urdf(tmp_path)
    spec = catalog.get_spec("abb_irb2400")
    m = build_robot_model(setup_for(path, spec))
    ref = build_robot_model(catalog.default_setup("abb_irb2400"))
    assert m.urdf.flange_frame == "tool0"
    # recognised as the catalog IRB 2400: analytic IK, same solutions
    assert m.urdf.catalog_match == "abb_irb2400" and m.opw is not None
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(m.q_min, m.q_max)
        np.testing.assert_allclose(m.fk(q), ref.fk(q), atol=1e-12)
        np.testing.assert_allclose(m.pin_fk(q), ref.fk(q), atol=1e-12)
        np.testing.assert_allclose(m.ik(m.fk(q)), ref.ik(ref.fk(q)), atol=1e-9)
    # collision geometry: base cylinder, link-1 box, link-2 mesh, link-3 sphere, chain capsules
    links = sorted(m.capsule_links.tolist())
    assert links.count(0) == 1 and links.count(2) == 1 and set(range(7)) <= set(links)
    assert len(m.urdf.meshes) == 1 and m.urdf.meshes[0][0] == 2
    V = m.urdf.meshes[0][1]
    c = [c for c in m.capsules if c.link == 2][0]
    from robocell.kinematics.model import _segment_distance
    assert max(_segment_distance(c.p0, c.p1, v, v) for v in V) <= c.radius + 1e-12
    # the motion bound still holds (radii from the URDF geometry)
    qa, qb = rng.uniform(m.q_min, m.q_max, (2, 6))
    s = np.linspace(0, 1, 201)[:, None]
    P = m.link_poses_batch(qa + s * (qb - qa))
    Vw = np.einsum("nij,pj->npi", P[:, 2, :3, :3], V) + P[:, 2, None, :3, 3]
    assert np.linalg.norm(np.diff(Vw, axis=0), axis=2).sum(axis=0).max() <= \
        m.motion_bound(qa, qb)[2]


def test_urdf_opw_structure_gets_analytic_ik(tmp_path):
    """A URDF that is no catalog robot (IRB 2400 chain, forearm 1 cm longer) still has an
    ortho-parallel base and spherical wrist: its OPW parameters are read off the axes (c3 + 0.01)
    and its IK is the analytic one, equal to an OPW model built from those parameters."""
    from dataclasses import replace
    from robocell.kinematics.model import RobotModel
    path = write_urdf(tmp_path, with_meshes=False, dx4=0.01)
    spec = catalog.get_spec("abb_irb2400")
    m = build_robot_model(setup_for(path, spec))
    assert m.urdf.catalog_match is None and m.urdf.opw_fitted
    assert abs(m.opw.c3 - 0.765) < 1e-12 and abs(m.opw.a2 + 0.135) < 1e-12
    ref = RobotModel(name="ref", model_name="irb2400_long", opw=replace(spec.opw, c3=0.765),
                     q_min=spec.q_min, q_max=spec.q_max, qd_max=spec.qd_max,
                     qdd_max=spec.qdd_max, q_home=spec.q_home, T_world_base=np.eye(4),
                     T_flange_tcp=np.eye(4))
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(m.q_min, m.q_max)
        T = m.fk(q)
        np.testing.assert_allclose(T, ref.fk(q), atol=1e-12)
        np.testing.assert_allclose(m.ik(T), ref.ik(T), atol=1e-9)


@pytest.mark.parametrize("robot,name", [("kr6r900_2", "kuka_kr6_r900_2"),
                                        ("m20ia", "fanuc_m20ia"), ("tx2_90", "staubli_tx2_90")])
def test_fit_opw_recovers_catalog_parameters(tmp_path, robot, name):
    """fit_opw on the bare URDF chains of other vendors (signs, offsets, lateral offset b)
    reproduces the catalog geometry; the flange kinematics then agree."""
    from robocell.kinematics.opw import opw_fk
    from robocell.kinematics.urdf import fit_opw, load_urdf_chain
    path = write_urdf(tmp_path, with_meshes=False, robot=robot)
    model, M, axes, T6f, _ = load_urdf_chain(path)
    p, R_off = fit_opw(M, axes, T6f, model.lowerPositionLimit, model.upperPositionLimit)
    c = catalog.get_spec(name).opw
    for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4"):
        assert abs(getattr(p, k) - getattr(c, k)) < 1e-12, k
    # same flange up to a constant turn about the flange axis (the choice of the J6 zero)
    C = np.linalg.inv(opw_fk(p, np.zeros(6))) @ opw_fk(c, np.zeros(6))
    assert abs(C[2, 2] - 1) < 1e-12 and np.abs(C[:3, 3]).max() < 1e-12
    for q in np.random.default_rng(0).uniform(-1, 1, (5, 6)):
        np.testing.assert_allclose(opw_fk(p, q) @ C, opw_fk(c, q), atol=1e-12)


def test_urdf_numeric_ik(tmp_path):
    """No spherical wrist (joint 5 shifted 1 cm sideways): numerical IK. Every solution verifies;
    on the OPW chain, the numerical solver finds the analytic solutions."""
    from robocell.kinematics.numeric_ik import numeric_ik
    spec = catalog.get_spec("abb_irb2400")
    m = build_robot_model(setup_for(write_urdf(tmp_path, with_meshes=False, dy5=0.01), spec))
    assert m.opw is None and not m.urdf.opw_fitted
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(m.q_min, m.q_max)
        T = m.fk(q)
        S = m.ik(T)
        assert len(S) >= 1 and np.abs(S - q).max(axis=1).min() < 1e-6
        for s in S:
            assert m.within_limits(s) and np.abs(m.fk(s) - T).max() <= 1e-9
    ref = build_robot_model(catalog.default_setup("abb_irb2400"))
    found = total = 0
    for _ in range(5):
        T = ref.fk(rng.uniform(ref.q_min, ref.q_max))
        R = ref.ik(T)                                  # analytic: the complete set
        B = numeric_ik(ref, T)                         # numerical branches, (-pi, pi]
        for b in B:
            assert np.abs(ref.fk(b) - T).max() <= 1e-9
        wrapped = np.pi - (np.pi - R) % (2 * np.pi)
        found += sum(np.abs(B - r).max(axis=1).min() < 1e-6 for r in wrapped) if len(B) else 0
        total += len(R)
    assert found >= 0.9 * total        # 100 % in practice (20/20 poses checked by hand)


def test_bad_urdf_is_a_clear_error(tmp_path):
    missing = tmp_path / "nope.urdf"
    setup = RobotSetup(name="U", model=str(missing), T_world_base=np.eye(4),
                       tool=Tool("none", np.eye(4)), q_min=-np.ones(6), q_max=np.ones(6),
                       qd_max=np.ones(6), qdd_max=np.ones(6), q_home=np.zeros(6),
                       urdf_path=str(missing))
    with pytest.raises(StationError, match="nope.urdf.*not found"):
        build_robot_model(setup)
    bad = tmp_path / "two.urdf"
    bad.write_text('<robot name="r"><link name="a"/><link name="b"/><joint name="j" '
                   'type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
                   '<limit lower="-1" upper="1" velocity="1" effort="0"/></joint></robot>')
    from dataclasses import replace
    with pytest.raises(StationError, match="two.urdf.*6 revolute"):
        build_robot_model(replace(setup, model=str(bad), urdf_path=str(bad)))
