"""Motion: a timed joint-space motion of one robot (the time -> configuration map every later
stage uses: zones, coordination, verification, viewer, export).

The geometric path is the polyline through `waypoints` (certified segment by segment), or, for
TOPP-RA timing, the cubic spline through them (certified through its chords with an inflated
clearance, see robocell.motion.planner). Times in s from the motion start, joint values in rad.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robocell.motion.timing import ScalarProfile, sync_ptp_profile


@dataclass(frozen=True, eq=False)
class Motion:
    """robot: name; waypoints (k, 6); times (k,) arrival time at each waypoint (times[0] = 0,
    times[-1] = duration); timing: "ptp" (synchronized PTP on every segment, stopping at each
    via point) or "toppra" (spline through the waypoints, no stops); method: "straight" or the
    planner name; certified: every segment passed the certified check; num_queries: distance
    queries spent planning and certifying this motion."""
    robot: str
    waypoints: np.ndarray
    times: np.ndarray
    duration: float
    timing: str = "ptp"
    method: str = "straight"
    certified: bool = True
    num_queries: int = 0
    profiles: tuple = field(default=(), repr=False)       # ptp: one ScalarProfile per segment
    trajectory: object = field(default=None, repr=False)  # toppra: callable t -> q
    chords: np.ndarray | None = field(default=None, repr=False)  # toppra: certified chord polyline
    chord_margin: float = 0.0   # m: bound on how far the executed spline is from its chords

    def segments(self):
        """Straight joint-space pieces (q_a, q_b) covering the EXECUTED path: the waypoint polyline
        (ptp), or the spline's certified chords (toppra). Any robot point on the executed path is
        within `chord_margin` (m) of the same point on the chords, so checks of these pieces must
        add chord_margin to the clearance (per moving robot)."""
        P = self.waypoints if self.chords is None else self.chords
        return [(P[k], P[k + 1]) for k in range(len(P) - 1)]

    @property
    def q_start(self) -> np.ndarray:
        return self.waypoints[0]

    @property
    def q_end(self) -> np.ndarray:
        return self.waypoints[-1]

    @property
    def num_segments(self) -> int:
        return len(self.waypoints) - 1

    def q_at(self, t: float) -> np.ndarray:
        """Configuration (6,) at time t (s), clamped to [0, duration]."""
        return self.q_at_many(np.array([t], float))[0]

    def q_at_many(self, t) -> np.ndarray:
        """Configurations (n, 6) at times t (n,)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        W = self.waypoints
        if self.trajectory is not None:
            Q = np.asarray(self.trajectory(t), float).reshape(len(t), -1)
            Q[t >= self.duration] = W[-1]
            Q[t <= 0] = W[0]
            return Q
        if len(W) == 1 or self.duration == 0:
            return np.repeat(W[:1], len(t), axis=0)
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(W) - 2)
        out = np.empty((len(t), W.shape[1]))
        for k in np.unique(i):
            m = i == k
            s = self.profiles[k](t[m] - self.times[k])
            out[m] = W[k] + s[:, None] * (W[k + 1] - W[k])
        return out

    def sample(self, dt: float = 0.01):
        """(t (n,), q (n, 6)) on a uniform grid of step <= dt (s), both ends included (dense enough
        for linear interpolation at the default 10 ms)."""
        n = max(int(np.ceil(self.duration / dt)), 1)
        t = np.linspace(0.0, self.duration, n + 1)
        # include the waypoint times so that stops at via points are represented exactly
        t = np.union1d(t, self.times)
        return t, self.q_at_many(t)


def ptp_motion(robot: str, model, waypoints, *, jerk=None, method="straight", certified=True,
               num_queries=0) -> Motion:
    """Motion through `waypoints` with a synchronized PTP on every segment (stop at via points)."""
    W = np.atleast_2d(np.asarray(waypoints, float))
    profiles = tuple(sync_ptp_profile(W[k + 1] - W[k], model.qd_max, model.qdd_max, jerk)
                     for k in range(len(W) - 1))
    times = np.concatenate([[0.0], np.cumsum([p.duration for p in profiles])])
    return Motion(robot, W, times, float(times[-1]), "ptp", method, certified, num_queries, profiles)


def static_motion(robot: str, q) -> Motion:
    """Zero-length motion (q0 == q1)."""
    W = np.asarray(q, float)[None]
    return Motion(robot, W, np.zeros(1), 0.0, "ptp", "straight", True, 0, (ScalarProfile((), 0.0),))
