"""Certified continuous checks vs dense-sampling ground truth (5,000 random cases in total:
3,000 robot-environment, 600 robot-environment + self, 1,400 robot-robot segment pairs).

Tolerances: a check may answer "not free" when the true margin (distance - clearance) is below
tol = 1 mm (it then returns a witness with margin < tol); it must NEVER answer "free" when any
ground-truth sample violates the clearance (float slack 1e-9 m). Conversely, when the sampled
margin minus the sampling error bound (sigma * spacing / 2) is >= tol, it must answer "free".
About half of the cases are grazing: the clearance is set within +-2 tol of the sampled minimum.
"""
import numpy as np
import pytest

from robocell.geometry import CollisionWorld
from robocell.geometry.testing import _AXES, ToyArm
from robocell.station.model import Shape

# ---- independent, vectorized ground truth (numpy only, no numba/coal) ----------------------
# Batched forward kinematics of ToyArm and closed-form segment distances computed a different way
# from robocell.geometry.capsules: the minimum of the convex squared distance over [0,1]^2 is either
# the interior stationary point or on one of the four edges (point-segment distances).


def rot_batch(axis, a):
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i = "xyz".index(axis)
    j, k = [x for x in range(3) if x != i]
    R[..., i, i] = 1
    R[..., j, j] = c
    R[..., k, k] = c
    if axis == "y":
        R[..., k, j] = -s
        R[..., j, k] = s
    else:
        R[..., j, k] = -s
        R[..., k, j] = s
    return R


def capsules_batch(arm, Q):
    """World capsule ends of a ToyArm for configurations Q (n, 6) -> a, b (n, k, 3), r (k,)."""
    n = len(Q)
    T = np.broadcast_to(arm.T_world_base, (n, 4, 4)).copy()
    frames = [T.copy()]
    for i in range(6):
        step = np.zeros((n, 4, 4))
        step[:, :3, :3] = rot_batch(_AXES[i], Q[:, i])
        step[:, :3, 3] = arm._offsets[i]
        step[:, 3, 3] = 1
        T = T @ step
        frames.append(T)
    frames.append(T)  # tool = flange frame
    F = np.stack(frames, axis=1)  # (n, 8, 4, 4)
    links = np.array([c.link for c in arm.capsules])
    p0 = np.array([c.p0 for c in arm.capsules])
    p1 = np.array([c.p1 for c in arm.capsules])
    Fl = F[:, links]
    a = np.einsum("nkij,kj->nki", Fl[..., :3, :3], p0) + Fl[..., :3, 3]
    b = np.einsum("nkij,kj->nki", Fl[..., :3, :3], p1) + Fl[..., :3, 3]
    return a, b, np.array([c.radius for c in arm.capsules])


def _components(*xs):
    """(..., 3) arrays -> contiguous component-first (3, ...) arrays, same number of dims."""
    nd = max(np.ndim(x) for x in xs)
    out = []
    for x in xs:
        x = np.asarray(x, float)
        x = x.reshape((1,) * (nd - x.ndim) + x.shape)
        out.append(np.ascontiguousarray(np.moveaxis(x, -1, 0)))
    return out


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _point_segment(p, a, b):
    """Component-first arrays (3, ...)."""
    ab = b - a
    den = np.maximum(_dot(ab, ab), 1e-300)
    t = np.clip(_dot(p - a, ab) / den, 0, 1)
    e = a + t * ab - p
    return np.sqrt(_dot(e, e))


def point_segment(p, a, b):
    """Distance from points p to segments [a, b], broadcasting over leading axes (..., 3)."""
    return _point_segment(*_components(p, a, b))


def segment_segment(p0, p1, q0, q1):
    """Distance between segments (..., 3), broadcasting over leading axes."""
    p0, p1, q0, q1 = _components(p0, p1, q0, q1)
    d = np.minimum(np.minimum(_point_segment(p0, q0, q1), _point_segment(p1, q0, q1)),
                   np.minimum(_point_segment(q0, p0, p1), _point_segment(q1, p0, p1)))
    u, v, w = p1 - p0, q1 - q0, p0 - q0
    a, b, c = _dot(u, u), _dot(u, v), _dot(v, v)
    e, f = _dot(u, w), _dot(v, w)
    den = a * c - b * b
    ok = den > 1e-12 * np.maximum(a * c, 1e-300)
    den = np.where(ok, den, 1.0)
    s = (b * f - c * e) / den
    t = (a * f - b * e) / den
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    g = w + s * u - t * v
    return np.where(inside, np.minimum(d, np.sqrt(_dot(g, g))), d)


