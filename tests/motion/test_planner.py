"""plan_motion on a toy cell: straight when certified, planned around a wall otherwise, certified
(re-checked independently by dense sampling), deterministic, clear errors; motion-time matrix."""
import numpy as np
import pytest

from robocell.errors import NoPathError
from robocell.geometry import CollisionWorld
from robocell.geometry.testing import ToyArm
from robocell.motion import MotionTimeMatrix, plan_motion, ptp_lower_bound, ptp_time
from robocell.station.model import Shape

C = 0.01


def _T(x, y, z):
    M = np.eye(4)
    M[:3, 3] = [x, y, z]
    return M


@pytest.fixture(scope="module")
def world():
    env = [Shape("wall", "box", _T(0.75, 0, 0.9), size=(0.1, 1.2, 0.7)),
           Shape("floor", "box", _T(0, 0, -0.05), size=(4, 4, 0.1))]
    return CollisionWorld(None, {"A": ToyArm("A")}, environment=env)


Q0 = np.array([-0.9, 0.5, 0.2, 0, 0.3, 0])
Q1 = np.array([0.9, 0.5, 0.2, 0, 0.3, 0])


def _dense_min_clearance(world, m, n=600):
    t = np.linspace(0, m.duration, n)
    Q = m.q_at_many(t)
    return min(world.env_distance("A", q) for q in Q), min(world.self_distance("A", q) for q in Q)


def test_straight_when_free(world):
    q1 = Q0 + np.array([-0.3, 0.0, 0.0, 0.2, 0, 0.5])
    m = plan_motion(world, "A", Q0, q1, clearance=C)
    assert m.method == "straight" and len(m.waypoints) == 2 and m.timing == "ptp"
    assert m.duration >= ptp_lower_bound(world.models["A"].qd_max, world.models["A"].qdd_max,
                                         Q0[None], q1[None])[0, 0]


@pytest.mark.parametrize("timing", ["ptp", "toppra"])
def test_planned_around_wall_is_collision_free(world, timing):
    assert not world.check_segment_env("A", Q0, Q1, C).free
    m = plan_motion(world, "A", Q0, Q1, clearance=C, timing=timing, seed=3)
    assert m.method == "rrtconnect" and m.certified and len(m.waypoints) > 2
    np.testing.assert_allclose(m.q_at(0.0), Q0)
    np.testing.assert_allclose(m.q_at(m.duration), Q1, atol=1e-9)
    d_env, d_self = _dense_min_clearance(world, m)
    assert d_env >= C - 1e-9 and d_self >= -1e-9
    assert m.timing == timing
    for a, b in m.segments():  # the executed path's pieces are certified (with the chord margin)
        assert world.check_segment_env("A", a, b, C + m.chord_margin).free
    if timing == "toppra":
        assert 0 < m.chord_margin <= 0.002 and len(m.segments()) > len(m.waypoints)
    t, Q = m.sample(0.01)
    assert t[0] == 0 and t[-1] == pytest.approx(m.duration) and np.all(np.diff(t) <= 0.01 + 1e-12)


def test_deterministic_with_seed(world):
    a = plan_motion(world, "A", Q0, Q1, clearance=C, seed=5)
    b = plan_motion(world, "A", Q0, Q1, clearance=C, seed=5)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert a.duration == b.duration


def test_no_path_error_names_robot_and_configurations(world):
    q_bad = np.array([0.0, 1.0, 0.0, 0, 0, 0])  # upper arm inside the wall
    assert world.env_distance("A", q_bad) < 0
    with pytest.raises(NoPathError) as e:
        plan_motion(world, "A", Q0, q_bad, clearance=C)
    msg = str(e.value)
    assert "robot A" in msg and "q0=[-0.9000" in msg and "q1=[0.0000, 1.0000" in msg
    with pytest.raises(NoPathError, match="joint limits"):
        plan_motion(world, "A", Q0, Q0 + 10.0, clearance=C)


def test_planning_failure_within_limits_is_no_path_error(world):
    with pytest.raises(NoPathError, match=r"robot A .* within 1e-06 s"):
        plan_motion(world, "A", Q0, Q1, clearance=C, time_limit=1e-6)


