"""Analytic IK: round trips on random reachable poses for every catalog robot, all branches and
every turn of joints with more than 2*pi range, each checked by FK to 1e-9."""
import itertools

import numpy as np
import pytest
from py_opw_kinematics import KinematicModel, Robot, RigidTransform

from _kin_helpers import ROBOTS


def expected_solutions(m, T_world_tcp):
    """Independent reference: all 8 branch slots of py-opw-kinematics' `reach` (a different code
    path from `inverse`), every turn inside the limits, FK-checked."""
    p = m.opw
    r = Robot(KinematicModel(a1=p.a1, a2=p.a2, b=p.b, c1=p.c1, c2=p.c2, c3=p.c3, c4=p.c4,
                             offsets=tuple(p.offsets), flip_axes=tuple(s < 0 for s in p.signs)),
              degrees=False)
    T_bf = np.linalg.inv(m.T_world_base) @ T_world_tcp @ np.linalg.inv(m.T_flange_tcp)
    joints = r.reach(RigidTransform.from_matrix(T_bf)).joints[0]
    out = []
    for q in joints[np.all(np.isfinite(joints), axis=1)]:
        turns = []
        for j in range(6):
            base = np.arctan2(np.sin(q[j]), np.cos(q[j]))
            ks = range(-3, 4)
            turns.append([base + 2 * np.pi * k for k in ks
                          if m.q_min[j] - 1e-9 <= base + 2 * np.pi * k <= m.q_max[j] + 1e-9])
        out.extend(itertools.product(*turns))
    out = [np.array(s) for s in out if np.abs(m.fk(np.array(s)) - T_world_tcp).max() < 1e-9]
    uniq = []
    for s in out:
        if not any(np.abs(s - u).max() < 1e-7 for u in uniq):
            uniq.append(s)
    return uniq


@pytest.mark.parametrize("name", ROBOTS)
def test_ik_round_trip_all_branches(name, placed_models):
    m = placed_models[name]
    d = m.create_data()
    rng = np.random.default_rng(10)
    total = 0
    for _ in range(12):
        q = rng.uniform(m.q_min, m.q_max)
        T = m.fk(q, d)
        S = m.ik(T, data=d)
        assert len(S) >= 1
        # the configuration we started from is among the solutions
        assert np.abs(S - q).max(axis=1).min() < 1e-7
        for s in S:
            assert m.within_limits(s, tol=0.0)
            Ts = m.fk(s, d)
            assert np.abs(Ts[:3, 3] - T[:3, 3]).max() <= 1e-9
            assert np.abs(Ts[:3, :3] - T[:3, :3]).max() <= 1e-9
            np.testing.assert_allclose(m.pin_fk(s, d), T, atol=1e-9)
        # every branch and turn, no duplicates
        ref = expected_solutions(m, T)
        assert len(S) == len(ref)
        for r in ref:
            assert np.abs(S - r).max(axis=1).min() < 1e-7
        total += len(S)
    assert total >= 12


def test_turns_give_distinct_configurations(models):
    """IRB 2400 axis 6 has +-400 deg: a pose with q6 = 10 deg also has q6 = 370 and -350 deg."""
    m = models["abb_irb2400"]
    q = np.radians([10, 20, 10, 30, 40, 10])
    S = m.ik(m.fk(q))
    same_arm = S[np.abs(S[:, :5] - q[:5]).max(axis=1) < 1e-7]
    np.testing.assert_allclose(np.sort(np.degrees(same_arm[:, 5])), [-350, 10, 370], atol=1e-6)


def test_unreachable_pose_gives_no_solution(models):
    m = models["kuka_kr6_r700_sixx"]
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.5]
    S = m.ik(T)
    assert S.shape == (0, 6)


def test_joint_limits_remove_branches(models):
    """KR 210 R3100-2 axis 2 is limited to -140..-5 deg: no solution has q2 outside."""
    m = models["kuka_kr210_r3100_2"]
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(m.q_min, m.q_max)
        S = m.ik(m.fk(q))
        assert np.all(S[:, 1] <= m.q_max[1] + 1e-12) and np.all(S[:, 1] >= m.q_min[1] - 1e-12)


@pytest.mark.parametrize("name", ["abb_irb2400", "kuka_kr16_2", "fanuc_m20ia", "staubli_tx2_90"])
def test_ik_at_and_near_the_wrist_singularity(name, models):
    """q5 = 0 (wrist singular) and q5 = 1e-7: solutions still verify to 1e-9 and reach the pose;
    near the singularity no branch is lost compared with q5 = 1e-3."""
    m = models[name]
    q = m.q_home.copy()
    q[[0, 3, 5]] = [0.3, 0.5, 0.4]
    counts = {}
    for q5 in (0.0, 1e-7, 1e-3):
        q[4] = q5
        T = m.fk(q)
        S = m.ik(T)
        assert len(S) >= 1
        for s in S:
            assert np.abs(m.fk(s) - T).max() <= 1e-9
        counts[q5] = len(S)
    assert counts[1e-7] == counts[1e-3]


def test_model_pickles_for_process_pools(models):
    import pickle
    m = models["kuka_kr6_r700_sixx"]
    T = m.fk(m.q_home)
    m.ik(T)                                   # builds the (unpicklable) py-opw solver
    m2 = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(m2.ik(T), m.ik(T))
    np.testing.assert_array_equal(m2.capsules_world(m.q_home)[0], m.capsules_world(m.q_home)[0])


def test_rounded_target_still_solves(models):
    """A target frame written with 6 decimals (rotation orthonormal to ~1e-6 only) is solved."""
    m = models["abb_irb2400"]
    q = np.radians([20, 10, 5, 40, 30, 60])
    T = np.round(m.fk(q), 6)
    S = m.ik(T)
    assert len(S) >= 1 and np.abs(S - q).max(axis=1).min() < 1e-4
    for s in S:
        assert np.abs(m.fk(s) - T).max() < 2e-6


@pytest.mark.parametrize("name", ["abb_irb2400", "kuka_kr16_2", "fanuc_m20ia10l", "staubli_tx2_60"])
def test_ik_many_equals_single(name, placed_models):
    m = placed_models[name]
    rng = np.random.default_rng(11)
    Ts = m.fk_batch(rng.uniform(m.q_min, m.q_max, (6, 6)))
    far = np.eye(4)
    far[:3, 3] = [50.0, 0, 0]
    Ts = np.concatenate([Ts, far[None]])
    many = m.ik_many(Ts)
    assert len(many) == 7 and many[-1].shape == (0, 6)
    for T, S in zip(Ts, many):
        np.testing.assert_array_equal(S, m.ik(T))


def test_every_turn_fits_the_buffer(models):
    """Fanuc M-20iA: J3 range 458 deg, J4 400, J6 540: many turns per branch, none lost."""
    m = models["fanuc_m20ia"]
    q = np.radians([0, 10, -100, 170, 40, 250])
    S = m.ik(m.fk(q))
    assert np.abs(S - q).max(axis=1).min() < 1e-7
    assert len(S) > 16