TOL = 1e-3
SLACK = 1e-9


def _T(p, R=None):
    M = np.eye(4)
    M[:3, 3] = p
    if R is not None:
        M[:3, :3] = R
    return M


def _random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _env_scene(rng):
    shapes, truth = [], []
    for k in range(5):
        c = rng.uniform([-1.3, -1.3, 0.2], [1.3, 1.3, 1.8])
        if k % 2 == 0:
            r = rng.uniform(0.05, 0.2)
            shapes.append(Shape(f"s{k}", "sphere", _T(c), radius=r))
            truth.append(("sphere", c, None, r))
        else:
            R = _random_rotation(rng)
            r, L = rng.uniform(0.03, 0.12), rng.uniform(0.2, 0.8)
            shapes.append(Shape(f"c{k}", "capsule", _T(c, R), radius=r, length=L))
            truth.append(("capsule", c - R[:, 2] * L / 2, c + R[:, 2] * L / 2, r))
    return shapes, truth


def _env_truth(arm, truth, Q):
    """(n, k) distance of each capsule to the environment and (n, p) self distances."""
    a, b, r = capsules_batch(arm, Q)
    d = np.full(a.shape[:2], np.inf)
    for kind, p, p1, ro in truth:
        if kind == "sphere":
            di = point_segment(p, a, b) - r - ro
        else:
            di = segment_segment(a, b, p, p1) - r - ro
        d = np.minimum(d, di)
    return d, a, b, r


def _margins(arm, rg, truth, links, Q, with_self=True):
    """Ground truth for configurations Q (..., 6): env distance (links 1..) and self distance."""
    shape = Q.shape[:-1]
    d_env, a, b, r = _env_truth(arm, truth, Q.reshape(-1, 6))
    d_env = d_env[:, links != 0].min(axis=1).reshape(shape)
    if not with_self:
        return d_env, np.full(shape, np.inf)
    d_self = (segment_segment(a[:, rg.self_i], b[:, rg.self_i], a[:, rg.self_j], b[:, rg.self_j])
              - r[rg.self_i] - r[rg.self_j]).min(axis=1).reshape(shape)
    return d_env, d_self


