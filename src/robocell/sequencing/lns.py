"""Large-neighbourhood search for the GTSP / ATSP / SOP, in the spirit of GLNS (Smith & Imeson 2017).

One iteration: remove k clusters from the current tour (random, segment or worst removal) and
reinsert them one by one at their cheapest position and node (randomized by a small noise), or,
without precedences, a double bridge (swap two adjacent segments of <= ``db_max`` clusters); then
local search until no move improves:

* re-opt: remove one cluster and reinsert it at its best position with its best node (or-opt of
  length 1 with node choice);
* or-opt: move a segment of 2-3 clusters elsewhere, same direction (valid for asymmetric costs);
* 2-opt on the cluster order (symmetric costs without precedences only);
* cluster optimization: for the fixed cluster order, the best node of every cluster by a shortest
  path through the layered graph (exact for that order).

Without precedences every placement (reinsertion, re-opt, or-opt, 2-opt) only tries the places next
to the ``nb_k`` nearest clusters (cheapest arc between them), so a local-search pass costs O(m K)
instead of O(m^2). With precedences (SOP) the moves scan every place and positions are limited to
after all predecessors and before all successors (on the transitive closure), so every move is
precedence-feasible.

Acceptance is simulated annealing on the objective; back to the best tour after ``reset * m``
iterations without improvement, a cold restart (new trial) after ``trial * m`` (the names are
fields of LNSParams). The inner loops are
numba-compiled; Python only drives batches against the time limit. With ``max_iterations`` the
annealing schedule follows the iteration count, so the run depends on the seed only (the time
limit stays an upper cap).
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.sequencing.params import LNSParams
from robocell.sequencing.problem import GTSPProblem

EPS = 1e-9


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
def _node_at(seq_v, L, k, closed):
    """Node at tour index k; k == L is index 0 again on a closed tour, no node (-1) on an open one."""
    if k < L:
        return seq_v[k]
    if closed:
        return seq_v[0]
    return -1


@njit(cache=True)
def _cut_gain(seq_v, L, i, l, cost, closed):
    """Cost saved by cutting the segment at indices i..i+l-1 (i >= 1) out and joining its ends."""
    a = seq_v[i - 1]
    b = _node_at(seq_v, L, i + l, closed)
    g = cost[a, seq_v[i]]
    if b >= 0:
        g += cost[seq_v[i + l - 1], b] - cost[a, b]
    return g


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
                g = _cut_gain(seq_v, L, i, l, cost, closed)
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
                    q = _node_at(seq_v, L, j + 1, closed)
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


# ---- neighbour-list local search (instances without precedences) --------------------------------
# Each cluster keeps its K nearest clusters (by the cheapest arc between them, either direction);
# the moves below only try places next to a neighbour, so a pass costs O(m K) instead of O(m^2).
# pos[c] = index of cluster c in the sequence, kept up to date by every move.


@njit(cache=True)
def _cluster_neighbours(cost, cptr, cnodes, K):
    """(nbr, nbd): the K nearest clusters of each cluster, sorted, and their distances."""
    m = cptr.shape[0] - 1
    D = np.full((m, m), np.inf)
    for a in range(m):
        for k in range(cptr[a], cptr[a + 1]):
            u = cnodes[k]
            for b in range(m):
                if b == a:
                    continue
                best = D[a, b]
                for kk in range(cptr[b], cptr[b + 1]):
                    w = cnodes[kk]
                    x = min(cost[u, w], cost[w, u])
                    if x < best:
                        best = x
                D[a, b] = best
    K = min(K, m - 1)
    nbr = np.empty((m, K), dtype=np.int64)
    nbd = np.empty((m, K))
    for a in range(m):
        o = np.argsort(D[a])[:K]
        for t in range(K):
            nbr[a, t] = o[t]
            nbd[a, t] = D[a, o[t]]
    return nbr, nbd


@njit(cache=True)
def _set_pos(seq_c, pos, lo, hi):
    for i in range(max(0, lo), hi):
        pos[seq_c[i]] = i


@njit(cache=True)
def _reduced(seq_v, i, k):
    """Element k of the sequence with index i left out."""
    return seq_v[k + 1] if k >= i else seq_v[k]


@njit(cache=True)
def _best_insertion_nb(c, seq_c, seq_v, pos, L, cost, cptr, cnodes, nbr, start, closed, noise):
    """_best_insertion restricted to the places next to the neighbour clusters of c that are in
    the sequence (pos[x] >= 0); the full scan when none is. No precedences."""
    lo = 1 if L > 0 and ((closed and start < 0) or seq_c[0] == start) else 0
    best = np.inf
    bp = -1
    bv = -1
    for t in range(2 * nbr.shape[1]):
        j = pos[nbr[c, t // 2]]
        if j < 0:
            continue
        g = j + (t % 2)                 # the gap before / after the neighbour
        if closed and g == 0:
            g = L
        if g < lo:
            continue
        a = -1
        b = -1
        if g > 0:
            a = seq_v[g - 1]
        elif closed:
            a = seq_v[L - 1]
        if g < L:
            b = seq_v[g]
        elif closed:
            b = seq_v[0]
        base = cost[a, b] if a >= 0 and b >= 0 else 0.0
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
                bp = g
                bv = v
    if bp < 0:
        return _best_insertion(c, seq_c, seq_v, L, cost, cptr, cnodes, np.zeros((1, 1), np.bool_),
                               False, start, closed, noise)
    return best, bp, bv


@njit(cache=True)
def _reopt_nb(seq_c, seq_v, pos, L, cost, cptr, cnodes, nbr, start, closed, max_passes):
    """Re-opt with neighbour lists: move one cluster, with its best node, next to a neighbour
    cluster (or keep its place with a better node) when that is cheaper."""
    any_imp = False
    Lr = L - 1
    lo = 1 if (closed and start < 0) or start >= 0 else 0
    for _ in range(max_passes):
        improved = False
        for i in range(L):
            c = seq_c[i]
            if c == start:
                continue
            sav = _removal_saving(seq_v, L, i, cost, closed)
            best = sav - 1e-7 * (1.0 + abs(sav))
            bg = -1
            bv = -1
            K = nbr.shape[1]
            for t in range(-1, 2 * K):
                if t < 0:
                    g = i                     # same place, other node
                else:
                    j = pos[nbr[c, t // 2]]
                    r = j - 1 if j > i else j   # index in the reduced sequence
                    g = r + (t % 2)
                if closed and g == 0:
                    g = Lr
                if g < lo or g > Lr:
                    continue
                a = -1
                b = -1
                if g > 0:
                    a = _reduced(seq_v, i, g - 1)
                elif closed:
                    a = _reduced(seq_v, i, Lr - 1)
                if g < Lr:
                    b = _reduced(seq_v, i, g)
                elif closed:
                    b = _reduced(seq_v, i, 0)
                base = cost[a, b] if a >= 0 and b >= 0 else 0.0
                for k in range(cptr[c], cptr[c + 1]):
                    v = cnodes[k]
                    d = -base
                    if a >= 0:
                        d += cost[a, v]
                    if b >= 0:
                        d += cost[v, b]
                    if d < best:
                        best = d
                        bg = g
                        bv = v
            if bg >= 0:
                L = _remove(seq_c, seq_v, L, i)
                L = _insert(seq_c, seq_v, L, bg, c, bv)
                _set_pos(seq_c, pos, min(i, bg), max(i, bg) + 1)
                improved = True
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _or_opt_nb(seq_c, seq_v, pos, L, cost, nbr, closed, max_len, max_passes):
    """Or-opt with neighbour lists: move a segment of 2..max_len clusters (same direction, same
    nodes) so that its first node follows, or its last node precedes, a neighbour cluster. Index 0
    stays in place."""
    any_imp = False
    K = nbr.shape[1]
    for _ in range(max_passes):
        improved = False
        for l in range(2, max_len + 1):
            i = 1
            while i + l <= L:
                s1 = seq_v[i]
                sl = seq_v[i + l - 1]
                g = _cut_gain(seq_v, L, i, l, cost, closed)
                best = -1e-7 * (1.0 + abs(g))
                bj = -1
                for t in range(2 * K):
                    if t < K:                       # after neighbour x of the first cluster
                        j = pos[nbr[seq_c[i], t]]
                    else:                           # before neighbour x of the last cluster
                        j = pos[nbr[seq_c[i + l - 1], t - K]] - 1
                        if j < 0:
                            if not closed:
                                continue
                            j = L - 1
                    if (j >= i - 1 and j < i + l) or j < 0:
                        continue                    # inside the segment or its current place
                    u = seq_v[j]
                    w = _node_at(seq_v, L, j + 1, closed)
                    d = cost[u, s1] - g
                    if w >= 0:
                        d += cost[sl, w] - cost[u, w]
                    if d < best:
                        best = d
                        bj = j
                if bj >= 0:
                    dest = bj - l + 1 if bj > i else bj + 1
                    _move_segment(seq_c, seq_v, i, l, dest)
                    _set_pos(seq_c, pos, min(i, dest), max(i, dest) + l)
                    improved = True
                i += 1
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _two_opt_nb(seq_c, seq_v, pos, L, cost, nbr, nbd, closed, max_passes):
    """2-opt with neighbour lists (symmetric costs, fixed nodes): for each tour edge (a, b) and
    neighbour cluster c of a closer to a than b is, try the exchange giving the edge (a, c), with
    both the successor and the predecessor edge. Index 0 never moves."""
    any_imp = False
    K = nbr.shape[1]
    last = L if closed else L - 1          # edges (p, p+1) for p < last (p = L-1: back to 0)
    for _ in range(max_passes):
        improved = False
        for i in range(L):
            for side in range(2):
                # the tour edge at a: (i, i+1) when side 0, (i-1, i) when side 1; e = its start
                e = i if side == 0 else i - 1
                if e < 0:
                    if not closed:
                        continue
                    e = L - 1
                if e >= last:
                    continue
                a = seq_v[i]
                b = seq_v[(i + 1) % L] if side == 0 else seq_v[e]
                ab = cost[a, b]
                for t in range(K):
                    if nbd[seq_c[i], t] >= ab:
                        break
                    j = pos[nbr[seq_c[i], t]]
                    f = j if side == 0 else j - 1
                    if f < 0:
                        if not closed:
                            continue
                        f = L - 1
                    if f >= last and not (not closed and side == 0 and f == L - 1):
                        continue
                    p = min(e, f)
                    q = max(e, f)
                    if q - p < 2 or (closed and p == 0 and q == L - 1):
                        continue
                    x1 = seq_v[p]
                    x2 = seq_v[p + 1]
                    y1 = seq_v[q]
                    delta = cost[x1, y1] - cost[x1, x2]
                    if q + 1 < L or closed:
                        y2 = seq_v[(q + 1) % L]
                        delta += cost[x2, y2] - cost[y1, y2]
                    if delta < -1e-7 * (1.0 + ab):
                        lo = p + 1
                        hi = q
                        while lo < hi:
                            tc = seq_c[lo]
                            seq_c[lo] = seq_c[hi]
                            seq_c[hi] = tc
                            tv = seq_v[lo]
                            seq_v[lo] = seq_v[hi]
                            seq_v[hi] = tv
                            lo += 1
                            hi -= 1
                        _set_pos(seq_c, pos, p + 1, q + 1)
                        improved = True
                        break
        if not improved:
            break
        any_imp = True
    return any_imp


@njit(cache=True)
def _local_search(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, sym,
                  dist, par, newv, nbr, nbd):
    """Re-opt, or-opt, 2-opt (symmetric) and cluster optimization until none improves.

    With precedences the moves scan every place (checking feasibility along the scan); without,
    they only try places next to the neighbour clusters ``nbr``."""
    pos = np.empty(cptr.shape[0] - 1, dtype=np.int64)
    for _ in range(20):
        if has_prec:
            ch = _reopt(seq_c, seq_v, L, cost, cptr, cnodes, prec, has_prec, start, closed, 10)
            ch = _or_opt(seq_c, seq_v, L, cost, prec, has_prec, closed, 3, 10) or ch
        else:
            _set_pos(seq_c, pos, 0, L)
            ch = _reopt_nb(seq_c, seq_v, pos, L, cost, cptr, cnodes, nbr, start, closed, 10)
            ch = _or_opt_nb(seq_c, seq_v, pos, L, cost, nbr, closed, 3, 10) or ch
            if sym:
                ch = _two_opt_nb(seq_c, seq_v, pos, L, cost, nbr, nbd, closed, 10) or ch
        ch = _cluster_opt(seq_c, seq_v, L, cost, cptr, cnodes, closed, dist, par, newv) or ch
        if not ch:
            break


@njit(cache=True)
def _construct(seq_c, seq_v, m, start, cost, cptr, cnodes, prec, has_prec, npred, closed, sym,
               seed, dist, par, newv, nbr, nbd):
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
                  dist, par, newv, nbr, nbd)
    return _tour_cost(seq_v, L, cost, closed)


@njit(cache=True)
def _lns_batch(cost, cptr, cnodes, prec, has_prec, npred, nbr, nbd, start, closed, sym,
               cur_c, cur_v, best_c, best_v, state, n_iter, frac_time, seed, kmax, reset_after,
               trial_stall, g_best, g_stall, max_stall, target, max_it, temp0, dbmax):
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
    pos = np.empty(m, dtype=np.int64)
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
        temp = temp0 * abs(state[1]) * max(0.0, 1.0 - frac) ** 2
        tmp_c[:] = cur_c
        tmp_v[:] = cur_v
        L = m
        k = 1 + int((min(kmax, nrem_max) - 1) * np.random.random() ** 2)
        if k > nrem_max:
            k = nrem_max
        kind = np.random.randint(3 if has_prec or m < 8 else 4)
        if kind == 3:      # double bridge: swap two adjacent segments B C (no removal)
            k = 0
            lmax = min(dbmax, (m - 1) // 3)
            lb = 1 + np.random.randint(lmax)
            lc = 1 + np.random.randint(lmax)
            s = 1 + np.random.randint(m - lb - lc)
            _move_segment(tmp_c, tmp_v, s, lb, s + lc)
        elif kind == 0:    # random removal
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
        if not has_prec:
            pos[:] = -1
            _set_pos(tmp_c, pos, 0, L)
        for j in order:
            c = removed[j]
            if has_prec or c == start:
                d, p, u = _best_insertion(c, tmp_c, tmp_v, L, cost, cptr, cnodes, prec, has_prec,
                                          start, closed, noise)
            else:
                d, p, u = _best_insertion_nb(c, tmp_c, tmp_v, pos, L, cost, cptr, cnodes, nbr,
                                             start, closed, noise)
            L = _insert(tmp_c, tmp_v, L, p, c, u)
            if not has_prec:
                _set_pos(tmp_c, pos, p, L)
        _local_search(tmp_c, tmp_v, L, cost, cptr, cnodes, prec, has_prec, start, closed,
                      sym, dist, par, newv, nbr, nbd)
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
        target: float | None = None, initial_tour=None, params: LNSParams = LNSParams()):
    """GLNS-style heuristic. Returns (tour, objective, stats). ``params``: LNSParams.

    Stops at the first of: time_limit (s), max_iterations, max_stall iterations without improving
    the best tour (default: 50 * clusters, at least 2000; 0 = never), or reaching ``target``.
    """
    t0 = time.perf_counter()
    if not isinstance(params, LNSParams):
        raise TypeError("params must be an LNSParams")
    m, n = problem.num_clusters, problem.num_nodes
    cost = np.ascontiguousarray(problem.cost)
    if m == 1:
        return [problem.clusters[0][0]], 0.0, {"iterations": 0}
    cptr, cnodes, P, has_prec, npred = _arrays(problem)
    start = -1 if problem.start_cluster is None else problem.start_cluster
    sym = problem.is_symmetric()
    closed = problem.closed
    if has_prec:
        nbr, nbd = np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1))
    else:
        nbr, nbd = _cluster_neighbours(cost, cptr, cnodes, params.nb_k)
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
                         sym, seed, dist, par, newv, nbr, nbd)
    best_c, best_v = cur_c.copy(), cur_v.copy()
    state = np.array([cur, cur, 0.0, 0.0])
    g_best, g_best_v, g_stall_base = cur, best_v.copy(), 0.0
    if max_stall is None:
        max_stall = max(2000, 50 * m)
    kmax = max(2, min(m, max(4, m // 4), params.kmax))
    reset_after = max(200, params.reset * m)
    trial_stall = max(1000, params.trial * m)      # a trial without improvement ends: cold restart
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
                             closed, sym, seed * 7919 + trials, dist, par, newv, nbr, nbd)
            best_c[:], best_v[:] = cur_c, cur_v
            state[0], state[1], state[2] = cur, cur, 0.0
            trials += 1
            continue
        frac = el / time_limit if time_limit > 0 else 1.0
        nb = batch if max_iterations is None else int(min(batch, max_iterations - state[3]))
        tb = time.perf_counter()
        _lns_batch(cost, cptr, cnodes, P, has_prec, npred, nbr, nbd, start, closed, sym, cur_c, cur_v,
                   best_c, best_v, state, nb, frac, seed * 1_000_003, kmax, reset_after,
                   trial_stall, g_best, int(state[3] - g_stall_base), int(max_stall or 0),
                   -np.inf if target is None else target + 1e-9, int(max_iterations or 0),
                   params.temp0, params.db_max)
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
