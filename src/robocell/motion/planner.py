"""Collision-free point-to-point motions: straight if certified free, else OMPL, shortcut, certified.

plan_motion(world, robot, q0, q1):
1. both end configurations must keep the clearances (else NoPathError: no motion can start or end
   in collision);
2. the straight joint-space segment, if check_segment_env certifies it -> synchronized PTP;
3. otherwise OMPL RRTConnect (or PRM) in joint space within the joint limits: states are valid when
   they keep the clearances, and every tree edge is accepted only if the CERTIFIED segment check
   says free (a Python MotionValidator), so the raw path is certified edge by edge;
4. shortcutting (random pairs of waypoints, deterministic with the seed), each shortcut certified;
   then, with PTP timing, refine_ptp: via-point removals, slides (partial shortcuts) and moves that
   lower the PTP duration (the sum of the per-piece times: the robot stops at every via point),
   each new piece certified, bounded by a number of segment checks; every final piece is
   certified once more; with restarts=K, steps 3-4 run for seeds seed .. seed+K-1 and the path
   of the shortest PTP duration is kept;
5. timing: PTP on each segment (stop at via points; default), or on request TOPP-RA on a spline
   through the waypoints when that spline is certified too (its chords with the clearance inflated
   by the bound on the chord deviation); otherwise PTP.
Failure raises NoPathError naming the robot and both configurations.
"""
from __future__ import annotations

import numpy as np

from robocell.errors import NoPathError
from robocell.geometry.continuous import DEFAULT_TOL
from robocell.motion.motion import Motion, ptp_motion, static_motion
from robocell.motion.timing import ptp_times, toppra_timing

PLANNERS = ("rrtconnect", "prm")


def _fmt(q) -> str:
    return "[" + ", ".join(f"{x:.4f}" for x in np.asarray(q, float)) + "]"


class _Checker:
    """Counts queries; certified segment and state checks of one robot."""

    def __init__(self, world, robot, clearance, self_clearance, tol, data, avoid=(),
                 robot_clearance=None):
        self.world, self.robot = world, robot
        self.c = world.clearance_env if clearance is None else float(clearance)
        self.sc = float(self_clearance)
        self.tol = tol
        self.data = world.create_data() if data is None else data
        self.num_queries = 0
        # other robots standing still, as obstacles: [(robot name, configuration)]
        self.avoid = [(name, np.asarray(q, float)) for name, q in avoid]
        self.rc = world.clearance_robot if robot_clearance is None else float(robot_clearance)

    def state_ok(self, q) -> bool:
        self.num_queries += 1 + len(self.avoid)
        w, d = self.world, self.data
        return bool(w.self_distance(self.robot, q, d) >= self.sc
                    and w.env_distance(self.robot, q, d, upto=self.c + self.tol) >= self.c + self.tol
                    and all(w.pair_distance(self.robot, q, o, qo, d) >= self.rc + self.tol
                            for o, qo in self.avoid))

    def segment_ok(self, qa, qb, extra=0.0) -> bool:
        r = self.world.check_segment_env(self.robot, qa, qb, self.c + extra, self.data, tol=self.tol,
                                         self_clearance=self.sc + 2 * extra)
        self.num_queries += r.num_queries
        if not r.free:
            return False
        for o, qo in self.avoid:
            p = self.world.check_segment_pair(self.robot, qa, qb, o, qo, qo, self.rc + extra, self.data)
            self.num_queries += p.num_queries
            if not p.free:
                return False
        return True