@pytest.mark.parametrize("with_self,num_scenes,seed", [(False, 15, 2024), (True, 3, 7)])
def test_segment_env_never_certifies_a_collision(with_self, num_scenes, seed):
    """3,000 environment-only cases and 600 with self-collision too."""
    rng = np.random.default_rng(seed)
    arm = ToyArm("A")
    links = np.array([c.link for c in arm.capsules])
    per_scene, num_samples = 200, 129
    s = np.linspace(0, 1, num_samples)
    stats = dict(free=0, false_free=0, not_free=0, must_be_free=0, grazing=0, queries=0)
    for _ in range(num_scenes):
        shapes, truth = _env_scene(rng)
        world = CollisionWorld(None, {"A": arm}, environment=shapes)
        data = world.create_data()
        rg = world._robots["A"]
        q0 = rng.uniform(arm.q_min, arm.q_max, (per_scene, 6)) * 0.8
        step = rng.normal(size=(per_scene, 6))
        q1 = q0 + step / np.linalg.norm(step, axis=1, keepdims=True) * rng.uniform(0.02, 1.5, (per_scene, 1))
        Q = q0[:, None] + s[None, :, None] * (q1 - q0)[:, None]          # (cases, samples, 6)
        d_env, d_self = _margins(arm, rg, truth, links, Q, with_self)
        witnesses, clearances = [], []
        for n in range(per_scene):
            dmin = d_env[n].min()
            if rng.random() < 0.5 and dmin > 0:
                c = max(0.0, dmin + rng.uniform(-2 * TOL, 2 * TOL))
                stats["grazing"] += 1
            else:
                c = rng.uniform(0.0, 0.05)
            res = world.check_segment_env("A", q0[n], q1[n], c, data, tol=TOL,
                                          self_collision=with_self)
            stats["queries"] += res.num_queries
            margin = np.minimum(d_env[n] - c, d_self[n])
            if res.free:
                stats["free"] += 1
                if margin.min() < -SLACK:
                    stats["false_free"] += 1
            else:
                stats["not_free"] += 1
                witnesses.append((n, res.witness))
                clearances.append(c)
                # completeness: clearly free segments must be certified
                sigma = world.motion_bounds("A", q0[n], q1[n])
                err = 2 * sigma.max() * (s[1] - s[0]) / 2   # (x2: self pairs, both links move)
                if margin.min() - err >= TOL:
                    stats["must_be_free"] += 1
        # every witness has margin < tol (ground truth at the witness configuration)
        idx = np.array([n for n, _ in witnesses])
        sw = np.array([w for _, w in witnesses])
        Qw = q0[idx] + sw[:, None] * (q1[idx] - q0[idx])
        de, ds = _margins(arm, rg, truth, links, Qw, with_self)
        mw = np.minimum(de - np.array(clearances), ds)
        assert (mw < TOL + 1e-7).all(), "witness must have margin < tol"
    assert stats["false_free"] == 0, stats
    assert stats["must_be_free"] == 0, stats
    n = num_scenes * per_scene
    assert stats["free"] > 0.1 * n and stats["not_free"] > 0.1 * n and stats["grazing"] > 0.2 * n, stats


def _real_pair_models(rng, setup):
    """Two copies of a catalog robot (real kinematics and capsules) at a random relative pose."""
    import dataclasses

    from robocell.kinematics import build_robot_model
    ang, yaw = rng.uniform(0, 2 * np.pi, 2)
    dist = rng.uniform(1.2, 3.0)
    c_, s_ = np.cos(yaw), np.sin(yaw)
    Tb = _T([dist * np.cos(ang), dist * np.sin(ang), 0.0], np.array([[c_, -s_, 0], [s_, c_, 0], [0, 0, 1]]))
    A = build_robot_model(dataclasses.replace(setup, name="A", T_world_base=np.eye(4)))
    B = build_robot_model(dataclasses.replace(setup, name="B", T_world_base=Tb))
    return A, B


def _grid_min_distance(ends_a, ends_b):
    """Per case, the minimum capsule distance over the (s_a, s_b) grid -> (cases,), exactly.

    Capsule pairs whose sweep AABBs (over the sampled positions) are farther apart than an upper
    bound of the minimum (the distance at grid point (0, 0)) cannot attain it and are skipped."""
    (aa, ab, ra), (ba, bb, rb) = ends_a, ends_b          # (cases, m, k, 3), radii (k,)
    cases = aa.shape[0]
    U = (segment_segment(aa[:, 0, :, None], ab[:, 0, :, None], ba[:, 0, None, :], bb[:, 0, None, :])
         - ra[:, None] - rb[None, :]).min(axis=(1, 2))
    lo_a = np.minimum(aa, ab).min(axis=1) - ra[:, None]
    hi_a = np.maximum(aa, ab).max(axis=1) + ra[:, None]   # (cases, ka, 3)
    lo_b = np.minimum(ba, bb).min(axis=1) - rb[:, None]
    hi_b = np.maximum(ba, bb).max(axis=1) + rb[:, None]
    gap = np.maximum(np.maximum(lo_b[:, None] - hi_a[:, :, None], lo_a[:, :, None] - hi_b[:, None]), 0)
    g = np.sqrt((gap ** 2).sum(-1))                        # (cases, ka, kb)
    n, i, j = np.nonzero(g <= U[:, None, None])
    d = (segment_segment(aa[n, :, i][:, :, None], ab[n, :, i][:, :, None],
                         ba[n, :, j][:, None, :], bb[n, :, j][:, None, :])
         - (ra[i] + rb[j])[:, None, None]).min(axis=(1, 2))
    out = U.copy()
    np.minimum.at(out, n, d)
    return out


