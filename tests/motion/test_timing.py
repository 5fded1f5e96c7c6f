"""Synchronized PTP (trapezoid, double-S) and TOPP-RA timing: limits, synchronization, bounds."""
import numpy as np
import pytest

from robocell.geometry.testing import ToyArm
from robocell.motion import (ptp_lower_bound, ptp_motion, ptp_time, ptp_times, sync_ptp_profile,
                             toppra_timing)


def _derivs(t, Q):
    dt = np.diff(t)
    V = np.diff(Q, axis=0) / dt[:, None]
    A = np.diff(V, axis=0) / dt[1:, None]
    return V, A


@pytest.mark.parametrize("scale", [0.01, 0.3, 2.5])
def test_sync_ptp_respects_limits_and_is_synchronized(scale):
    rng = np.random.default_rng(int(scale * 100))
    arm = ToyArm()
    for _ in range(20):
        q0 = rng.uniform(-1, 1, 6)
        q1 = q0 + rng.normal(size=6) * scale
        m = ptp_motion("toy", arm, [q0, q1])
        t = np.linspace(0, m.duration, 4001)
        Q = m.q_at_many(t)
        np.testing.assert_allclose(Q[0], q0)
        np.testing.assert_allclose(Q[-1], q1)
        # on the straight joint-space segment at all times (what was certified is what runs)
        s = (Q - q0) @ (q1 - q0) / ((q1 - q0) @ (q1 - q0))
        np.testing.assert_allclose(q0 + s[:, None] * (q1 - q0), Q, atol=1e-9)
        assert np.all(np.diff(s) >= -1e-12)
        V, A = _derivs(t, Q)
        assert np.all(np.abs(V) <= arm.qd_max * (1 + 1e-6) + 1e-9)
        assert np.all(np.abs(A) <= arm.qdd_max * (1 + 1e-2) + 1e-6)  # finite differences
        # synchronized: the limiting axis reaches its limit (time-optimal for the straight path)
        assert (np.abs(V).max(axis=0) / arm.qd_max).max() > 0.999 or \
               (np.abs(A).max(axis=0) / arm.qdd_max).max() > 0.98
        lb = ptp_lower_bound(arm.qd_max, arm.qdd_max, q0[None], q1[None])[0, 0]
        assert lb <= m.duration + 1e-12
        assert ptp_time(arm, q0, q1) == pytest.approx(m.duration)


def test_single_axis_ptp_equals_lower_bound():
    arm = ToyArm()
    for d in (0.01, 0.5, 3.0):
        q1 = np.zeros(6)
        q1[2] = d
        v, a = arm.qd_max[2], arm.qdd_max[2]
        expected = d / v + v / a if d >= v * v / a else 2 * np.sqrt(d / a)
        assert ptp_time(arm, np.zeros(6), q1) == pytest.approx(expected)


def test_jerk_limited_profile():
    qd, qdd, qddd = np.full(6, 2.0), np.full(6, 8.0), np.full(6, 40.0)
    for d in (0.05, 0.4, 3.0):
        dq = np.array([d, d / 2, 0, 0, 0, 0])
        p = sync_ptp_profile(dq, qd, qdd, qddd)
        trap = sync_ptp_profile(dq, qd, qdd)
        assert p.duration >= trap.duration - 1e-12
        t = np.linspace(0, p.duration, 20001)
        s = p(t)
        assert s[0] == 0 and s[-1] == 1
        x = s * d  # the fastest axis
        dt = t[1] - t[0]
        v = np.diff(x) / dt
        a = np.diff(v) / dt
        j = np.diff(a) / dt
        assert np.abs(v).max() <= 2.0 * (1 + 1e-6)
        assert np.abs(a).max() <= 8.0 * (1 + 1e-3)
        assert np.abs(j).max() <= 40.0 * (1 + 1e-2)


def test_zero_motion():
    arm = ToyArm()
    assert ptp_time(arm, np.ones(6), np.ones(6)) == 0.0


def test_lower_bound_matrix_vectorized():
    rng = np.random.default_rng(0)
    arm = ToyArm()
    C = rng.uniform(-2, 2, (30, 6))
    L = ptp_lower_bound(arm.qd_max, arm.qdd_max, C, C)
    for i in range(0, 30, 7):
        for j in range(30):
            per_axis = [ptp_time(_OneAxis(arm, k), C[i] * _e(k), C[j] * _e(k)) for k in range(6)]
            assert L[i, j] == pytest.approx(max(per_axis))
    np.testing.assert_allclose(L, L.T)


def _e(k):
    e = np.zeros(6)
    e[k] = 1
    return e


class _OneAxis:
    def __init__(self, arm, k):
        self.qd_max, self.qdd_max = arm.qd_max, arm.qdd_max


def test_toppra_respects_limits():
    arm = ToyArm()
    W = np.array([[0, 0, 0, 0, 0, 0], [0.8, 0.3, -0.2, 0.5, 0, 0], [1.2, 0.9, 0.1, 0.2, 0.4, 1.0]])
    traj, duration, path, ss = toppra_timing(W, arm.qd_max, arm.qdd_max)
    t = np.linspace(0, duration, 3001)
    Q = traj(t)
    np.testing.assert_allclose(Q[0], W[0], atol=1e-9)
    np.testing.assert_allclose(Q[-1], W[-1], atol=1e-6)
    V = traj(t, 1)
    A = traj(t, 2)
    assert np.all(np.abs(V) <= arm.qd_max * 1.01 + 1e-6)
    assert np.all(np.abs(A) <= arm.qdd_max * 1.05 + 1e-6)
    # faster than stopping at the via point
    assert duration < ptp_motion("toy", arm, W).duration


def test_ptp_times_vectorized_matches_ptp_time():
    arm = ToyArm("A")
    rng = np.random.default_rng(4)
    Q0 = rng.uniform(-1, 1, (20, 6))
    Q1 = rng.uniform(-1, 1, (20, 6)) * rng.uniform(0, 1, (20, 1))
    Q1[3] = Q0[3]                      # no axis moves
    Q1[5, :4] = Q0[5, :4]              # some axes stand
    Q1[7] = Q0[7] + 1e-4               # short: triangular profile
    for jerk in (None, np.full(6, 50.0)):
        expected = [ptp_time(arm, a, b, jerk=jerk) for a, b in zip(Q0, Q1)]
        np.testing.assert_allclose(ptp_times(arm, Q0, Q1, jerk=jerk), expected, rtol=1e-12,
                                   atol=1e-15)
    assert ptp_times(arm, Q0, Q1)[3] == 0.0
