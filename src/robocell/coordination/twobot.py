"""Exact two-robot coordination on the coordination diagram (thesis Fig. 2.6b, Paper B).

Diagram: x = time along robot a's path at full speed (via-points at X_i = d_0 + ... + d_{i-1}),
y = the same for robot b. A zone is the *open* rectangle (X[a_first], X[a_last+1]) x
(Y[b_first], Y[b_last+1]); a schedule is a monotone path from (0, 0) to (X_n, Y_m) made of
diagonal pieces (both move), vertical pieces only on lines x = X_i (a waits at via-point i) and
horizontal pieces only on lines y = Y_j; its duration is the elapsed time. A fixed order of a zone
is a larger open rectangle: "a first" forbids {x < X[a_last+1], y > Y[b_first]}.

In an earliest-start schedule every wait ends when the other robot completes a segment, so after
each wait both robots are at via-points at the same instant: a grid point (i, j). The DP visits grid
points in lexicographic order; from (i, j) the path runs diagonally (no wait) to a crossing of a
via-point line of one robot, which then waits until the other robot reaches its next via-point, or
takes a unit wait step along a grid line. dist[i, j] = earliest time both stand at (i, j).
O(n^2 (n + m) k) for k rectangles, compiled with numba.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.result import SolveResult, Status

EPS = 1e-9
BIG = 1e18


@njit(cache=True)
def _diag_block(x0, y0, F):
    """Largest tau such that the open diagonal piece from (x0, y0) of length tau meets no rectangle."""
    best = BIG
    for k in range(F.shape[0]):
        lo = max(F[k, 0] - x0, F[k, 2] - y0)
        hi = min(F[k, 1] - x0, F[k, 3] - y0)
        lo0 = max(lo, 0.0)
        if hi - lo0 > EPS and lo0 < best:
            best = lo0
    return best


@njit(cache=True)
def pair_dp(X, Y, R):
    """DP over grid points. X (n+1,), Y (m+1,) cumulative times; R (k, 4) int open rectangles in
    via-point indices (i0, i1, j0, j1): x in (X[i0], X[i1]), y in (Y[j0], Y[j1]); -1 and n+1 / m+1
    stand for -inf / +inf. Returns dist (n+1, m+1) (earliest time both stand at (i, j)) and the
    predecessor grid point (pi, pj) of each."""
    n = X.shape[0] - 1
    m = Y.shape[0] - 1
    k = R.shape[0]
    F = np.empty((k, 4))
    # vblock[i, j]: a standing at via-point i is forbidden while b is strictly inside segment j
    # hblock[i, j]: b standing at via-point j is forbidden while a is strictly inside segment i
    vblock = np.zeros((n + 1, m), dtype=np.bool_)
    hblock = np.zeros((n, m + 1), dtype=np.bool_)
    for r in range(k):
        i0, i1, j0, j1 = R[r, 0], R[r, 1], R[r, 2], R[r, 3]
        F[r, 0] = X[i0] if i0 >= 0 else -BIG
        F[r, 1] = X[i1] if i1 <= n else BIG
        F[r, 2] = Y[j0] if j0 >= 0 else -BIG
        F[r, 3] = Y[j1] if j1 <= m else BIG
        for i in range(max(i0 + 1, 0), min(i1, n + 1)):
            for j in range(max(j0, 0), min(j1, m)):
                vblock[i, j] = True
        for i in range(max(i0, 0), min(i1, n)):
            for j in range(max(j0 + 1, 0), min(j1, m + 1)):
                hblock[i, j] = True
    dist = np.full((n + 1, m + 1), np.inf)
    pi = np.full((n + 1, m + 1), -1, dtype=np.int64)
    pj = np.full((n + 1, m + 1), -1, dtype=np.int64)
    dist[0, 0] = 0.0
    for i in range(n + 1):
        for j in range(m + 1):
            t = dist[i, j]
            if t == np.inf:
                continue
            x0 = X[i]
            y0 = Y[j]
            # unit wait steps along grid lines
            if j < m and not vblock[i, j]:
                c = t + Y[j + 1] - y0
                if c < dist[i, j + 1] - EPS:
                    dist[i, j + 1] = c
                    pi[i, j + 1] = i
                    pj[i, j + 1] = j
            if i < n and not hblock[i, j]:
                c = t + X[i + 1] - x0
                if c < dist[i + 1, j] - EPS:
                    dist[i + 1, j] = c
                    pi[i + 1, j] = i
                    pj[i + 1, j] = j
            if i == n or j == m:
                continue
            tau_max = min(_diag_block(x0, y0, F), X[n] - x0, Y[m] - y0)
            # a stops at via-point i2 (b keeps running to its next via-point j2)
            j2 = j
            for i2 in range(i + 1, n + 1):
                tau = X[i2] - x0
                if tau > tau_max + EPS:
                    break
                y = y0 + tau
                while j2 < m and Y[j2] < y - EPS:
                    j2 += 1
                if Y[j2] < y - EPS:
                    break
                if Y[j2] - y > EPS and vblock[i2, j2 - 1]:
                    continue
                c = t + Y[j2] - y0
                if c < dist[i2, j2] - EPS:
                    dist[i2, j2] = c
                    pi[i2, j2] = i
                    pj[i2, j2] = j
            # b stops at via-point j2 (a keeps running to its next via-point i2)
            i2 = i
            for j2 in range(j + 1, m + 1):
                tau = Y[j2] - y0
                if tau > tau_max + EPS:
                    break
                x = x0 + tau
                while i2 < n and X[i2] < x - EPS:
                    i2 += 1
                if X[i2] < x - EPS:
                    break
                if X[i2] - x > EPS and hblock[i2 - 1, j2]:
                    continue
                c = t + X[i2] - x0
                if c < dist[i2, j2] - EPS:
                    dist[i2, j2] = c
                    pi[i2, j2] = i
                    pj[i2, j2] = j
    return dist, pi, pj


@njit(cache=True)
def path_sides(X, Y, I, J, dist, pi, pj, Z):
    """Order of every zone Z[k] = (af, al, bf, bl) along the DP's optimal path: +1 a first, -1 b first.
    dist/pi/pj live on the compressed grid I x J (original via-point indices); on each transition
    both robots run their segments back to back from the grid point."""
    n = X.shape[0] - 1
    m = Y.shape[0] - 1
    sa = np.zeros(n)
    sb = np.zeros(m)
    i = I.shape[0] - 1
    j = J.shape[0] - 1
    while i > 0 or j > 0:
        i0 = pi[i, j]
        j0 = pj[i, j]
        t = dist[i0, j0]
        for k in range(I[i0], I[i]):
            sa[k] = t + X[k] - X[I[i0]]
        for k in range(J[j0], J[j]):
            sb[k] = t + Y[k] - Y[J[j0]]
        i = i0
        j = j0
    out = np.empty(Z.shape[0], dtype=np.int64)
    for k in range(Z.shape[0]):
        a_end = sa[Z[k, 1]] + X[Z[k, 1] + 1] - X[Z[k, 1]]
        out[k] = 1 if a_end <= sb[Z[k, 2]] + 1e-7 else -1
    return out


def compress(X, Y, R):
    """Restrict the diagram to the via-points where an earliest-start schedule can wait or end a
    wait: every rectangle boundary plus both ends (a robot waits only before the first segment of
    a zone it enters second, and that wait ends when the other leaves the zone). Returns
    (Xc, Yc, Rc, I, J) with I, J the kept original indices."""
    n, m = len(X) - 1, len(Y) - 1
    I = np.unique(np.concatenate(([0, n], R[:, 0], R[:, 1])))
    I = I[(I >= 0) & (I <= n)]
    J = np.unique(np.concatenate(([0, m], R[:, 2], R[:, 3])))
    J = J[(J >= 0) & (J <= m)]
    Rc = np.empty_like(R)
    for col, (idx, top) in enumerate(((I, n), (I, n), (J, m), (J, m))):
        v = R[:, col]
        c = np.searchsorted(idx, v)
        c = np.where(v < 0, -1, np.where(v > top, len(idx), c))
        Rc[:, col] = c
    return X[I], Y[J], Rc, I, J


def solve_diagram(X, Y, R):
    """Compressed DP: (makespan, dist, pi, pj, I, J)."""
    Xc, Yc, Rc, I, J = compress(X, Y, R)
    dist, pi, pj = pair_dp(Xc, Yc, Rc)
    return float(dist[-1, -1]), dist, pi, pj, I, J


def pair_rectangles(X, Y, zones, fixed=None):
    """Index rectangles for zones given as (a_first, a_last, b_first, b_last) rows;
    fixed[k] = +1 (a first), -1 (b first) or 0 (free). A fixed order enlarges the rectangle:
    "a first" forbids b inside b_first.. while a has not finished a_last, i.e.
    x < X[a_last+1], y > Y[b_first]."""
    n, m = len(X) - 1, len(Y) - 1
    Zt = np.asarray(zones, dtype=np.int64).reshape(-1, 4)
    R = np.empty_like(Zt)
    R[:, 0], R[:, 1], R[:, 2], R[:, 3] = Zt[:, 0], Zt[:, 1] + 1, Zt[:, 2], Zt[:, 3] + 1
    if fixed is not None:
        f = np.asarray(fixed)
        a = f > 0
        R[a, 0], R[a, 3] = -1, m + 1
        b = f < 0
        R[b, 1], R[b, 2] = n + 1, -1
    return R


def pair_makespan(da, db, zones, fixed=None) -> float:
    """Optimal makespan of two robots (durations da, db) with zones [(af, al, bf, bl), ...]."""
    X = np.concatenate(([0.0], np.cumsum(da)))
    Y = np.concatenate(([0.0], np.cumsum(db)))
    if not zones:
        return float(max(X[-1], Y[-1]))
    return solve_diagram(X, Y, pair_rectangles(X, Y, zones, fixed))[0]


def _path_starts(X, Y, I, J, dist, pi, pj):
    """Start times of both robots' segments along the DP path (compressed grid I x J): on each
    transition both robots run their segments back to back from the grid point's time."""
    n, m = len(X) - 1, len(Y) - 1
    sa, sb = [0.0] * n, [0.0] * m
    i, j = len(I) - 1, len(J) - 1
    while i > 0 or j > 0:
        i0, j0 = int(pi[i, j]), int(pj[i, j])
        t = float(dist[i0, j0])
        for k in range(I[i0], I[i]):
            sa[k] = t + X[k] - X[I[i0]]
        for k in range(J[j0], J[j]):
            sb[k] = t + Y[k] - Y[J[j0]]
        i, j = i0, j0
    return sa, sb


