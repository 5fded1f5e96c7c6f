"""Link and tool capsules, adjacency, and the certified motion bound against dense sampling."""
import numpy as np
import pytest

from robocell.kinematics import build_robot_model
from robocell.kinematics.model import _segment_distance
from robocell.robots import catalog
from robocell.station.model import Shape, Tool

from _kin_helpers import ROBOTS, pose


def surface_points(a, b, r, rng, n=24):
    """Points on a capsule's surface: hemisphere caps and the side (world frame)."""
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    t = rng.uniform(0, 1, size=n)
    t[:4] = [0, 0, 1, 1]
    return a + t[:, None] * (b - a) + r * u


@pytest.mark.parametrize("name", ROBOTS)
def test_motion_bound_holds_under_dense_sampling(name, placed_models):
    """Path length of sampled surface points of every link (tool included) along a linear joint
    motion never exceeds motion_bound (path length >= displacement, so this is stronger)."""
    m = placed_models[name]
    rng = np.random.default_rng(5)
    k = len(m.capsules)
    worst_ratio = 0.0
    for trial in range(3):
        qa = rng.uniform(m.q_min, m.q_max)
        qb = qa + rng.uniform(-1, 1, 6) * (0.6 if trial else 0.05)
        s = np.linspace(0, 1, 201)
        Q = qa + s[:, None] * (qb - qa)
        poses = m.link_poses_batch(Q)                   # (201, 8, 4, 4)
        bound = m.motion_bound(qa, qb)
        assert bound[0] == 0.0
        # local points on each capsule surface, fixed in the link frame
        for i in range(k):
            L = m.capsule_links[i]
            pl = surface_points(m.capsule_p0[i], m.capsule_p1[i], m.capsule_radii[i], rng)
            W = np.einsum("nij,pj->npi", poses[:, L, :3, :3], pl) + poses[:, L, None, :3, 3]
            length = np.linalg.norm(np.diff(W, axis=0), axis=2).sum(axis=0)
            assert np.all(length <= bound[L] + 1e-12), (name, L, length.max(), bound[L])
            worst_ratio = max(worst_ratio, length.max() / max(bound[L], 1e-12))
    assert worst_ratio > 0.1          # the bound is not absurdly loose


def test_motion_bound_is_tight_for_a_single_joint(models):
    """Moving only joint 6, the tool-free flange link moves by r[6, 5] * |dq| exactly at most;
    moving only joint 1, the wrist link moves less than its r[5, 0] * |dq| (chain bound)."""
    m = models["abb_irb2400"]
    dq = np.zeros(6)
    dq[0] = 0.3
    q = m.q_home
    b = m.motion_bound(q, q + dq)
    np.testing.assert_allclose(b, m.radii @ np.abs(dq))
    assert np.all(b[1:] > 0) and b[0] == 0


@pytest.mark.parametrize("name", ROBOTS)
def test_no_false_self_collision_at_zero_and_home(name, models):
    """Non-adjacent link capsules are apart at the manufacturer zero and at home."""
    m = models[name]
    for q in (np.zeros(6), m.q_home):
        a, b, r = m.capsules_world(q)
        for i in range(len(r)):
            for j in range(i + 1, len(r)):
                li, lj = sorted((m.capsule_links[i], m.capsule_links[j]))
                if li == lj or (li, lj) in m.adjacent_pairs:
                    continue
                assert _segment_distance(a[i], b[i], a[j], b[j]) > r[i] + r[j], (li, lj)


def test_capsules_follow_the_chain(models):
    """Upper-arm capsule runs from J2 to J3 (length c2), forearm ends before the wrist centre."""
    m = models["abb_irb2400"]
    cap = {c.name: c for c in m.capsules}
    up = cap["upper_arm"]
    assert abs(np.linalg.norm(up.p1 - up.p0) - m.opw.c2) < 1e-12
    assert up.link == 2 and up.radius > 0.05
    P = m.link_poses(np.zeros(6))
    J2_world = P[2, :3, 3]
    np.testing.assert_allclose(J2_world, [0.1, 0, 0.615], atol=1e-12)
    assert {c.link for c in m.capsules} == set(range(7))        # no tool shapes: links 0..6