def test_motion_time_matrix_lazy_and_symmetric(world):
    rng = np.random.default_rng(1)
    configs = [Q0, Q1]
    while len(configs) < 6:
        q = rng.uniform(-1, 1, 6) * np.array([1.5, 0.6, 0.6, 1, 1, 1])
        if world.is_free("A", q, clearance=C):
            configs.append(q)
    M = MotionTimeMatrix(world, "A", np.array(configs), clearance=C, time_limit=2.0)
    assert M.num_planned == 0
    L = M.matrix()
    np.testing.assert_allclose(L, M.lower)
    t01 = M.time(0, 1)
    assert M.num_planned == 2 and M.is_planned(1, 0)
    assert t01 >= M.lower[0, 1] - 1e-12
    back = M.motion(1, 0)
    assert back.duration == pytest.approx(t01, rel=1e-4)  # TOPP-RA grid: not bit-symmetric
    np.testing.assert_allclose(back.q_at(0), Q1)
    M.plan([(i, j) for i in range(6) for j in range(6)])
    F = M.matrix()
    assert np.all(F >= M.lower - 1e-9) and np.all(np.isfinite(F))
    np.testing.assert_allclose(F, F.T, rtol=1e-4)


def test_motion_time_matrix_across_processes_matches_serial(world):
    rng = np.random.default_rng(2)
    configs = [Q0, Q1]
    while len(configs) < 5:
        q = rng.uniform(-1, 1, 6) * np.array([1.5, 0.6, 0.6, 1, 1, 1])
        if world.is_free("A", q, clearance=C):
            configs.append(q)
    pairs = [(i, j) for i in range(5) for j in range(i + 1, 5)]
    serial = MotionTimeMatrix(world, "A", np.array(configs), clearance=C, seed=1)
    serial.plan(pairs)
    par = MotionTimeMatrix(world, "A", np.array(configs), clearance=C, seed=1)
    par.plan(pairs, processes=2)
    np.testing.assert_allclose(par.matrix(), serial.matrix())


def test_check_motion_pair():
    from robocell.geometry.testing import ToyArm as Arm
    from robocell.motion import check_motion_pair, ptp_motion
    A, B = Arm("A"), Arm("B", _T(1.6, 0, 0))
    w = CollisionWorld(None, {"A": A, "B": B}, environment=[])
    qa = [np.array([0, 0.3, 0.2, 0, 0.3, 0.0]), np.array([0.4, 0.5, 0.2, 0, 0.3, 0.0]),
          np.array([0.8, 0.5, 0.0, 0, 0.3, 0.0])]
    far = [np.array([np.pi, 0, 0, 0, 0, 0.0]), np.array([np.pi - 0.3, 0, 0, 0, 0, 0.0])]
    near = [np.array([np.pi, 0.9, 0.0, 0, 0, 0.0]), np.array([np.pi + 0.2, 0.9, 0.0, 0, 0, 0.0])]
    ma = ptp_motion("A", A, qa)
    r = check_motion_pair(w, ma, ptp_motion("B", B, far), 0.02)
    assert r.free and r.num_piece_pairs == 2
    r = check_motion_pair(w, ma, ptp_motion("B", B, near), 0.02)
    assert not r.free
    ia, sa, ib, sb = r.witness
    qa_w = qa[ia] + sa * (qa[ia + 1] - qa[ia])
    qb_w = near[ib] + sb * (near[ib + 1] - near[ib])
    assert w.pair_distance("A", qa_w, "B", qb_w) < 0.02 + 1e-3


def test_plan_around_robot_standing_still():
    """avoid=[(robot, q)]: another robot standing still is an obstacle; the straight motion that
    comes too close to it is replaced by a planned one, re-checked here by certified pair checks
    of every piece and by dense sampling."""
    from robocell.geometry.testing import ToyArm as Arm
    A, B = Arm("A"), Arm("B", _T(1.6, 0, 0))
    w = CollisionWorld(None, {"A": A, "B": B}, environment=[])
    qb = np.array([np.pi, 0.7, 0.2, 0, 0, 0.0])
    assert not w.check_segment_pair("A", Q0, Q1, "B", qb, qb, 0.02).free
    assert plan_motion(w, "A", Q0, Q1, clearance=C).method == "straight"   # B ignored
    m = plan_motion(w, "A", Q0, Q1, clearance=C, avoid=[("B", qb)], robot_clearance=0.02, seed=1)
    W = m.waypoints
    assert m.method == "rrtconnect" and len(W) > 2
    assert all(w.check_segment_pair("A", W[k], W[k + 1], "B", qb, qb, 0.02).free
               for k in range(len(W) - 1))
    t = np.linspace(0, m.duration, 400)
    assert min(w.pair_distance("A", q, "B", qb) for q in m.q_at_many(t)) >= 0.02
    with pytest.raises(NoPathError, match="standing still"):
        plan_motion(w, "A", Q0, Q1, clearance=C, avoid=[("B", qb)], robot_clearance=0.2)


