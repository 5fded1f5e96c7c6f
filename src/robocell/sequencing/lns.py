"""Large-neighbourhood search for the GTSP / ATSP / SOP, in the spirit of GLNS (Smith & Imeson 2017).

One iteration: remove k clusters from the current tour (random, segment or worst removal), reinsert
them one by one at their cheapest position and node (randomized by a small noise), then local search:

* re-opt: remove one cluster and reinsert it at its best position with its best node (or-opt of
  length 1 with node choice), until no improvement;
* 2-opt on the cluster order (symmetric costs without precedences only);
* cluster optimization: for the fixed cluster order, the best node of every cluster by a shortest
  path through the layered graph (exact for that order).

Acceptance is simulated annealing on the objective. Precedences (SOP) are kept feasible at every
step: insertion positions are limited to after all predecessors and before all successors (on the
transitive closure), so every move is precedence-feasible. The inner loops are numba-compiled;
Python only drives batches against the time limit. With ``max_iterations`` (and no time limit hit)
the run is deterministic for a seed.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.sequencing.problem import GTSPProblem

EPS = 1e-9
TEMP0 = 0.0002  # initial annealing temperature, relative to the best objective


@njit(cache=True)
def _tour_cost(seq_v, L, cost, closed):
    c = 0.0
    for i in range(L - 1):
        c += cost[seq_v[i], seq_v[i + 1]]
    if closed and L > 1:
        c += cost[seq_v[L - 1], seq_v[0]]
    return c


@njit(cache=True)
def _insert(seq_c, seq_v, L, p, c, v):
    for i in range(L, p, -1):
        seq_c[i] = seq_c[i - 1]
        seq_v[i] = seq_v[i - 1]
    seq_c[p] = c
    seq_v[p] = v
    return L + 1


@njit(cache=True)
def _remove(seq_c, seq_v, L, p):
    for i in range(p, L - 1):
        seq_c[i] = seq_c[i + 1]
        seq_v[i] = seq_v[i + 1]
    return L - 1


@njit(cache=True)
def _removal_saving(seq_v, L, i, cost, closed):
    v = seq_v[i]
    a = -1
    b = -1
    if i > 0:
        a = seq_v[i - 1]
    elif closed and L > 1:
        a = seq_v[L - 1]
    if i < L - 1:
        b = seq_v[i + 1]
    elif closed and L > 1:
        b = seq_v[0]
    s = 0.0
    if a >= 0:
        s += cost[a, v]
    if b >= 0:
        s += cost[v, b]
    if a >= 0 and b >= 0 and a != v:
        s -= cost[a, b]
    return s


@njit(cache=True)
def _best_insertion(c, seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed,
                    noise):
    """Cheapest (delta, position, node) to insert cluster c; position p = insert before index p."""
    lo = 0
    hi = L
    if c == start:
        hi = 0                      # the start cluster only goes back to the front
    elif L > 0 and ((closed and start < 0) or seq_c[0] == start):
        lo = 1
    if has_prec and c != start:
        for i in range(L):
            x = seq_c[i]
            if prec[x, c] and i + 1 > lo:
                lo = i + 1
            if prec[c, x] and i < hi:
                hi = i
    best = np.inf
    bp = -1
    bv = -1
    for p in range(lo, hi + 1):
        a = -1
        b = -1
        if p > 0:
            a = seq_v[p - 1]
        elif closed and L > 0:
            a = seq_v[L - 1]
        if p < L:
            b = seq_v[p]
        elif closed and L > 0:
            b = seq_v[0]
        base = 0.0
        if a >= 0 and b >= 0:
            base = cost[a, b]
        for k in range(cptr[c], cptr[c + 1]):
            v = cnodes[k]
            d = -base
            if a >= 0:
                d += cost[a, v]
            if b >= 0:
                d += cost[v, b]
            if noise > 0.0:
                d += noise * (2.0 * np.random.random() - 1.0)
            if d < best:
                best = d
                bp = p
                bv = v
    return best, bp, bv


@njit(cache=True)
def _reopt(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, max_passes):
    """Remove/reinsert each cluster at its best place and node until no improvement."""
    any_imp = False
    first = 0
    for _ in range(max_passes):
        improved = False
        for i in range(first, L):
            c = seq_c[i]
            v = seq_v[i]
            sav = _removal_saving(seq_v, L, i, cost, closed)
            L = _remove(seq_c, seq_v, L, i)
            d, p, u = _best_insertion(c, seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec,
                                      start, closed, 0.0)
            if d < sav - 1e-7 * (1.0 + abs(sav)):
                L = _insert(seq_c, seq_v, L, p, c, u)
                improved = True
            else:
                L = _insert(seq_c, seq_v, L, i, c, v)
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _move_segment(seq_c, seq_v, i, l, dest):
    """Move seq[i:i+l] so that it starts at index dest of the final array (no reversal)."""
    tc = seq_c[i:i + l].copy()
    tv = seq_v[i:i + l].copy()
    if dest > i:
        for k in range(i, dest):
            seq_c[k] = seq_c[k + l]
            seq_v[k] = seq_v[k + l]
    else:
        for k in range(i - 1, dest - 1, -1):
            seq_c[k + l] = seq_c[k]
            seq_v[k + l] = seq_v[k]
    for k in range(l):
        seq_c[dest + k] = tc[k]
        seq_v[dest + k] = tv[k]


@njit(cache=True)
def _or_opt(seq_c, seq_v, L, cost, prec, has_prec, closed, max_len, max_passes):
    """Or-opt: move a segment of 1..max_len clusters (same direction, same nodes) elsewhere.

    Index 0 stays in place. Precedence-feasible: a segment never passes a cluster it must precede
    (moving forward) or that must precede it (moving backward).
    """
    any_imp = False
    for _ in range(max_passes):
        improved = False
        for l in range(1, max_len + 1):
            i = 1
            while i + l <= L:
                s1 = seq_v[i]
                sl = seq_v[i + l - 1]
                a = seq_v[i - 1]
                b = -1
                if i + l < L:
                    b = seq_v[i + l]
                elif closed:
                    b = seq_v[0]
                g = cost[a, s1]
                if b >= 0:
                    g += cost[sl, b] - cost[a, b]
                best = -1e-7 * (1.0 + abs(g))
                bdest = -1
                # forward: insert after index j
                for j in range(i + l, L):
                    x = seq_c[j]
                    if has_prec:
                        blocked = False
                        for k in range(i, i + l):
                            if prec[seq_c[k], x]:
                                blocked = True
                                break
                        if blocked:
                            break
                    pv = seq_v[j]
                    q = -1
                    if j + 1 < L:
                        q = seq_v[j + 1]
                    elif closed:
                        q = seq_v[0]
                    ins = cost[pv, s1]
                    if q >= 0:
                        ins += cost[sl, q] - cost[pv, q]
                    d = ins - g
                    if d < best:
                        best = d
                        bdest = j - l + 1
                # backward: insert before index j
                for j in range(i - 1, 0, -1):
                    x = seq_c[j]
                    if has_prec:
                        blocked = False
                        for k in range(i, i + l):
                            if prec[x, seq_c[k]]:
                                blocked = True
                                break
                        if blocked:
                            break
                    pv = seq_v[j - 1]
                    q = seq_v[j]
                    d = cost[pv, s1] + cost[sl, q] - cost[pv, q] - g
                    if d < best:
                        best = d
                        bdest = j
                if bdest >= 0:
                    _move_segment(seq_c, seq_v, i, l, bdest)
                    improved = True
                i += 1
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _two_opt(seq_c, seq_v, L, cost, closed, max_passes):
    """First-improvement 2-opt on the cluster order with fixed nodes (symmetric costs only).

    Index 0 never moves (segments reversed are inside 1..L-1).
    """
    any_imp = False
    for _ in range(max_passes):
        improved = False
        for i in range(0, L - 2):
            a = seq_v[i]
            b = seq_v[i + 1]
            for j in range(i + 2, L):
                c = seq_v[j]
                if j + 1 < L:
                    d = seq_v[j + 1]
                elif closed:
                    d = seq_v[0]
                    if i == 0:
                        continue
                else:
                    d = -1
                if d >= 0:
                    delta = cost[a, c] + cost[b, d] - cost[a, b] - cost[c, d]
                else:
                    delta = cost[a, c] - cost[a, b]
                if delta < -1e-7 * (1.0 + abs(cost[a, b])):
                    lo = i + 1
                    hi = j
                    while lo < hi:
                        tc = seq_c[lo]
                        seq_c[lo] = seq_c[hi]
                        seq_c[hi] = tc
                        tv = seq_v[lo]
                        seq_v[lo] = seq_v[hi]
                        seq_v[hi] = tv
                        lo += 1
                        hi -= 1
                    improved = True
                    b = seq_v[i + 1]
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _cluster_opt(seq_c, seq_v, L, cost, cptr, cnodes, closed, dist, par, newv):
    """Best node per cluster for the fixed cluster order (layered shortest path). In place.

    Returns True when the tour changed to a strictly cheaper one.
    """
    if L < 2:
        return False
    old = _tour_cost(seq_v, L, cost, closed)
    r = 0
    if closed:
        smallest = 1 << 60
        for i in range(L):
            sz = cptr[seq_c[i] + 1] - cptr[seq_c[i]]
            if sz < smallest:
                smallest = sz
                r = i
    best = np.inf
    c0 = seq_c[r]
    nsrc = cptr[c0 + 1] - cptr[c0] if closed else 1
    for si in range(nsrc):
        # layer 0
        for k in range(cptr[c0], cptr[c0 + 1]):
            u = cnodes[k]
            if closed:
                dist[u] = 0.0 if k - cptr[c0] == si else np.inf
            else:
                dist[u] = 0.0
            par[u] = -1
        for t in range(1, L):
            cp = seq_c[(r + t - 1) % L] if closed else seq_c[t - 1]
            cc = seq_c[(r + t) % L] if closed else seq_c[t]
            for k in range(cptr[cc], cptr[cc + 1]):
                u = cnodes[k]
                bd = np.inf
                bw = -1
                for kk in range(cptr[cp], cptr[cp + 1]):
                    w = cnodes[kk]
                    val = dist[w] + cost[w, u]
                    if val < bd:
                        bd = val
                        bw = w
                dist[u] = bd
                par[u] = bw
        cl = seq_c[(r + L - 1) % L] if closed else seq_c[L - 1]
        s = cnodes[cptr[c0] + si]
        bt = np.inf
        bu = -1
        for k in range(cptr[cl], cptr[cl + 1]):
            u = cnodes[k]
            val = dist[u]
            if closed:
                val += cost[u, s]
            if val < bt:
                bt = val
                bu = u
        if bt < best:
            best = bt
            u = bu
            for t in range(L - 1, -1, -1):
                idx = (r + t) % L if closed else t
                newv[idx] = u
                u = par[u]
    if best < old - 1e-7 * (1.0 + abs(old)):
        for i in range(L):
            seq_v[i] = newv[i]
        return True
    return False


@njit(cache=True)
def _local_search(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, sym,
                  dist, par, newv):
    for _ in range(20):
        ch = _reopt(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, 10)
        ch = _or_opt(seq_c, seq_v, L, cost, prec, has_prec, closed, 3, 10) or ch
        if sym and not has_prec:
            ch = _two_opt(seq_c, seq_v, L, cost, closed, 10) or ch
        ch = _cluster_opt(seq_c, seq_v, L, cost, cptr, cnodes, closed, dist, par, newv) or ch
        if not ch:
            break


@njit(cache=True)
def _construct(seq_c, seq_v, m, start, cost, cptr, cnodes, prec, has_prec, npred, closed, sym,
               seed, dist, par, newv):
    """Random-order cheapest insertion (topological when precedences), then local search."""
    np.random.seed(seed)
    L = 0
    if start >= 0:
        L = _insert(seq_c, seq_v, L, 0, start, cnodes[cptr[start]])
    keys = np.empty(m)
    for c in range(m):
        keys[c] = np.random.random()
        if has_prec:
            keys[c] += npred[c]
    order = np.argsort(keys)
    for c in order:
        if c == start:
            continue
        d, p, u = _best_insertion(c, seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec,
                                  start, closed, 0.0)
        L = _insert(seq_c, seq_v, L, p, c, u)
    _local_search(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, sym,
                  dist, par, newv)
    return _tour_cost(seq_v, L, cost, closed)


@njit(cache=True)
def _lns_batch(cost, cptr, cnodes, prec, has_prec, npred, start, closed, sym,
               cur_c, cur_v, best_c, best_v, state, n_iter, frac_time, seed, kmax, reset_after,
               trial_stall, g_best, g_stall, max_stall, target, max_it):
    """Run up to n_iter LNS iterations. state = [cur_cost, best_cost, stall, iterations].

    Every iteration reseeds the generator with seed + iteration number, and the batch stops at the
    same stopping rules as the driver (trial stall, global stall, target), so the sequence of
    iterations does not depend on how the driver cuts it into batches.
    """
    m = cur_c.shape[0]
    n = cost.shape[0]
    first = 0
    tmp_c = np.empty(m, dtype=np.int64)
    tmp_v = np.empty(m, dtype=np.int64)
    dist = np.empty(n)
    par = np.empty(n, dtype=np.int64)
    newv = np.empty(m, dtype=np.int64)
    removed = np.empty(m, dtype=np.int64)
    keys = np.empty(m)
    sav = np.empty(m)
    nrem_max = m - first
    for _ in range(n_iter):
        if state[2] >= trial_stall or (max_stall > 0 and g_stall >= max_stall) or g_best <= target:
            break
        np.random.seed(seed + int(state[3]))
        # annealing temperature: by iteration count when an iteration budget is given (so the
        # run is reproducible), else by elapsed time
        frac = state[3] / max_it if max_it > 0 else frac_time
        temp = TEMP0 * abs(state[1]) * max(0.0, 1.0 - frac) ** 2
        tmp_c[:] = cur_c
        tmp_v[:] = cur_v
        L = m
        k = 1 + int((min(kmax, nrem_max) - 1) * np.random.random() ** 2)
        if k > nrem_max:
            k = nrem_max
        kind = np.random.randint(3)
        if kind == 0:      # random removal
            perm = np.random.permutation(nrem_max)[:k] + first
            perm.sort()
            for j in range(k - 1, -1, -1):
                removed[j] = tmp_c[perm[j]]
                L = _remove(tmp_c, tmp_v, L, perm[j])
        elif kind == 1:    # segment removal
            s = first + np.random.randint(nrem_max - k + 1)
            for j in range(k):
                removed[j] = tmp_c[s]
                L = _remove(tmp_c, tmp_v, L, s)
        else:              # worst removal (randomized)
            for i in range(L):
                if i < first:
                    sav[i] = -np.inf
                else:
                    sav[i] = _removal_saving(tmp_v, L, i, cost, closed) * (0.5 + np.random.random())
            idx = np.argsort(-sav[:L])[:k]
            idx.sort()
            for j in range(k - 1, -1, -1):
                removed[j] = tmp_c[idx[j]]
                L = _remove(tmp_c, tmp_v, L, idx[j])
        for j in range(k):
            keys[j] = np.random.random()
            if has_prec:
                keys[j] += npred[removed[j]]
        order = np.argsort(keys[:k])
        # insertion noise: absolute, in units of the mean arc cost of the current tour
        noise = 0.0 if np.random.random() < 0.5 else 0.3 * np.random.random() * abs(state[0]) / m
        for j in order:
            c = removed[j]
            d, p, u = _best_insertion(c, tmp_c, tmp_v, L, cost, cptr, cnodes, prec, has_prec,
                                      start, closed, noise)
            L = _insert(tmp_c, tmp_v, L, p, c, u)
        _local_search(tmp_c, tmp_v, L, cost, cptr, cnodes, prec, has_prec, start, closed,
                      sym, dist, par, newv)
        new = _tour_cost(tmp_v, L, cost, closed)
        cur = state[0]
        accept = new < cur - EPS
        if not accept and temp > 0.0:
            accept = np.random.random() < np.exp(-(new - cur) / temp)
        if accept:
            cur_c[:] = tmp_c
            cur_v[:] = tmp_v
            state[0] = new
        if new < state[1] - 1e-9 * (1.0 + abs(state[1])):
            best_c[:] = tmp_c
            best_v[:] = tmp_v
            state[1] = new
            state[2] = 0.0
        else:
            state[2] += 1.0
            if reset_after > 0 and state[2] % reset_after == 0:
                cur_c[:] = best_c
                cur_v[:] = best_v
                state[0] = state[1]
        state[3] += 1.0
        if state[1] < g_best - 1e-9 * (1.0 + abs(g_best)):
            g_best = state[1]
            g_stall = 0
        else:
            g_stall += 1
    return 0


def _arrays(problem: GTSPProblem):
    m = problem.num_clusters
    cptr = np.zeros(m + 1, dtype=np.int64)
    cnodes = []
    for k, c in enumerate(problem.clusters):
        cnodes.extend(c)
        cptr[k + 1] = len(cnodes)
    P = problem.precedence_closure()
    has_prec = P is not None
    if P is None:
        P = np.zeros((1, 1), dtype=np.bool_)
        npred = np.zeros(m, dtype=np.float64)
    else:
        npred = P.sum(axis=0).astype(np.float64)
    return cptr, np.asarray(cnodes, dtype=np.int64), P, has_prec, npred


def lns(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
        max_iterations: int | None = None, max_stall: int | None = None,
        target: float | None = None, initial_tour=None):
    """GLNS-style heuristic. Returns (tour, objective, stats).

    Stops at the first of: time_limit (s), max_iterations, max_stall iterations without improving
    the best tour (default: 50 * clusters, at least 2000; 0 = never), or reaching ``target``.
    """
    t0 = time.perf_counter()
    m, n = problem.num_clusters, problem.num_nodes
    cost = np.ascontiguousarray(problem.cost)
    if m == 1:
        return [problem.clusters[0][0]], 0.0, {"iterations": 0}
    cptr, cnodes, P, has_prec, npred = _arrays(problem)
    start = -1 if problem.start_cluster is None else problem.start_cluster
    sym = problem.is_symmetric()
    closed = problem.closed
    dist = np.empty(n)
    par = np.empty(n, dtype=np.int64)
    newv = np.empty(m, dtype=np.int64)
    cur_c = np.empty(m, dtype=np.int64)
    cur_v = np.empty(m, dtype=np.int64)
    if initial_tour is not None:
        node_cl = problem.node_cluster()
        cur_v[:] = initial_tour
        cur_c[:] = node_cl[cur_v]
        cur = _tour_cost(cur_v, m, cost, closed)
    else:
        cur = _construct(cur_c, cur_v, m, start, cost, cptr, cnodes, P, has_prec, npred, closed,
                         sym, seed, dist, par, newv)
    best_c, best_v = cur_c.copy(), cur_v.copy()
    state = np.array([cur, cur, 0.0, 0.0])
    g_best, g_best_v, g_stall_base = cur, best_v.copy(), 0.0
    if max_stall is None:
        max_stall = max(2000, 50 * m)
    kmax = max(2, min(m, max(4, m // 4), 60))
    reset_after = max(200, 5 * m)
    trial_stall = max(1000, 20 * m)      # a trial without improvement ends: cold restart
    trials = 1
    batch = 10
    b = 0
    time_hit = False
    while True:
        if state[1] < g_best - 1e-9 * (1.0 + abs(g_best)):
            g_best, g_best_v, g_stall_base = state[1], best_v.copy(), state[3] - state[2]
        if target is not None and g_best <= target + 1e-9:
            break
        if max_iterations is not None and state[3] >= max_iterations:
            break
        if max_stall and state[3] - g_stall_base >= max_stall:
            break
        el = time.perf_counter() - t0
        if el >= time_limit:
            time_hit = True
            break
        if state[2] >= trial_stall:
            cur = _construct(cur_c, cur_v, m, start, cost, cptr, cnodes, P, has_prec, npred,
                             closed, sym, seed * 7919 + trials, dist, par, newv)
            best_c[:], best_v[:] = cur_c, cur_v
            state[0], state[1], state[2] = cur, cur, 0.0
            trials += 1
            continue
        frac = el / time_limit if time_limit > 0 else 1.0
        nb = batch if max_iterations is None else int(min(batch, max_iterations - state[3]))
        tb = time.perf_counter()
        _lns_batch(cost, cptr, cnodes, P, has_prec, npred, start, closed, sym, cur_c, cur_v,
                   best_c, best_v, state, nb, frac, seed * 1_000_003, kmax, reset_after,
                   trial_stall, g_best, int(state[3] - g_stall_base), int(max_stall or 0),
                   -np.inf if target is None else target + 1e-9, int(max_iterations or 0))
        dt = time.perf_counter() - tb
        b += 1
        # aim at batches of ~20 ms so the time limit is kept and Python overhead stays small
        if dt < 0.01:
            batch = min(batch * 2, 100000)
        elif dt > 0.04 and batch > 1:
            batch = max(1, batch // 2)
    best_v = g_best_v
    tour = [int(v) for v in best_v]
    stats = {"iterations": int(state[3]), "trials": trials, "time_limit_hit": time_hit}
    return tour, problem.tour_cost(tour), stats
