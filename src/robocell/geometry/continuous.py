"""Certified continuous collision checks by adaptive subdivision (thesis section 2.4.2, Fig. 2.7).

A segment is the straight joint-space motion q(s) = q0 + s (q1 - q0), s in [0, 1]. The robot model's
`motion_bound(q0, q1)[l]` bounds how far ANY point of link l moves over the whole segment, so over
a parameter interval of length |s - s0| it moves at most sigma_l |s - s0| (sigma_l = that bound).
One distance query at s0 with per-link distances d_l(s0) therefore certifies the interval

    |s - s0| <= min_l (d_l(s0) - clearance) / sigma_l                       (one robot)

and, for two robots on their segments and ALL relative timings (the rectangle of the coordination
diagram), the diamond  sigma_a,i |s_a - s_a0| + sigma_b,j |s_b - s_b0| <= d_ij(s_a0, s_b0) - c
for every capsule pair (i, j) (Fig. 2.7b). The checks subdivide until everything is covered, or
stop with a witness where the margin d - clearance drops below `tol`. One robot: the two ends
first, then always the widest uncovered gap (collisions are wide regions and are found within a
few queries); two robots: best-first on the rectangles' lower bounds.

Guarantee (tested on thousands of random and grazing cases against dense sampling):
- free=True  => distance >= clearance at every s (every (s_a, s_b)) -- never a false certificate;
- free=False => the witness has distance < clearance + tol (an actual violation when margin <= 0).
The work is bounded: every query covers at least tol / sigma of the parameter range.
Units: m, and s dimensionless.
"""
from __future__ import annotations

import heapq
import math

import numpy as np

from robocell.geometry.capsules import capsule_pair_distances, pair_margin_bound
from robocell.geometry.world import CheckResult, CollisionWorld, PairCheckResult

DEFAULT_TOL = 1e-3  # m


