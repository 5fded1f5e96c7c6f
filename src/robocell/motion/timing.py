"""Controller-like timing of joint-space motions.

Synchronized PTP (as a robot controller executes a joint move such as ABB MoveAbsJ / KUKA PTP):
every axis starts and stops at the same time and the joints move on the STRAIGHT joint-space
segment q(s) = q0 + s (q1 - q0), so the path that was certified is the path executed. The common
path parameter s(t) follows a rest-to-rest trapezoidal velocity profile (or a 7-phase double-S
profile when a jerk limit is given) whose limits are the tightest of the axes scaled to s:
    s_dot <= min_k qd_max_k / |dq_k|,  s_ddot <= min_k qdd_max_k / |dq_k|,  (jerk likewise).
Units: s, rad, rad/s, rad/s^2, rad/s^3.

`ptp_lower_bound` is the per-axis time-optimal bound max_k T_k (each axis alone, trapezoid). It is
a lower bound on the duration of ANY motion between the two configurations (planned or not), and
cheap enough to vectorize over all pairs of a motion-time matrix.

`toppra_timing` parameterizes a multi-waypoint path (cubic spline through the waypoints) with
TOPP-RA under joint velocity and acceleration limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScalarProfile:
    """Rest-to-rest profile of a scalar s from 0 to 1: phases of constant jerk.

    phases: tuple of (duration, jerk, t0, s0, v0, a0) with the state at the phase start.
    """
    phases: tuple
    duration: float

    @staticmethod
    def from_phases(spec) -> "ScalarProfile":
        """spec: [(duration, jerk, acceleration at phase start)]; integrated from rest."""
        t = s = v = 0.0
        out = []
        for dur, j, a in spec:
            if dur <= 0:
                continue
            out.append((dur, j, t, s, v, a))
            s += v * dur + a * dur ** 2 / 2 + j * dur ** 3 / 6
            v += a * dur + j * dur ** 2 / 2
            t += dur
        return ScalarProfile(tuple(out), t)

    def __call__(self, t):
        """s at time(s) t (clipped to [0, duration]); exact 0 at t<=0 and 1 at t>=duration."""
        t = np.asarray(t, float)
        out = np.ones_like(t)
        if not self.phases:
            return out
        out = np.where(t <= 0, 0.0, out)
        for dur, j, t0, s0, v0, a0 in self.phases:
            m = (t > t0) & (t <= t0 + dur)
            if m.any():
                x = t[m] - t0
                out[m] = s0 + v0 * x + a0 * x * x / 2 + j * x ** 3 / 6
        out = np.where(t >= self.duration, 1.0, out)
        return np.clip(out, 0.0, 1.0)


def _trapezoid(V: float, A: float) -> ScalarProfile:
    """Rest-to-rest s: 0 -> 1 with |s_dot| <= V, |s_ddot| <= A."""
    if V * V / A >= 1.0:  # triangular: never reaches V
        ta = math.sqrt(1.0 / A)
        return ScalarProfile.from_phases([(ta, 0.0, A), (ta, 0.0, -A)])
    ta = V / A
    tv = 1.0 / V - ta
    return ScalarProfile.from_phases([(ta, 0.0, A), (tv, 0.0, 0.0), (ta, 0.0, -A)])


def _double_s(V: float, A: float, J: float) -> ScalarProfile:
    """Rest-to-rest s: 0 -> 1 with velocity, acceleration and jerk limits (7 phases)."""

    def accel_phase(vp):
        if vp * J >= A * A:
            tj = A / J
            return tj, tj + vp / A
        tj = math.sqrt(vp / J)
        return tj, 2 * tj

    tj, ta = accel_phase(V)
    vp = V
    if vp * ta > 1.0:  # no cruise at V: find the peak velocity reaching exactly s = 1
        lo, hi = 0.0, V
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            _, ta_m = accel_phase(mid)
            if mid * ta_m > 1.0:
                hi = mid
            else:
                lo = mid
        vp = lo
        tj, ta = accel_phase(vp)
    ap = J * tj
    tv = max(1.0 / vp - ta, 0.0)
    spec = [(tj, J, 0.0), (ta - 2 * tj, 0.0, ap), (tj, -J, ap), (tv, 0.0, 0.0),
            (tj, -J, 0.0), (ta - 2 * tj, 0.0, -ap), (tj, J, -ap)]
    return ScalarProfile.from_phases(spec)


def sync_ptp_profile(dq, qd_max, qdd_max, qddd_max=None) -> ScalarProfile:
    """Synchronized PTP profile for the joint displacement dq (rad); see the module docstring."""
    d = np.abs(np.asarray(dq, float))
    if not (d > 0).any():
        return ScalarProfile((), 0.0)
    moving = d > 0
    V = float(np.min(np.asarray(qd_max, float)[moving] / d[moving]))
    A = float(np.min(np.asarray(qdd_max, float)[moving] / d[moving]))
    if qddd_max is None:
        return _trapezoid(V, A)
    J = float(np.min(np.asarray(qddd_max, float)[moving] / d[moving]))
    return _double_s(V, A, J)


def ptp_time(model, q0, q1, *, jerk=None) -> float:
    """Duration (s) of the synchronized PTP motion q0 -> q1 of `model` (qd_max, qdd_max limits;
    `jerk`: optional per-axis jerk limits, rad/s^3)."""
    return sync_ptp_profile(np.asarray(q1, float) - np.asarray(q0, float), model.qd_max,
                            model.qdd_max, jerk).duration


def ptp_times(model, Q0, Q1, *, jerk=None) -> np.ndarray:
    """Durations (s) of the synchronized PTP motions Q0[i] -> Q1[i] (rows of (n, 6) arrays) of
    `model`: ptp_time for many pairs at once (vectorized without a jerk limit)."""
    D = np.abs(np.atleast_2d(np.asarray(Q1, float)) - np.atleast_2d(np.asarray(Q0, float)))
    if jerk is not None:
        return np.array([sync_ptp_profile(d, model.qd_max, model.qdd_max, jerk).duration
                         for d in D])
    with np.errstate(divide="ignore", invalid="ignore"):
        V = np.min(np.asarray(model.qd_max, float) / D, axis=1)    # inf where the axis stands
        A = np.min(np.asarray(model.qdd_max, float) / D, axis=1)
        t = np.where(V * V / A >= 1.0, 2.0 * np.sqrt(1.0 / A), 1.0 / V + V / A)
    return np.where(np.isinf(V), 0.0, t)   # no axis moves


def ptp_lower_bound(qd_max, qdd_max, Q0, Q1) -> np.ndarray:
    """Per-axis time-optimal lower bound max_k T_k (s) for every pair of rows of Q0 (n,6) x Q1
    (m,6) -> (n, m): T_k = d/v + v/a if d >= v^2/a else 2 sqrt(d/a). A lower bound on the duration
    of ANY motion between the two configurations."""
    Q0 = np.atleast_2d(np.asarray(Q0, float))
    Q1 = np.atleast_2d(np.asarray(Q1, float))
    v = np.asarray(qd_max, float)
    a = np.asarray(qdd_max, float)
    out = np.zeros((len(Q0), len(Q1)))
    for k in range(Q0.shape[1]):  # one axis at a time keeps memory at (n, m)
        d = np.abs(Q0[:, None, k] - Q1[None, :, k])
        full = d >= v[k] * v[k] / a[k]
        t = np.where(full, d / v[k] + v[k] / a[k], 2.0 * np.sqrt(d / a[k]))
        np.maximum(out, t, out=out)
    return out


def toppra_timing(waypoints, qd_max, qdd_max, *, gridpoints: int = 200):
    """TOPP-RA time parameterization of the cubic spline (clamped: zero end velocities) through
    `waypoints` (k, n), path parameter = normalized cumulative joint distance.

    Returns (trajectory callable t -> q, duration, path callable s -> q, knots s_i). Raises
    RuntimeError if TOPP-RA fails."""
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ta.setup_logging("WARNING")
    W = np.asarray(waypoints, float)
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    ss = np.concatenate([[0.0], np.cumsum(seg)])
    ss = ss / ss[-1]
    path = ta.SplineInterpolator(ss, W, bc_type="clamped")
    v = np.asarray(qd_max, float)
    a = np.asarray(qdd_max, float)
    cons = [constraint.JointVelocityConstraint(np.column_stack([-v, v])),
            constraint.JointAccelerationConstraint(np.column_stack([-a, a]))]
    inst = algo.TOPPRA(cons, path, parametrizer="ParametrizeConstAccel",
                       gridpoints=np.linspace(0, 1, gridpoints + 1))
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise RuntimeError("TOPP-RA found no parameterization")
    return traj, float(traj.duration), path, ss