def test_segment_pair_never_certifies_a_collision():
    """1,400 two-robot cases (real catalog robot models, random relative poses): all relative
    timings (the whole (s_a, s_b) square) against a 13x13 grid of exact capsule distances."""
    from robocell.station import load_station
    setup = load_station("stud-welding-4r").robots[0]
    rng = np.random.default_rng(99)
    num_scenes, per_scene, m = 14, 100, 13
    s = np.linspace(0, 1, m)
    stats = dict(free=0, false_free=0, not_free=0, must_be_free=0, grazing=0, queries=0)
    for _ in range(num_scenes):
        A, B = _real_pair_models(rng, setup)
        world = CollisionWorld(None, {"A": A, "B": B}, environment=[])
        data = world.create_data()
        ends = {}
        qs = {}
        for name, arm in (("A", A), ("B", B)):
            span = (arm.q_max - arm.q_min) * 0.4
            mid = (arm.q_max + arm.q_min) / 2
            q0 = mid + rng.uniform(-1, 1, (per_scene, 6)) * span
            step = rng.normal(size=(per_scene, 6))
            q1 = q0 + step / np.linalg.norm(step, axis=1, keepdims=True) * rng.uniform(0.02, 1.2, (per_scene, 1))
            Q = q0[:, None] + s[None, :, None] * (q1 - q0)[:, None]
            a, b, r = arm.capsules_world_batch(Q.reshape(-1, 6))
            ends[name] = (a.reshape(per_scene, m, -1, 3), b.reshape(per_scene, m, -1, 3), np.asarray(r))
            qs[name] = (q0, q1)
        D = _grid_min_distance(ends["A"], ends["B"])
        witness_cases = []
        for n in range(per_scene):
            dmin = D[n]
            if rng.random() < 0.5 and dmin > 0:
                c = max(0.0, dmin + rng.uniform(-2 * TOL, 2 * TOL))
                stats["grazing"] += 1
            else:
                c = rng.uniform(0.0, 0.05)
            res = world.check_segment_pair("A", qs["A"][0][n], qs["A"][1][n], "B", qs["B"][0][n],
                                           qs["B"][1][n], c, data, tol=TOL)
            stats["queries"] += res.num_queries
            if res.free:
                stats["free"] += 1
                if D[n] - c < -SLACK:
                    stats["false_free"] += 1
            else:
                stats["not_free"] += 1
                witness_cases.append((n, res.witness, c))
                sa = world.motion_bounds("A", qs["A"][0][n], qs["A"][1][n]).max()
                sb = world.motion_bounds("B", qs["B"][0][n], qs["B"][1][n]).max()
                err = (sa + sb) * (s[1] - s[0]) / 2
                if D[n] - c - err >= TOL:
                    stats["must_be_free"] += 1
        for n, (wa, wb), c in witness_cases:
            qa = qs["A"][0][n] + wa * (qs["A"][1][n] - qs["A"][0][n])
            qb = qs["B"][0][n] + wb * (qs["B"][1][n] - qs["B"][0][n])
            a0, a1, r_a = A.capsules_world(qa)
            b0, b1, r_b = B.capsules_world(qb)
            dw = (segment_segment(a0[:, None], a1[:, None], b0[None], b1[None])
                  - r_a[:, None] - r_b[None]).min()
            assert dw - c < TOL + 1e-7
    assert stats["false_free"] == 0, stats
    assert stats["must_be_free"] == 0, stats
    n = num_scenes * per_scene
    assert stats["free"] > 0.1 * n and stats["not_free"] > 0.1 * n and stats["grazing"] > 0.2 * n, stats


def test_simple_cases_and_counts():
    far = CollisionWorld(None, {"A": ToyArm("A"), "B": ToyArm("B", _T([6.0, 0, 0]))}, environment=[])
    q0, q1 = np.zeros(6), np.array([1.0, 0.5, -0.3, 0.2, 0.1, 2.0])
    r = far.check_segment_pair("A", q0, q1, "B", q1, q0, 0.02)
    assert r.free and r.num_queries == 1 and r.witness is None
    same = CollisionWorld(None, {"A": ToyArm("A"), "B": ToyArm("B")}, environment=[])
    r = same.check_segment_pair("A", q0, q1, "B", q0, q1, 0.02)
    assert not r.free and r.margin < 0 and r.num_queries == 1
    # a standing robot (q0 == q1): zero motion bound, one query decides
    r = far.check_segment_env("A", q0, q0, 0.01)
    assert r.free and r.num_queries <= 2
    with pytest.raises(ValueError, match="clearance"):
        far.check_segment_env("A", q0, q1, -0.01)


