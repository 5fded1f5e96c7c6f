"""Static distance queries: compiled capsule distances vs coal, broad phase vs brute force."""
import coal
import numpy as np
import pytest

from robocell.geometry import CollisionWorld, capsule_distance_matrix, segment_distance
from robocell.geometry.testing import ToyArm
from robocell.station.model import Shape


def _T(x, y, z, R=None):
    M = np.eye(4)
    M[:3, 3] = [x, y, z]
    if R is not None:
        M[:3, :3] = R
    return M


def _coal_capsule(p0, p1, r):
    d = p1 - p0
    L = np.linalg.norm(d)
    z = d / L
    x = np.cross([1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0], z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(r, L), coal.Transform3s(R, (p0 + p1) / 2)


def test_capsule_distance_matches_coal():
    rng = np.random.default_rng(1)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    worst = 0.0
    for _ in range(2000):
        p0, p1, q0, q1 = rng.uniform(-1, 1, (4, 3))
        if rng.random() < 0.2:  # near-parallel segments, the delicate case
            q1 = q0 + (p1 - p0) * rng.uniform(0.2, 2) + rng.normal(0, 1e-7, 3)
        ra, rb = rng.uniform(0.01, 0.2, 2)
        mine = capsule_distance_matrix(p0[None], p1[None], np.array([ra]),
                                       q0[None], q1[None], np.array([rb]))[0, 0]
        ga, Ta = _coal_capsule(p0, p1, ra)
        gb, Tb = _coal_capsule(q0, q1, rb)
        ref = coal.distance(ga, Ta, gb, Tb, req, res)
        if ref > 1e-6:  # coal reports penetration with its own convention; compare separated pairs
            worst = max(worst, abs(mine - ref))
        else:
            assert mine <= 1e-6
    assert worst < 1e-6


def test_segment_distance_degenerate():
    p = np.array([0.0, 0, 0])
    q = np.array([1.0, 0, 0])
    assert segment_distance(p, p, q, q) == pytest.approx(1.0)
    assert segment_distance(p, q, np.array([0.5, 1.0, 0]), np.array([0.5, 1.0, 0])) == pytest.approx(1.0)
    # parallel overlapping
    assert segment_distance(p, q, np.array([0.5, 0.3, 0]), np.array([1.5, 0.3, 0])) == pytest.approx(0.3)


def _scene():
    rng = np.random.default_rng(3)
    env = [Shape("box", "box", _T(0.9, 0.1, 0.6), size=(0.3, 0.4, 1.0)),
           Shape("sph", "sphere", _T(0.5, 0.7, 1.3), radius=0.15),
           Shape("cyl", "cylinder", _T(-0.8, 0.4, 0.8), radius=0.1, length=0.8),
           Shape("cap", "capsule", _T(0.2, -0.9, 1.0), radius=0.08, length=0.5),
           Shape("floor", "box", _T(0, 0, -0.05), size=(4, 4, 0.1))]
    # a small triangle mesh (an open box-shaped shell)
    v = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (-0.2, 0.2) for z in (-0.1, 0.1)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4]])
    env.append(Shape("mesh", "mesh", _T(-0.5, -0.6, 1.4), vertices=v, faces=f))
    models = {"A": ToyArm("A"), "B": ToyArm("B", _T(0.0, 1.5, 0.0))}
    return CollisionWorld(None, models, environment=env), rng


def _brute_env(world, robot, q):
    """All capsule-shape pairs with coal, no broad phase."""
    rg = world._robots[robot]
    T = world._cap_frames(rg, q, None)
    req = coal.DistanceRequest()
    best = np.inf
    for i in rg.env_caps:
        Tc = coal.Transform3s(T[i, :3, :3].copy(), T[i, :3, 3].copy())
        for sh in world._env:
            best = min(best, coal.distance(rg.geoms[i], Tc, sh.geom, sh.T, req, coal.DistanceResult()))
    return best


def test_env_distance_broad_phase_is_exact():
    world, rng = _scene()
    data = world.create_data()
    for _ in range(300):
        q = rng.uniform(world.models["A"].q_min, world.models["A"].q_max) * 0.7
        ref = _brute_env(world, "A", q)
        got = world.env_distance("A", q, data)
        if ref > 1e-7:  # separated: exact (coal GJK tolerance)
            assert got == pytest.approx(ref, abs=1e-6)
        else:  # touching/penetrating: both report <= 0 (penetration depths use other conventions)
            assert got <= 1e-6
        # upto: exact below, a valid lower bound >= upto above
        lb = world.env_distance("A", q, data, upto=0.05)
        if ref < 0.05:
            assert lb == pytest.approx(got, abs=1e-9)
        else:
            assert 0.05 <= lb <= ref + 1e-6