def solve_pair(problem, *, time_limit: float = 10.0, seed: int = 0, **_) -> SolveResult:
    """Exact solver for problems with exactly two robots (method "pair")."""
    from .problem import earliest_starts, makespan, orders_of, solution_dict

    t0 = time.perf_counter()
    if problem.num_robots != 2:
        raise ValueError(f"method 'pair' needs exactly 2 robots, got {problem.num_robots}")
    A, B = problem.robots
    da, db = problem.durations
    zones = [(z.a_first, z.a_last, z.b_first, z.b_last) if z.a == A else
             (z.b_first, z.b_last, z.a_first, z.a_last) for z in problem.zones]
    fixed = [f if z.a == A else -f for f, z in zip(problem.fixed_orders(), problem.zones)]
    X = np.concatenate(([0.0], np.cumsum(da)))
    Y = np.concatenate(([0.0], np.cumsum(db)))
    value, dist, pi, pj, I, J = solve_diagram(X, Y, pair_rectangles(X, Y, zones, fixed))
    if not np.isfinite(value):  # fixed orders that deadlock
        return SolveResult("coordination", Status.INFEASIBLE, None, None, time.perf_counter() - t0,
                           {}, "pair", None, {})
    sa, sb = _path_starts(X, Y, I, J, dist, pi, pj)
    path = {A: sa, B: sb}
    # the path's orders, then the canonical earliest-start schedule for them
    orders = orders_of(problem, path)
    starts = earliest_starts(problem, [first == z.a for (_, first), z in zip(orders, problem.zones)])
    obj = makespan(problem, starts)
    assert abs(obj - value) <= 1e-6 * max(1.0, value), (obj, value)
    return SolveResult("coordination", Status.OPTIMAL, obj, obj, time.perf_counter() - t0,
                       solution_dict(problem, starts), "pair", None, {"dp_value": value})
