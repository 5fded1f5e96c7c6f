"""Compiled ruin-and-recreate search for the min-max mTSP (numba).

Routes are rows of an (m, n) int array (city indices, depot excluded) with lengths in `cnt`.
Objective compared lexicographically: (longest tour, sum of tours).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _route_len(D, depot, row, k):
    if k == 0:
        return 0.0
    s = D[depot, row[0]]
    for i in range(k - 1):
        s += D[row[i], row[i + 1]]
    return s + D[row[k - 1], depot]


@njit(cache=True)
def _two_opt(D, depot, row, k):
    """First-improvement 2-opt (symmetric D) plus or-opt moves of single cities, in place."""
    improved = True
    buf = np.empty(k + 2, dtype=np.int64)
    while improved:
        improved = False
        # full sequence with depot at both ends
        buf[0] = depot
        for i in range(k):
            buf[i + 1] = row[i]
        buf[k + 1] = depot
        for i in range(0, k):
            a, b = buf[i], buf[i + 1]
            for j in range(i + 2, k + 1):
                c, d = buf[j], buf[j + 1]
                delta = D[a, c] + D[b, d] - D[a, b] - D[c, d]
                if delta < -1e-10:
                    # reverse buf[i+1 .. j]
                    lo, hi = i + 1, j
                    while lo < hi:
                        t = buf[lo]
                        buf[lo] = buf[hi]
                        buf[hi] = t
                        lo += 1
                        hi -= 1
                    a, b = buf[i], buf[i + 1]
                    improved = True
        # or-opt: move one city elsewhere in the route
        for i in range(1, k + 1):
            p, v, q = buf[i - 1], buf[i], buf[i + 1]
            save = D[p, v] + D[v, q] - D[p, q]
            best, bj = -1e-10, -1
            for j in range(0, k + 1):
                if j == i or j == i - 1:
                    continue
                a, b = buf[j], buf[j + 1]
                delta = D[a, v] + D[v, b] - D[a, b] - save
                if delta < best:
                    best, bj = delta, j
            if bj >= 0:
                # remove at i, insert after position bj
                if bj > i:
                    for t in range(i, bj):
                        buf[t] = buf[t + 1]
                    buf[bj] = v
                else:
                    for t in range(i, bj + 1, -1):
                        buf[t] = buf[t - 1]
                    buf[bj + 1] = v
                improved = True
        for i in range(k):
            row[i] = buf[i + 1]


@njit(cache=True)
def _insert_best(D, depot, routes, cnt, lens, v, M):
    """Insert city v where the longest tour grows least (then the smallest increase)."""
    m = routes.shape[0]
    br, bp, bkey1, bkey2 = -1, -1, np.inf, np.inf
    for r in range(m):
        k = cnt[r]
        for pos in range(k + 1):
            a = depot if pos == 0 else routes[r, pos - 1]
            b = depot if pos == k else routes[r, pos]
            delta = D[a, v] + D[v, b] - (D[a, b] if k > 0 else 0.0)
            new = lens[r] + delta
            key1 = max(new, M)
            if key1 < bkey1 - 1e-12 or (key1 <= bkey1 + 1e-12 and delta < bkey2):
                br, bp, bkey1, bkey2 = r, pos, key1, delta
    k = cnt[br]
    for t in range(k, bp, -1):
        routes[br, t] = routes[br, t - 1]
    routes[br, bp] = v
    cnt[br] = k + 1
    lens[br] += bkey2
    return br


@njit(cache=True)
def rr_search(D, depot, routes, cnt, iters, seed, symmetric, near, T0, frac0, frac1):
    """Ruin (remove a city and its nearest neighbours) and recreate (min-max insertion), 2-opt,
    simulated-annealing acceptance on max + sum / (10 m), temperature T0 * (1 - frac) with frac
    going from frac0 to frac1 over the iterations (T0 <= 0: 1 % of the start objective). Updates
    routes/cnt to the best found; returns the longest tour."""
    np.random.seed(seed)
    m, n = routes.shape
    lens = np.empty(m)
    for r in range(m):
        if symmetric:
            _two_opt(D, depot, routes[r], cnt[r])
        lens[r] = _route_len(D, depot, routes[r], cnt[r])
    best_r = routes.copy()
    best_c = cnt.copy()
    best_max, best_sum = lens.max(), lens.sum()
    cur_r = routes.copy()
    cur_c = cnt.copy()
    cur_l = lens.copy()
    f_cur = lens.max() + lens.sum() / (10.0 * m)
    if T0 <= 0:
        T0 = 0.01 * f_cur
    ncity = 0
    for r in range(m):
        ncity += cnt[r]
    removed = np.empty(ncity, dtype=np.int64)
    is_rem = np.zeros(D.shape[0], dtype=np.bool_)
    touched = np.zeros(m, dtype=np.bool_)
    for it in range(iters):
        T = T0 * (1.0 - (frac0 + (frac1 - frac0) * it / iters))
        routes[:] = cur_r
        cnt[:] = cur_c
        lens[:] = cur_l
        # ruin: a random city and its L nearest cities
        L = 1 + np.random.randint(max(1, min(ncity // 5, 12)))
        r0 = np.random.randint(m)
        while cnt[r0] == 0:
            r0 = np.random.randint(m)
        c = routes[r0, np.random.randint(cnt[r0])]
        nrem = 0
        for t in range(near.shape[1]):
            v = near[c, t]
            if v == depot:
                continue
            removed[nrem] = v
            is_rem[v] = True
            nrem += 1
            if nrem >= L:
                break
        touched[:] = False
        for r in range(m):
            k = 0
            for i in range(cnt[r]):
                v = routes[r, i]
                if is_rem[v]:
                    touched[r] = True
                else:
                    routes[r, k] = v
                    k += 1
            cnt[r] = k
            if touched[r]:
                lens[r] = _route_len(D, depot, routes[r], k)
        for q in range(nrem):
            is_rem[removed[q]] = False
        # recreate in random order
        for q in range(nrem - 1, 0, -1):
            j = np.random.randint(q + 1)
            t = removed[q]
            removed[q] = removed[j]
            removed[j] = t
        for q in range(nrem):
            M = lens.max()
            r = _insert_best(D, depot, routes, cnt, lens, removed[q], M)
            touched[r] = True
        for r in range(m):
            if touched[r] and symmetric:
                _two_opt(D, depot, routes[r], cnt[r])
                lens[r] = _route_len(D, depot, routes[r], cnt[r])
        mx, sm = lens.max(), lens.sum()
        f = mx + sm / (10.0 * m)
        if f < f_cur - 1e-12 or np.random.random() < np.exp(-(f - f_cur) / max(T, 1e-12)):
            cur_r[:] = routes
            cur_c[:] = cnt
            cur_l[:] = lens
            f_cur = f
            if mx < best_max - 1e-9 or (mx <= best_max + 1e-9 and sm < best_sum - 1e-9):
                best_max, best_sum = mx, sm
                best_r[:] = routes
                best_c[:] = cnt
    routes[:] = best_r
    cnt[:] = best_c
    return best_max


@njit(cache=True)
def one_tree(w):
    """Minimum 1-tree of the symmetric matrix w (node 0 special): MST of nodes 1..n-1 (Prim) plus
    the two cheapest edges of node 0. Returns (value, degree array)."""
    n = w.shape[0]
    deg = np.zeros(n)
    in_tree = np.zeros(n, dtype=np.bool_)
    best = np.full(n, np.inf)
    parent = np.full(n, -1)
    best[1] = 0.0
    val = 0.0
    for _ in range(n - 1):
        u, bu = -1, np.inf
        for v in range(1, n):
            if not in_tree[v] and best[v] < bu:
                u, bu = v, best[v]
        in_tree[u] = True
        if parent[u] >= 0:
            val += w[u, parent[u]]
            deg[u] += 1
            deg[parent[u]] += 1
        for v in range(1, n):
            if not in_tree[v] and w[u, v] < best[v]:
                best[v] = w[u, v]
                parent[v] = u
    a, b = -1, -1
    for v in range(1, n):
        if a < 0 or w[0, v] < w[0, a]:
            b = a
            a = v
        elif b < 0 or w[0, v] < w[0, b]:
            b = v
    val += w[0, a] + w[0, b]
    deg[0] = 2
    deg[a] += 1
    deg[b] += 1
    return val, deg
