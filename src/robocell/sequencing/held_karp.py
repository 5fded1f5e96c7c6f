"""Held-Karp dynamic programming for the GTSP with precedences (thesis eq. 2.1, generalized).

gamma(S, v) = cheapest path that starts at the start node, visits exactly the clusters in S (one node
each, the start cluster excluded) and ends at node v (whose cluster is in S). Precedences restrict
which cluster may be appended to S. A closed tour is computed once per node of the start cluster (the
smallest cluster when no start is fixed, which is free by rotation). An open tour without a fixed
start uses a virtual source with zero cost to every node.

Memory is 2^b * n * 12 bytes (b = number of non-start clusters, n = nodes); time ~ 2^b * n * n / m.

Closed tours without precedences and with several start nodes (``held_karp_bounded``): one
backward DP of the relaxation "return to any node of the start cluster" gives, for every state
(S, v), an exact lower bound on the cheapest completion; the per-start-node DPs then expand only
states whose cost plus completion bound beats the incumbent, and start nodes are taken in the
order of their relaxed bound, stopping once that bound reaches the incumbent.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from robocell.sequencing.problem import GTSPProblem

MAX_STATES = 1 << 25   # 2^b * n entries (about 400 MB); larger instances are refused


@njit(cache=True)
def _hk_kernel(cost, node_bit, cptr, cnodes, predmask, src, b, virtual_src, dp, par):
    """Fill dp/par (shape (2^b, n)); sources are ``src`` (or a virtual source if virtual_src)."""
    full = (1 << b) - 1
    n = cost.shape[0]
    dp[:, :] = np.inf
    par[:, :] = -1
    if virtual_src:
        for c in range(b):
            if predmask[c] == 0:
                for k in range(cptr[c], cptr[c + 1]):
                    dp[1 << c, cnodes[k]] = 0.0
    else:
        for i in range(src.shape[0]):
            s = src[i]
            for c in range(b):
                if predmask[c] == 0:
                    for k in range(cptr[c], cptr[c + 1]):
                        u = cnodes[k]
                        val = cost[s, u]
                        if val < dp[1 << c, u]:
                            dp[1 << c, u] = val
                            par[1 << c, u] = s
    for S in range(1, full + 1):
        for cv in range(b):
            if not (S >> cv) & 1:
                continue
            for kv in range(cptr[cv], cptr[cv + 1]):
                v = cnodes[kv]
                d = dp[S, v]
                if d == np.inf:
                    continue
                for c in range(b):
                    if (S >> c) & 1:
                        continue
                    if predmask[c] & ~S:
                        continue
                    T = S | (1 << c)
                    for k in range(cptr[c], cptr[c + 1]):
                        u = cnodes[k]
                        val = d + cost[v, u]
                        if val < dp[T, u]:
                            dp[T, u] = val
                            par[T, u] = v
    return 0


@njit(cache=True)
def _hk_bounded_kernel(cost, cptr, cnodes, b, s, G, ub, dp, par):
    """Per-start-node DP pruned by the completion bound G (see held_karp_bounded): states with
    dp + G >= ub are not expanded. Returns the number of expanded states."""
    full = (1 << b) - 1
    dp[:, :] = np.inf
    par[:, :] = -1
    for c in range(b):
        for k in range(cptr[c], cptr[c + 1]):
            u = cnodes[k]
            dp[1 << c, u] = cost[s, u]
            par[1 << c, u] = s
    expanded = 0
    for S in range(1, full):
        R = full ^ S
        for cv in range(b):
            if not (S >> cv) & 1:
                continue
            Rv = R | (1 << cv)
            for kv in range(cptr[cv], cptr[cv + 1]):
                v = cnodes[kv]
                d = dp[S, v]
                if d == np.inf or d + G[Rv, v] >= ub:
                    continue
                expanded += 1
                for c in range(b):
                    if (S >> c) & 1:
                        continue
                    T = S | (1 << c)
                    for k in range(cptr[c], cptr[c + 1]):
                        u = cnodes[k]
                        val = d + cost[v, u]
                        if val < dp[T, u]:
                            dp[T, u] = val
                            par[T, u] = v
    return expanded


def held_karp_size(problem: GTSPProblem) -> tuple[int, float]:
    """(number of DP entries, rough number of relaxations) for the instance."""
    m, n = problem.num_clusters, problem.num_nodes
    b = m if (not problem.closed and problem.start_cluster is None) else m - 1
    reps = 1
    if problem.closed:
        s = problem.start_cluster
        reps = min(len(c) for c in problem.clusters) if s is None else len(problem.clusters[s])
    if b > 50:                       # far beyond any feasible DP (and beyond float range later)
        return 1 << 62, float("inf")
    states = (1 << b) * n
    return states, float(states) * (n / max(m, 1)) * (b / 2 + 1) * reps


def held_karp(problem: GTSPProblem):
    """Exact optimum by dynamic programming. Returns (tour | None, objective | None).

    None means infeasible (precedences that cannot hold with the fixed start).
    """
    m = problem.num_clusters
    cost = np.ascontiguousarray(problem.cost)
    if m == 1:
        c = problem.clusters[0]
        return [c[0]], 0.0
    states, _ = held_karp_size(problem)
    if states > MAX_STATES:
        raise ValueError(f"Held-Karp needs {states} states (limit {MAX_STATES}); "
                         "use method='cpsat' or 'lns'")
    start = problem.start_cluster
    virtual = (not problem.closed) and start is None
    if problem.closed and start is None:
        start = int(np.argmin([len(c) for c in problem.clusters]))
    others = [k for k in range(m) if k != start] if not virtual else list(range(m))
    bit = {k: i for i, k in enumerate(others)}
    b = len(others)
    n = problem.num_nodes
    node_bit = np.full(n, -1, dtype=np.int64)
    cptr = np.zeros(b + 1, dtype=np.int64)
    cnodes = []
    for i, k in enumerate(others):
        cnodes.extend(problem.clusters[k])
        node_bit[problem.clusters[k]] = i
        cptr[i + 1] = len(cnodes)
    cnodes = np.asarray(cnodes, dtype=np.int64)
    predmask = np.zeros(b, dtype=np.int64)
    for a, bb in problem.precedences:
        if not virtual and bb == start:
            return None, None            # nothing can precede the start cluster
        if not virtual and a == start:
            continue
        predmask[bit[bb]] |= 1 << bit[a]
    problem.precedence_closure()         # raises StationError on a precedence cycle
    dp = np.empty((1 << b, n), dtype=np.float64)
    par = np.empty((1 << b, n), dtype=np.int32)
    full = (1 << b) - 1
    best, best_tour = np.inf, None
    sources = [None] if virtual else ([[s] for s in problem.clusters[start]] if problem.closed
                                      else [problem.clusters[start]])
    for src in sources:
        src_arr = np.asarray(src if src is not None else [], dtype=np.int64)
        _hk_kernel(cost, node_bit, cptr, cnodes, predmask, src_arr, b, virtual, dp, par)
        final = dp[full].copy()
        if problem.closed:
            final = final + cost[:, src_arr[0]]
        v = int(np.argmin(final))
        if not np.isfinite(final[v]) or final[v] >= best:
            continue
        best = float(final[v])
        path, S = [v], full
        while True:
            p = int(par[S, v])
            S ^= 1 << int(node_bit[v])
            if p < 0 or S == 0:
                if not virtual:
                    path.append(p)
                break
            path.append(p)
            v = p
        best_tour = path[::-1]
    if best_tour is None:
        return None, None
    return best_tour, problem.tour_cost(best_tour)


def held_karp_bounded(problem: GTSPProblem, ub_tour=None):
    """Exact optimum of a closed tour without precedences by per-start-node DPs pruned with an
    exact relaxation bound. ``ub_tour``: a known tour (the incumbent); returned when nothing is
    strictly cheaper (within 1e-9 relative). Returns (tour, objective, stats)."""
    m, n = problem.num_clusters, problem.num_nodes
    if problem.precedences or not problem.closed or m < 2:
        raise ValueError("held_karp_bounded needs a closed tour without precedences")
    cost = np.ascontiguousarray(problem.cost, dtype=np.float64)
    start = problem.start_cluster            # the tour starts there (free by rotation if None)
    if start is None:
        start = int(np.argmin([len(c) for c in problem.clusters]))
    others = [k for k in range(m) if k != start]
    b = len(others)
    if (1 << b) * n > MAX_STATES:
        raise ValueError(f"Held-Karp needs {(1 << b) * n} states (limit {MAX_STATES})")
    node_bit = np.full(n, -1, dtype=np.int64)
    cptr = np.zeros(b + 1, dtype=np.int64)
    cnodes = []
    for i, k in enumerate(others):
        cnodes.extend(problem.clusters[k])
        node_bit[problem.clusters[k]] = i
        cptr[i + 1] = len(cnodes)
    cnodes = np.asarray(cnodes, dtype=np.int64)
    starts = np.asarray(problem.clusters[start], dtype=np.int64)
    full = (1 << b) - 1
    # G[T, v]: cheapest path from v through the clusters of T (v's included) to any start node
    G = np.empty((1 << b, n), dtype=np.float64)
    parG = np.empty((1 << b, n), dtype=np.int32)
    _hk_kernel(np.ascontiguousarray(cost.T), node_bit, cptr, cnodes, np.zeros(b, dtype=np.int64),
               starts, b, False, G, parG)
    del parG
    lbs = np.array([np.min(cost[s, cnodes] + G[full, cnodes]) for s in starts])
    best_tour, best = None, np.inf
    if ub_tour is not None:
        best_tour, best = list(ub_tour), problem.tour_cost(ub_tour)
    dp = np.empty((1 << b, n), dtype=np.float64)
    par = np.empty((1 << b, n), dtype=np.int32)
    runs, expanded = 0, 0
    for i in np.argsort(lbs, kind="stable"):
        tol = 1e-9 * max(1.0, abs(best)) if np.isfinite(best) else 0.0
        if lbs[i] >= best - tol:
            break
        s = int(starts[i])
        expanded += _hk_bounded_kernel(cost, cptr, cnodes, b, s, G, best - tol, dp, par)
        runs += 1
        final = dp[full] + cost[:, s]
        v = int(np.argmin(final))
        if not final[v] < best - tol:
            continue
        path, S = [v], full
        while True:
            p = int(par[S, v])
            S ^= 1 << int(node_bit[v])
            if S == 0:
                break
            path.append(p)
            v = p
        path.append(s)
        best_tour = path[::-1]
        best = problem.tour_cost(best_tour)
    stats = {"start_nodes": len(starts), "dp_runs": runs, "expanded": int(expanded),
             "relaxed_bound": float(lbs.min())}
    if best_tour is None:
        return None, None, stats
    return best_tour, problem.tour_cost(best_tour), stats