def _safe_ratio(margin: np.ndarray, sigma: np.ndarray) -> float:
    """min over items of margin / sigma, with sigma == 0 meaning "never moves" (ratio +inf)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(sigma > 0, margin / np.where(sigma > 0, sigma, 1.0), np.inf)
    return float(r.min(initial=np.inf))


def check_segment_env(world: CollisionWorld, robot: str, q0, q1, clearance: float | None = None,
                      data=None, *, tol: float = DEFAULT_TOL, self_collision: bool = True,
                      self_clearance: float = 0.0, max_queries: int = 100_000) -> CheckResult:
    """Certify the straight motion q0 -> q1 of `robot` against the environment (clearance, m,
    default the station's robot-environment clearance) and, if `self_collision`, between its
    non-adjacent links (self_clearance, m). See the module docstring for the guarantee."""
    c = world.clearance_env if clearance is None else float(clearance)
    if c < 0 or self_clearance < 0:
        raise ValueError(f"clearance must be >= 0 m (got {c}, self {self_clearance})")
    rg = world._robots[robot]
    d = world._data(data)
    rdata = d.robot_data[robot]
    q0 = np.asarray(q0, float)
    dq = np.asarray(q1, float) - q0
    sig_cap = np.asarray(rg.model.motion_bound(q0, q0 + dq), float)[rg.cap_link]
    use_self = self_collision and len(rg.self_i) > 0
    sig_self = sig_cap[rg.self_i] + sig_cap[rg.self_j] if use_self else np.empty(0)
    queries = 0
    best_margin = np.inf

    def evaluate(s: float, half: float):
        """(min margin, certified radius in s) of a query at s; exact up to what covers `half`."""
        nonlocal queries
        queries += 1
        q = q0 + s * dq
        ends = world._ends(rg, q, rdata)
        env = world._env_cap_lb(rg, q, rdata, d, cap=c + sig_cap * half + tol, stop_below=c, ends=ends)
        margins = [env - c]
        sigmas = [sig_cap]
        if use_self:
            a, b = ends
            ds = capsule_pair_distances(a, b, rg.cap_radius, a, b, rg.cap_radius, rg.self_i, rg.self_j)
            margins.append(ds - self_clearance)
            sigmas.append(sig_self)
        m = np.concatenate(margins)
        return float(m.min(initial=np.inf)), _safe_ratio(m, np.concatenate(sigmas))

    # ends first: they are the configurations most likely to be near obstacles (task poses)
    gaps = []
    m0, r0 = evaluate(0.0, 1.0)
    if m0 < tol:
        return CheckResult(False, 0.0, queries, m0)
    m1, r1 = evaluate(1.0, 1.0)
    if m1 < tol:
        return CheckResult(False, 1.0, queries, m1)
    best_margin = min(m0, m1)
    if r0 + r1 < 1.0:
        heapq.heappush(gaps, (-(1.0 - r1 - r0), r0, 1.0 - r1))
    # widest uncovered gap first: collisions (usually wide regions) are found with few queries
    while gaps:
        _, a, b = heapq.heappop(gaps)
        s = 0.5 * (a + b)
        half = 0.5 * (b - a)
        m, rho = evaluate(s, half)
        best_margin = min(best_margin, m)
        if m < tol:
            return CheckResult(False, s, queries, m)
        if rho >= half:
            continue
        if queries >= max_queries:
            return CheckResult(False, s, queries, m)
        heapq.heappush(gaps, (-(b - s - rho), s + rho, b))
        heapq.heappush(gaps, (-(s - rho - a), a, s - rho))
    return CheckResult(True, None, queries, best_margin)


def check_segment_pair(world: CollisionWorld, robot_a: str, qa0, qa1, robot_b: str, qb0, qb1,
                       clearance: float | None = None, data=None, *, tol: float = DEFAULT_TOL,
                       max_queries: int = 200_000) -> PairCheckResult:
    """Certify two robots' straight segments against each other for all relative timings.

    Best-first subdivision of the rectangle [0,1]^2 of (s_a, s_b): the rectangle with the lowest
    lower bound on the distance is refined first, so collisions are found early. clearance (m)
    defaults to the station's robot-robot clearance."""
    c = world.clearance_robot if clearance is None else float(clearance)
    if c < 0:
        raise ValueError(f"clearance must be >= 0 m (got {c})")
    ga, gb = world._robots[robot_a], world._robots[robot_b]
    d = world._data(data)
    qa0 = np.asarray(qa0, float); dqa = np.asarray(qa1, float) - qa0
    qb0 = np.asarray(qb0, float); dqb = np.asarray(qb1, float) - qb0
    sa_cap = np.asarray(ga.model.motion_bound(qa0, qa0 + dqa), float)[ga.cap_link]
    sb_cap = np.asarray(gb.model.motion_bound(qb0, qb0 + dqb), float)[gb.cap_link]
    sa_max, sb_max = float(sa_cap.max(initial=0)), float(sb_cap.max(initial=0))
    cache_a: dict = {}
    cache_b: dict = {}

    def ends(cache, g, q0, dq, s):
        e = cache.get(s)
        if e is None:
            e = world._ends(g, q0 + s * dq, d.robot_data[g.name])
            cache[s] = e
        return e

    queries = 0
    best_margin = np.inf
    heap = [(-np.inf, 0.5, 0.5, 0.5, 0.5)]
    while heap:
        _, sa, sb, ha, hb = heapq.heappop(heap)
        a0, a1 = ends(cache_a, ga, qa0, dqa, sa)
        b0, b1 = ends(cache_b, gb, qb0, dqb, sb)
        m, lb = pair_margin_bound(a0, a1, ga.cap_radius, b0, b1, gb.cap_radius, c, sa_cap, sb_cap,
                                  ha, hb)
        queries += 1
        best_margin = min(best_margin, m)
        if m < tol:
            return PairCheckResult(False, (sa, sb), queries, m)
        if lb >= 0.0:
            continue
        if queries >= max_queries:
            return PairCheckResult(False, (sa, sb), queries, m)
        if sa_max * ha >= sb_max * hb:
            h = 0.5 * ha
            heapq.heappush(heap, (lb, sa - h, sb, h, hb))
            heapq.heappush(heap, (lb, sa + h, sb, h, hb))
        else:
            h = 0.5 * hb
            heapq.heappush(heap, (lb, sa, sb - h, ha, h))
            heapq.heappush(heap, (lb, sa, sb + h, ha, h))
    return PairCheckResult(True, None, queries, best_margin)


def uniform_sample_count(sigma_max: float, tol: float = DEFAULT_TOL) -> int:
    """Samples uniform sampling needs on one segment for the same guarantee as check_segment_env:
    spacing h with sigma_max * h / 2 <= tol."""
    return int(math.ceil(sigma_max / (2 * tol))) + 1


def uniform_grid_count(sigma_a: float, sigma_b: float, tol: float = DEFAULT_TOL) -> int:
    """Grid points uniform sampling needs on the rectangle of two segments for the guarantee of
    check_segment_pair: spacings h_a, h_b with sigma_a h_a / 2 + sigma_b h_b / 2 <= tol
    (chosen sigma_a h_a = sigma_b h_b = tol)."""
    return (int(math.ceil(sigma_a / tol)) + 1) * (int(math.ceil(sigma_b / tol)) + 1)