def test_compiled_capsule_box_matches_coal():
    """The compiled capsule-vs-box/sphere/capsule distance against coal, incl. near-contacts."""
    rng = np.random.default_rng(5)
    req = coal.DistanceRequest()
    shapes = [Shape("b", "box", _T(0.1, -0.2, 0.3, _rot(rng)), size=(0.4, 0.2, 0.6)),
              Shape("s", "sphere", _T(-0.3, 0.2, 0.1), radius=0.2),
              Shape("c", "capsule", _T(0.3, 0.3, -0.2, _rot(rng)), radius=0.1, length=0.5)]
    from robocell.geometry.world import _shape_geometry
    from robocell.geometry.capsules import env_prim_bounds
    world = CollisionWorld(None, {}, environment=shapes)
    p = world._prim
    worst = 0.0
    for n in range(3000):
        a = rng.uniform(-1, 1, (1, 3))
        b = a + rng.normal(0, 0.5, (1, 3)) * (rng.random() > 0.1)  # 10% degenerate (point) capsules
        r = np.array([rng.uniform(0.01, 0.1)])
        got = env_prim_bounds(a, b, r, np.array([0]), p["kind"], p["R"], p["t"], p["h"], p["lo"], p["hi"],
                              np.array([np.inf]), -np.inf)[0]
        ga, Ta = _coal_capsule(a[0], b[0] + (b[0] == a[0]) * 1e-9, r[0])
        ref = min(coal.distance(ga, Ta, _shape_geometry(sh)[0],
                                coal.Transform3s(sh.T[:3, :3].copy(), sh.T[:3, 3].copy()), req,
                                coal.DistanceResult()) for sh in shapes)
        if ref > 1e-7:
            worst = max(worst, abs(got - ref))
        else:
            assert got <= 1e-6
    assert worst < 1e-6


def _rot(rng):
    A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return A * np.sign(np.linalg.det(A))


def test_self_and_pair_distance_vs_coal():
    world, rng = _scene()
    data = world.create_data()
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    rg = world._robots["A"]
    for _ in range(100):
        qa = rng.uniform(-2, 2, 6)
        qb = rng.uniform(-2, 2, 6)
        a0, a1, ra, _ = world.capsules("A", qa, data)
        b0, b1, rb, _ = world.capsules("B", qb, data)
        ref = min(coal.distance(*_coal_capsule(a0[i], a1[i], ra[i]), *_coal_capsule(b0[j], b1[j], rb[j]),
                                req, res) for i in range(len(ra)) for j in range(len(rb)))
        got = world.pair_distance("A", qa, "B", qb, data)
        assert got == pytest.approx(ref, abs=1e-6) or (ref <= 0 and got <= 1e-6)
        ref_self = min(coal.distance(*_coal_capsule(a0[i], a1[i], ra[i]),
                                     *_coal_capsule(a0[j], a1[j], ra[j]), req, res)
                       for i, j in zip(rg.self_i, rg.self_j))
        got_self = world.self_distance("A", qa, data)
        assert got_self == pytest.approx(ref_self, abs=1e-6) or (ref_self <= 0 and got_self <= 1e-6)


def test_batched_equals_single():
    world, rng = _scene()
    data = world.create_data()
    Q = rng.uniform(-1.5, 1.5, (50, 6))
    np.testing.assert_allclose(world.self_distances("A", Q, data),
                               [world.self_distance("A", q, data) for q in Q])
    np.testing.assert_allclose(world.env_distances("A", Q, data),
                               [world.env_distance("A", q, data) for q in Q])


def test_collision_detected_and_data_independent():
    world, _ = _scene()
    # arm pointing at the box at x=0.9: joint 2 tilts the upper arm forward
    q = np.array([0.1, 1.0, 0.0, 0, 0, 0])
    d1, d2 = world.create_data(), world.create_data()
    assert world.env_distance("A", q, d1) < 0
    assert not world.is_free("A", q, d2)
    assert world.is_free("A", np.zeros(6), d2)


def test_world_pickles():
    import pickle
    world, _ = _scene()
    w2 = pickle.loads(pickle.dumps(world))
    q = np.array([0.3, 0.2, -0.4, 0.1, 0.5, 0.0])
    assert w2.env_distance("A", q) == pytest.approx(world.env_distance("A", q))