def _ompl_plan(chk: _Checker, model, q0, q1, planner: str, time_limit: float, seed: int,
               max_range: float):
    """Thin wrapper over the OMPL Python bindings (v2, nanobind). Returns waypoints or None."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)  # OMPL rejects seed 0
    n = len(q0)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for k in range(n):
        bounds.setLow(k, float(model.q_min[k]))
        bounds.setHigh(k, float(model.q_max[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def to_np(state):
        return np.array([state[k] for k in range(n)])

    # the bindings require a Python bool from validity checkers
    ss.setStateValidityChecker(lambda state: bool(chk.state_ok(to_np(state))))
    si = ss.getSpaceInformation()

    class CertifiedMotionValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):
            return bool(chk.segment_ok(to_np(s1), to_np(s2)))

    validator = CertifiedMotionValidator(si)
    si.setMotionValidator(validator)
    start, goal = space.allocState(), space.allocState()
    for k in range(n):
        start[k] = float(q0[k])
        goal[k] = float(q1[k])
    ss.setStartAndGoalStates(start, goal)
    if planner == "rrtconnect":
        pl = og.RRTConnect(si)
        pl.setRange(float(max_range))
    else:
        pl = og.PRM(si)
    ss.setPlanner(pl)
    ss.setup()  # must precede any checkMotion call
    status = ss.solve(float(time_limit))
    if not ss.haveExactSolutionPath():
        return None, str(status)
    path = ss.getSolutionPath()
    W = np.array([to_np(path.getState(i)) for i in range(path.getStateCount())])
    W[0], W[-1] = q0, q1
    return W, str(status)


def shortcut(chk: _Checker, W: np.ndarray, rng: np.random.Generator, num_tries: int = 60) -> np.ndarray:
    """Remove waypoints where the direct segment is certified free: first greedily from the start
    (farthest reachable waypoint), then random pairs."""
    W = list(np.asarray(W, float))
    out = [W[0]]
    i = 0
    while i < len(W) - 1:
        j = len(W) - 1
        while j > i + 1 and not chk.segment_ok(W[i], W[j]):
            j -= 1
        out.append(W[j])
        i = j
    W = out
    for _ in range(num_tries):
        if len(W) <= 2:
            break
        i, j = sorted(rng.choice(len(W), 2, replace=False))
        if j - i < 2:
            continue
        if chk.segment_ok(W[i], W[j]):
            W = W[:i + 1] + W[j:]
    return np.array(W)


def refine_ptp(chk: _Checker, model, W: np.ndarray, rng: np.random.Generator, *, jerk=None,
               max_checks: int = 60, min_gain: float = 0.01) -> np.ndarray:
    """Time-aware refinement of a certified polyline for PTP timing (the robot stops at every via
    point, so the duration is the sum of the per-piece PTP times, not a function of the length).

    Local moves, each accepted only when every new piece is certified free (chk.segment_ok) and the
    total PTP time drops by more than `min_gain` (s):
    - remove a via point (its two neighbours joined directly);
    - slide a via point p (neighbours a, b) along one of its pieces toward a or b (1/4, 1/2, 3/4
      of the way): a partial shortcut from a (or b) to a point interpolated on the other piece;
    - move p toward its projection on the chord a-b (1/2, 1/4, 1/8 of the way);
    - step one joint of p by +-step, or p by `step` in 4 random directions from `rng` (rad, within
      the joint limits); the step halves after a round that finds no move.
    Partial shortcuts between two interpolated points (two new via points) are not tried: with a
    stop at every via point they were almost never faster (4 of ~870 such checks on the
    stud-welding-4r detours). Each round ranks all candidates by their time gain (cheap) and
    certifies them best first until one passes; a piece lying on an already certified piece is not
    re-checked (plan_motion's final certification checks every piece). The work is bounded by
    `max_checks` certified segment checks (cached: a rejected piece is never checked twice).
    Deterministic for the given rng. Returns the new waypoints (the ends unchanged)."""
    W = [np.asarray(w, float) for w in W]
    lo, hi = np.asarray(model.q_min, float), np.asarray(model.q_max, float)
    cache: dict = {}
    checks = 0

    def free(a, b):
        nonlocal checks
        key = (a.tobytes(), b.tobytes())
        if key not in cache:
            checks += 1
            cache[key] = cache[(key[1], key[0])] = chk.segment_ok(a, b)
        return cache[key]

    step = 0.2
    while len(W) > 2 and checks < max_checks and step >= 0.0125:
        P = np.array(W)
        times = ptp_times(model, P[:-1], P[1:], jerk=jerk)
        # candidates for via point k: (k, new via point or None, new pieces to certify)
        cands = []
        for k in range(1, len(W) - 1):
            a, p, b = W[k - 1], W[k], W[k + 1]
            cands.append((k, None, [(a, b)]))
            for f in (0.25, 0.5, 0.75):   # slides: one of the two new pieces lies on an old one
                q = p + f * (b - p)
                cands.append((k, q, [(a, q)]))
                q = p + f * (a - p)
                cands.append((k, q, [(q, b)]))
            u = b - a
            s = np.clip((p - a) @ u / (u @ u), 0.0, 1.0) if u @ u > 0 else 0.0
            m = a + s * u   # projection of p on the chord
            moves = [p + f * (m - p) for f in (0.5, 0.25, 0.125)]
            for j in range(len(p)):
                for sgn in (1.0, -1.0):
                    q = p.copy()
                    q[j] += sgn * step
                    moves.append(q)
            for _ in range(4):
                d = rng.normal(size=len(p))
                moves.append(p + step * d / np.linalg.norm(d))
            for q in moves:
                q = np.clip(q, lo, hi)
                cands.append((k, q, [(a, q), (q, b)]))
        # time gains of all candidates at once (a removal: the via point put onto its neighbour)
        K = np.array([c[0] for c in cands])
        Q = np.array([P[k - 1] if q is None else q for k, q, _ in cands])
        gain = (times[K - 1] + times[K] - ptp_times(model, P[K - 1], Q, jerk=jerk)
                - ptp_times(model, Q, P[K + 1], jerk=jerk))
        moved = False
        for c in np.argsort(-gain, kind="stable"):   # best first
            if gain[c] <= min_gain or checks >= max_checks:
                break
            k, q, pieces = cands[c]
            if all(free(a, b) for a, b in pieces):
                W = W[:k] + ([] if q is None else [q]) + W[k + 1:]
                moved = True
                break
        if not moved:
            step /= 2
    return np.array(W)


def _spline_certified(chk: _Checker, model, path, knots, target: float = 0.002):
    """Certify the spline path s -> q(s), s in [0,1], through its chords: with sample spacing h the
    chord deviates from the spline by at most h^2/8 max|q''| per joint, which moves any robot point
    at most extra = max_link radii @ dev; each chord is checked with the clearance + extra.
    Returns (chords (n+1, 6), extra) if certified, else None."""
    # q'' of a cubic spline is piecewise linear between its knots: the max |q''| is at a knot
    M = np.abs(np.asarray(path(np.asarray(knots, float), 2))).max(axis=0)
    radii = np.asarray(model.radii, float)
    lever = float((radii @ M).max())
    h = 1.0 if lever <= 0 else min(1.0, np.sqrt(8 * target / lever))
    n = int(np.ceil(1.0 / h))
    s = np.linspace(0, 1, n + 1)
    Q = np.asarray(path(s))
    dev = (1.0 / n) ** 2 / 8 * M
    extra = float((radii @ dev).max())
    # joint limits between samples: the deviation bound also bounds the overshoot of the chords
    if (Q - dev < model.q_min - 1e-9).any() or (Q + dev > model.q_max + 1e-9).any():
        return None
    if all(chk.segment_ok(Q[k], Q[k + 1], extra) for k in range(n)):
        return Q, extra
    return None


def plan_motion(world, robot: str, q0, q1, *, clearance: float | None = None,
                self_clearance: float = 0.0, timing: str = "ptp", planner: str = "rrtconnect",
                time_limit: float = 5.0, seed: int = 0, tol: float = DEFAULT_TOL, jerk=None,
                max_range: float = 0.5, data=None, avoid=(), robot_clearance: float | None = None,
                refine: bool = True, restarts: int = 1) -> Motion:
    """Collision-free, certified motion of `robot` from q0 to q1 (rad); see the module docstring.

    clearance: to the environment (m, default the station's); self_clearance between its links;
    timing: "ptp" (synchronized PTP on every segment, stopping at via points: the executed path
    is exactly the certified polyline) or "toppra"/"auto" (TOPP-RA on the spline through the
    waypoints when that spline is certified, else PTP; see Motion.segments/chord_margin for
    checks of the executed path against other robots); planner: "rrtconnect" or "prm"; time_limit: OMPL planning time (s); seed: OMPL and
    shortcut randomness; max_range: RRT step (rad); jerk: per-axis jerk limits for PTP (rad/s^3);
    avoid: other robots standing still during the motion, [(robot name, configuration)], kept at
    `robot_clearance` (default the station's robot-robot clearance) like obstacles;
    refine: with "ptp" timing, shorten the planned duration after the shortcut (refine_ptp);
    restarts: when the straight motion is not free, plan that many times (seeds seed, seed + 1,
    ...: OMPL's random trees find detours of quite different durations) and keep the path of the
    shortest PTP duration; a restart that finds no path or fails the certificate is skipped.
    """
    if planner not in PLANNERS:
        raise ValueError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    if timing not in ("auto", "ptp", "toppra"):
        raise ValueError(f"unknown timing {timing!r}; choose one of auto, ptp, toppra")
    model = world.models[robot]
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    chk = _Checker(world, robot, clearance, self_clearance, tol, data, avoid, robot_clearance)
    where = f"robot {robot} from q0={_fmt(q0)} to q1={_fmt(q1)} rad"
    for name, q in (("q0", q0), ("q1", q1)):
        if (q < model.q_min - 1e-9).any() or (q > model.q_max + 1e-9).any():
            raise NoPathError(f"no motion for {where}: {name} is outside the joint limits")
        d_env = world.env_distance(robot, q, chk.data)
        d_self = world.self_distance(robot, q, chk.data)
        if d_env < chk.c or d_self < chk.sc:
            raise NoPathError(f"no motion for {where}: {name} violates the clearance (environment "
                              f"{d_env:.4f} m < {chk.c} m or self {d_self:.4f} m < {chk.sc} m)")
        for o, qo in chk.avoid:
            d = world.pair_distance(robot, q, o, qo, chk.data)
            if d < chk.rc:
                raise NoPathError(f"no motion for {where}: {name} is {d:.4f} m from robot {o} "
                                  f"standing still (required {chk.rc} m)")
    if np.array_equal(q0, q1):
        return static_motion(robot, q0)
    if chk.segment_ok(q0, q1):
        return ptp_motion(robot, model, [q0, q1], jerk=jerk, num_queries=chk.num_queries)
    best, status, found = None, "", False
    for s in range(int(seed), int(seed) + max(1, int(restarts))):
        W, status = _ompl_plan(chk, model, q0, q1, planner, time_limit, s, max_range)
        if W is None:
            if not found:
                break      # no path at all: restarts are for shorter paths, not for finding one
            continue
        found = True
        rng = np.random.default_rng(s)
        W = shortcut(chk, W, rng)
        candidates = [W]
        if refine and timing == "ptp":
            candidates.insert(0, refine_ptp(chk, model, W, rng, jerk=jerk))
        for W in candidates:   # final certificate (the shortcut path if the refined one fails it)
            if all(chk.segment_ok(W[k], W[k + 1]) for k in range(len(W) - 1)):
                break
        else:
            continue
        # the fastest of the restarts (PTP time: the robot stops at every via point)
        t = float(ptp_times(model, W[:-1], W[1:], jerk=jerk).sum())
        if best is None or t < best[0] - 1e-9:
            best = (t, W)
    if not found:
        raise NoPathError(f"no collision-free motion found for {where} by {planner} within "
                          f"{time_limit} s (OMPL: {status}); raise time_limit or check the cell")
    if best is None:
        raise NoPathError(f"planned path for {where} failed its final certification")
    W = best[1]
    if timing in ("auto", "toppra") and len(W) > 2:
        try:
            traj, duration, path, ss = toppra_timing(W, model.qd_max, model.qdd_max)
            cert = _spline_certified(chk, model, path, ss)
            if cert is not None:
                times = np.interp(ss, traj._ss, traj._ts)
                times[-1] = duration
                return Motion(robot, W, times, duration, "toppra", planner, True, chk.num_queries,
                              (), traj, cert[0], cert[1])
        except RuntimeError:
            pass
    return ptp_motion(robot, model, W, jerk=jerk, method=planner, num_queries=chk.num_queries)