def _certified_polyline(world, robot, m, clearance):
    W = m.waypoints
    return all(world.check_segment_env(robot, W[k], W[k + 1], clearance).free
               for k in range(len(W) - 1))


@pytest.mark.parametrize("seed", [0, 3, 5])
def test_refined_detour_is_certified_and_never_slower(world, seed):
    """refine_ptp (default with PTP timing): every piece of the refined polyline passes an
    independent certified check, and the PTP duration is at most the un-refined one."""
    plain = plan_motion(world, "A", Q0, Q1, clearance=C, seed=seed, refine=False)
    m = plan_motion(world, "A", Q0, Q1, clearance=C, seed=seed)
    assert m.method == "rrtconnect" and m.timing == "ptp" and len(m.waypoints) > 2
    np.testing.assert_array_equal(m.waypoints[0], Q0)
    np.testing.assert_array_equal(m.waypoints[-1], Q1)
    assert _certified_polyline(world, "A", m, C)
    assert m.duration <= plain.duration + 1e-12
    assert m.duration == pytest.approx(sum(ptp_time(world.models["A"], a, b)
                                           for a, b in m.segments()))
    again = plan_motion(world, "A", Q0, Q1, clearance=C, seed=seed)
    np.testing.assert_array_equal(again.waypoints, m.waypoints)


def test_refine_ptp_keeps_certified_and_respects_the_budget(world):
    """refine_ptp on a shortcut path directly: same ends, within the joint limits, not slower,
    and with max_checks=0 the path is returned unchanged."""
    from robocell.motion.planner import _Checker, refine_ptp
    model = world.models["A"]
    W = plan_motion(world, "A", Q0, Q1, clearance=C, seed=1, refine=False).waypoints
    chk = _Checker(world, "A", C, 0.0, 1e-3, None)

    def total(P):
        return sum(ptp_time(model, P[k], P[k + 1]) for k in range(len(P) - 1))

    R = refine_ptp(chk, model, W, np.random.default_rng(1))
    assert total(R) < total(W) and np.all(R >= model.q_min) and np.all(R <= model.q_max)
    assert all(world.check_segment_env("A", R[k], R[k + 1], C).free for k in range(len(R) - 1))
    np.testing.assert_array_equal(refine_ptp(chk, model, W, np.random.default_rng(1),
                                             max_checks=0), W)


def test_refined_detour_faster_in_builtin_station():
    """A real detour of stud-welding-4r (robot R3 between two stud configurations): the refined
    motion is strictly faster than the shortcut path and certified against the station."""
    from robocell.kinematics import build_robot_model
    from robocell.station import load_station
    st = load_station("stud-welding-4r")
    models = {r.name: build_robot_model(r) for r in st.robots}
    w = CollisionWorld(st, models)
    q0 = np.array([0.2415, -1.2437, 1.697, 0.0, 1.1175, 2.5977])
    q1 = np.array([0.0867, -1.1208, 1.4178, 0.0, 1.2738, 2.4429])
    assert not w.check_segment_env("R3", q0, q1).free
    plain = plan_motion(w, "R3", q0, q1, seed=0, refine=False)
    m = plan_motion(w, "R3", q0, q1, seed=0)
    assert plain.method == m.method == "rrtconnect"
    assert m.duration < plain.duration - 0.1
    assert m.duration >= ptp_lower_bound(models["R3"].qd_max, models["R3"].qdd_max,
                                         q0[None], q1[None])[0, 0]
    assert _certified_polyline(w, "R3", m, w.clearance_env)


def test_restarts_keep_the_fastest_certified_detour(world):
    """restarts=K plans with seeds seed..seed+K-1 and keeps the shortest PTP duration: never
    slower than any single attempt, equal to the best of them, certified, deterministic; a free
    straight motion makes no restart."""
    single = [plan_motion(world, "A", Q0, Q1, clearance=C, seed=s) for s in range(2, 6)]
    m = plan_motion(world, "A", Q0, Q1, clearance=C, seed=2, restarts=4)
    assert m.duration == pytest.approx(min(x.duration for x in single), abs=1e-9)
    assert m.duration <= single[0].duration + 1e-12
    assert _certified_polyline(world, "A", m, C)
    again = plan_motion(world, "A", Q0, Q1, clearance=C, seed=2, restarts=4)
    np.testing.assert_array_equal(again.waypoints, m.waypoints)
    q1 = Q0 + np.array([-0.3, 0.0, 0.0, 0.2, 0, 0.5])
    assert plan_motion(world, "A", Q0, q1, clearance=C, restarts=4).method == "straight"