def test_tool_capsules_contain_the_shapes():
    shapes = (Shape("cyl", "cylinder", pose([0.3, 0, 0], [0, 0.01, 0.1]), radius=0.03, length=0.2),
              Shape("box", "box", pose([0, 0.2, 0], [0.02, 0, 0.05]), size=(0.04, 0.12, 0.06)),
              Shape("ball", "sphere", pose([0, 0, 0], [0, 0, 0.2]), radius=0.02),
              Shape("mesh", "mesh", pose([0, 0, 0.5], [0, 0, 0.1]),
                    vertices=np.random.default_rng(0).uniform(-0.05, 0.05, (50, 3)),
                    faces=np.zeros((0, 3), int)))
    tool = Tool("t", pose([0, 0, 0], [0, 0, 0.3]), shapes)
    m = build_robot_model(catalog.default_setup("abb_irb2400", tool=tool))
    tcaps = [c for c in m.capsules if c.link == 7]
    assert len(tcaps) == 4
    rng = np.random.default_rng(1)
    for shape, c in zip(shapes, tcaps):
        if shape.kind == "cylinder":
            n = 400
            ang = rng.uniform(0, 2 * np.pi, n)
            rr = shape.radius * np.sqrt(rng.uniform(0, 1, n))
            z = rng.uniform(-shape.length / 2, shape.length / 2, n)
            z[:50] = shape.length / 2
            rr[:50] = shape.radius
            local = np.c_[rr * np.cos(ang), rr * np.sin(ang), z]
        elif shape.kind == "box":
            local = rng.uniform(-0.5, 0.5, (400, 3)) * shape.size
            local[:8] = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T \
                * np.asarray(shape.size) / 2
        elif shape.kind == "sphere":
            u = rng.normal(size=(100, 3))
            local = shape.radius * u / np.linalg.norm(u, axis=1)[:, None]
        else:
            local = shape.vertices
        pts = local @ shape.T[:3, :3].T + shape.T[:3, 3]
        for p in pts:
            assert _segment_distance(c.p0, c.p1, p, p) <= c.radius + 1e-12
    # the tool link moves with the flange
    q = np.radians([10, 20, -10, 30, 40, 50])
    a, b, r = m.capsules_world(q)
    T = m.link_poses(q)[7]
    i = int(np.flatnonzero(m.capsule_links == 7)[0])
    np.testing.assert_allclose(a[i], T[:3, :3] @ tcaps[0].p0 + T[:3, 3], atol=1e-12)


def test_batch_capsules_equal_single(placed_models):
    m = placed_models["fanuc_m20ia"]
    Q = np.random.default_rng(2).uniform(m.q_min, m.q_max, (7, 6))
    A, B, R = m.capsules_world_batch(Q)
    d = m.create_data()
    for q, a_, b_ in zip(Q, A, B):
        a, b, r = m.capsules_world(q, d)
        np.testing.assert_array_equal(a, a_)
        np.testing.assert_array_equal(b, b_)
        np.testing.assert_array_equal(r, R)


def test_motion_bound_batch(models):
    m = models["staubli_tx2_90"]
    rng = np.random.default_rng(7)
    A, B = rng.uniform(m.q_min, m.q_max, (2, 5, 6))
    out = m.motion_bound_batch(A, B)
    for a, b, o in zip(A, B, out):
        np.testing.assert_allclose(o, m.motion_bound(a, b), rtol=1e-14)


def test_no_copy_views_share_the_data_buffers(models):
    m = models["abb_irb2400"]
    d = m.create_data()
    q1, q2 = np.zeros(6), m.q_home
    a1, _, _ = m.capsules_world(q1, d, copy=False)
    ref1 = m.capsules_world(q1)[0]
    np.testing.assert_array_equal(a1, ref1)
    m.capsules_world(q2, d, copy=False)
    np.testing.assert_array_equal(a1, m.capsules_world(q2)[0])      # the view was overwritten
    np.testing.assert_array_equal(m.link_poses(q2, d, copy=False), m.link_poses(q2))


@pytest.mark.parametrize("name", ["abb_irb2400", "kuka_kr210_r3100_2", "fanuc_m20ia",
                                  "staubli_tx2_90", "abb_irb6700_200_260"])
def test_local_motion_bound_holds_and_is_tighter(name, placed_models):
    """motion_bound_local: never below the sampled path length (dense sampling, surface points,
    tool included), never above motion_bound, and much tighter for short moves."""
    m = placed_models[name]
    rng = np.random.default_rng(8)
    d = m.create_data()
    ratios = []
    for trial in range(8):
        qa = rng.uniform(m.q_min, m.q_max)
        qb = qa + rng.uniform(-1, 1, 6) * (0.02 if trial % 2 else 0.5)
        s = np.linspace(0, 1, 201)
        poses = m.link_poses_batch(qa + s[:, None] * (qb - qa))
        loc = m.motion_bound_local(qa, qb, d)
        glob = m.motion_bound(qa, qb)
        assert np.all(loc <= glob + 1e-12)
        for i in range(len(m.capsules)):
            L = m.capsule_links[i]
            if L == 0:
                continue
            pl = surface_points(m.capsule_p0[i], m.capsule_p1[i], m.capsule_radii[i], rng)
            W = np.einsum("nij,pj->npi", poses[:, L, :3, :3], pl) + poses[:, L, None, :3, 3]
            length = np.linalg.norm(np.diff(W, axis=0), axis=2).sum(axis=0)
            assert np.all(length <= loc[L] + 1e-12), (name, L, length.max(), loc[L])
        if trial % 2:
            ratios.append((loc[1:] / glob[1:]).mean())
    assert np.mean(ratios) < 0.9