def test_witness_is_a_real_collision_when_deep():
    shapes = [Shape("wall", "box", _T([0.75, 0, 0.9]), size=(0.1, 1.2, 0.7))]
    world = CollisionWorld(None, {"A": ToyArm("A")}, environment=shapes)
    q0 = np.array([-0.9, 0.5, 0.2, 0, 0.3, 0])
    q1 = np.array([0.9, 0.5, 0.2, 0, 0.3, 0])
    r = world.check_segment_env("A", q0, q1, 0.01)
    assert not r.free and r.margin <= 0
    assert world.env_distance("A", q0 + r.witness * (q1 - q0)) < 0.01


def test_query_budget_never_certifies():
    shapes = [Shape("ball", "sphere", _T([0.6, 0.0, 0.9]), radius=0.1)]
    world = CollisionWorld(None, {"A": ToyArm("A")}, environment=shapes)
    q0 = np.array([-0.6, 0.3, 0.0, 0, 0.3, 0])
    q1 = np.array([0.6, 0.3, 0.0, 0, 0.3, 0])
    full = world.check_segment_env("A", q0, q1, 0.0)
    assert full.free and full.num_queries > 3
    r = world.check_segment_env("A", q0, q1, 0.0, max_queries=3)
    assert not r.free and r.witness is not None and r.num_queries == 3


def test_segment_env_with_boxes_against_coal_sampling():
    """100 cases (half grazing) against rotated boxes: ground truth = coal distances at 33 samples
    per segment (independent of the compiled capsule-box path the check uses)."""
    import coal
    rng = np.random.default_rng(11)
    arm = ToyArm("A")
    links = np.array([c.link for c in arm.capsules])
    s = np.linspace(0, 1, 33)
    req = coal.DistanceRequest()
    false_free = free = 0
    for _ in range(2):
        shapes = [Shape(f"b{k}", "box", _T(rng.uniform([-1.2, -1.2, 0.2], [1.2, 1.2, 1.6]), _random_rotation(rng)),
                        size=tuple(rng.uniform(0.05, 0.5, 3))) for k in range(3)]
        boxes = [(coal.Box(*sh.size), coal.Transform3s(sh.T[:3, :3].copy(), sh.T[:3, 3].copy())) for sh in shapes]
        world = CollisionWorld(None, {"A": arm}, environment=shapes)
        data = world.create_data()
        for _ in range(50):
            q0 = rng.uniform(arm.q_min, arm.q_max) * 0.8
            step = rng.normal(size=6)
            q1 = q0 + step / np.linalg.norm(step) * rng.uniform(0.02, 1.5)
            a, b, r = capsules_batch(arm, q0 + s[:, None] * (q1 - q0))
            d = np.inf
            for n in range(len(s)):
                for i in np.flatnonzero(links != 0):
                    p0, p1 = a[n, i], b[n, i]
                    L = np.linalg.norm(p1 - p0)
                    z = (p1 - p0) / L
                    x = np.cross([1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0], z)
                    x /= np.linalg.norm(x)
                    Tc = coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (p0 + p1) / 2)
                    cap = coal.Capsule(r[i], L)
                    for g, Tb in boxes:
                        d = min(d, coal.distance(cap, Tc, g, Tb, req, coal.DistanceResult()))
            c = max(0.0, d + rng.uniform(-2 * TOL, 2 * TOL)) if (rng.random() < 0.5 and d > 0) else 0.01
            res = world.check_segment_env("A", q0, q1, c, data, tol=TOL, self_collision=False)
            if res.free:
                free += 1
                false_free += d < c - 1e-6   # coal's GJK tolerance
    assert false_free == 0
    assert free > 10
