"""Iterated local search for the closed symmetric TSP (singleton clusters, no precedences).

The GLNS-style ``lns`` removes and re-inserts clusters, an O(m^2) step per iteration that is the
right tool for GTSP but slow for a pure TSP. Here every iteration is a small local change:

* Tour: an array of nodes and the position of every node. A 2-opt reversal touches the shorter
  side of the cycle (the cost is symmetric, so either side gives the same cycle).
* Local search driven by a FIFO queue of nodes (don't-look bits: a node is examined again only
  when one of its tour edges changed), with the K nearest neighbours of every node as candidates
  (K = ``k_neighbours``), for each node in turn:
  - 2-opt, in the successor and the predecessor direction, first improvement;
  - or-opt: the segment of 1-3 nodes starting or ending at the node, moved next to a neighbour of
    one of its end nodes, in the better orientation (best move over the candidates);
  - a Lin-Kernighan-style chain of up to 8 sequential 2-opt moves (breadth ``lk_breadth`` per
    step, positive partial gain, added edges not removed again), kept at the first shorter tour
    of the chain, else undone. Without it the search stalls at 2328 on rat195 (optimum 2323).
* Kick, one of two double bridges (``... a | B | C | d ...`` -> ``... a | C | B | d ...``):
  on a window (B and C of 1..``kick_max`` nodes from a random position), or geometric (the
  three cuts after a random node, a random neighbour of it and a random neighbour of that one),
  ``geo`` = share of the geometric ones; the local search then starts from the six end nodes.
* Acceptance: the new tour is kept when it is not worse than the current one (plateaus are walked
  on), else the kick is undone. After ``stall`` kicks without a better tour the trial ends and a
  new one starts from a nearest-neighbour tour (from a random node); the best tour is kept. (The names are fields of
ILSParams.)

Measured on rat195 (2 shared cores, load ~3.5): optimum in a median ~0.3 s over seeds 0-9, all
within 2.2 s.

The random numbers come from a xorshift generator whose state is carried from one compiled batch
to the next, so for a seed the run is the same whatever the batch sizes: a run stopped by an
iteration budget or a target value is deterministic; a run stopped by the time limit is not.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.sequencing._tour_ops import move_segment, qpush, reverse, swap_adjacent
from robocell.sequencing.params import ILSParams
from robocell.sequencing.problem import GTSPProblem

EPS = 1e-9


# ----------------------------------------------------------------------------- helpers

@njit(cache=True)
def _rand(rs, k):
    """Uniform integer in 0..k-1 (xorshift64, state rs[0] != 0)."""
    x = rs[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    rs[0] = x
    return np.int64((x >> np.uint64(11)) % np.uint64(k))


@njit(cache=True)
def _tour_cost(t, C):
    n = t.shape[0]
    c = 0.0
    for k in range(n - 1):
        c += C[t[k], t[k + 1]]
    return c + C[t[n - 1], t[0]]


@njit(cache=True)
def _nearest_neighbour(C, first):
    n = C.shape[0]
    used = np.zeros(n, dtype=np.bool_)
    t = np.empty(n, dtype=np.int64)
    cur = first
    used[cur] = True
    t[0] = cur
    for k in range(1, n):
        best = np.inf
        bc = -1
        for c in range(n):
            if not used[c] and C[cur, c] < best:
                best = C[cur, c]
                bc = c
        used[bc] = True
        t[k] = bc
        cur = bc
    return t


def neighbours(C, K):
    """(n, K) the K nearest other nodes of every node, nearest first (-1 pads when n - 1 < K)."""
    n = C.shape[0]
    k = min(K, n - 1)
    out = np.full((n, K), -1, dtype=np.int64)
    if k <= 0:
        return out
    D = np.array(C, dtype=np.float64)
    np.fill_diagonal(D, np.inf)
    part = np.argpartition(D, k - 1, axis=1)[:, :k]
    vals = np.take_along_axis(D, part, axis=1)
    o = np.argsort(vals, axis=1, kind="stable")
    out[:, :k] = np.take_along_axis(part, o, axis=1)
    return out


# ----------------------------------------------------------------------------- local search

@njit(cache=True)
def _two_opt_node(a, t, pos, C, nbr, queue, inq, qs):
    """First improving 2-opt move with a new edge (a, c), c a neighbour of a. Returns the gain
    (< 0) or 0.0."""
    n = t.shape[0]
    K = nbr.shape[1]
    for dr in range(2):
        pa = pos[a]
        b = t[(pa + 1) % n] if dr == 0 else t[(pa - 1) % n]
        dab = C[a, b]
        for kk in range(K):
            c = nbr[a, kk]
            if c < 0:
                break
            dac = C[a, c]
            if dac >= dab:
                break                           # neighbours are sorted: no later gain
            pcc = pos[c]
            d = t[(pcc + 1) % n] if dr == 0 else t[(pcc - 1) % n]
            if c == b or d == a:
                continue
            delta = dac + C[b, d] - dab - C[c, d]
            if delta < -EPS:
                if dr == 0:
                    reverse(t, pos, pos[b], pos[c])
                else:
                    reverse(t, pos, pos[c], pos[b])
                qpush(a, queue, inq, qs)
                qpush(b, queue, inq, qs)
                qpush(c, queue, inq, qs)
                qpush(d, queue, inq, qs)
                return delta
    return 0.0


@njit(cache=True)
def _or_opt_node(a, t, pos, C, nbr, queue, inq, qs, tmp):
    """Best or-opt move of a segment of 1-3 nodes starting or ending at a, inserted next to a
    neighbour of one of its ends, either orientation; applied when improving. Returns the gain
    (< 0) or 0.0."""
    n = t.shape[0]
    K = nbr.shape[1]
    for L in range(1, 4):
        if L + 3 > n:
            break
        for back in range(2):
            if back == 1 and L == 1:
                break
            i = pos[a] if back == 0 else (pos[a] - L + 1) % n     # segment t[i..i+L-1]
            s1 = t[i]
            s2 = t[(i + L - 1) % n]
            p = t[(i - 1) % n]
            nx = t[(i + L) % n]
            g = C[p, s1] + C[s2, nx] - C[p, nx]
            if g <= EPS:
                continue
            bestd = -EPS
            bpc = -1
            brev = False
            for end in range(2):
                s = s1 if end == 0 else s2
                for kk in range(K):
                    c = nbr[s, kk]
                    if c < 0:
                        break
                    if C[s, c] >= g:
                        break
                    pcc = pos[c]
                    if (pcc - i) % n < L:
                        continue                       # c inside the segment
                    for side in range(2):
                        q1 = pcc if side == 0 else (pcc - 1) % n     # between q1 and q1 + 1
                        if (q1 - i) % n < L or ((q1 + 1) % n - i) % n < L:
                            continue
                        u = t[q1]
                        w = t[(q1 + 1) % n]
                        duw = C[u, w]
                        f = C[u, s1] + C[s2, w]
                        r = C[u, s2] + C[s1, w]
                        dlt = min(f, r) - duw - g
                        if dlt < bestd:
                            bestd = dlt
                            bpc = q1
                            brev = r < f
            if bpc >= 0:
                u = t[bpc]
                w = t[(bpc + 1) % n]
                move_segment(t, pos, i, L, bpc, brev, tmp)
                for c in (p, nx, s1, s2, u, w):
                    qpush(c, queue, inq, qs)
                return bestd
    return 0.0


@njit(cache=True)
def _succ(t, pos, x, dr):
    n = t.shape[0]
    return t[(pos[x] + dr) % n]


@njit(cache=True)
def _rev_path(t, pos, u, v, dr):
    """Reverse the path from u forward (direction dr) to v."""
    if dr == 1:
        reverse(t, pos, pos[u], pos[v])
    else:
        reverse(t, pos, pos[v], pos[u])


@njit(cache=True)
def _lk_node(t1, t, pos, C, nbr, queue, inq, qs, breadth, c3, c4, nc, ci, dirs, G, D, T2):
    """Lin-Kernighan-style chain of 2-opt moves from t1 (both tour directions): with
    t2 = succ(t1), a neighbour t3 of t2 with positive partial gain and t4 = pred(t3), the path
    t2..t4 is reversed (edges t1-t2, t4-t3 out, t2-t3, t1-t4 in); the chain goes on from
    t2 := t4, up to breadth.shape[0] steps with breadth[L] alternatives at step L (best first by
    |t3 t4| - |t2 t3|). The first tour of the chain that is shorter is kept; otherwise every
    reversal is undone. Edges added by the chain are not removed again. Returns the gain (< 0)
    or 0.0."""
    maxd = breadth.shape[0]
    K = nbr.shape[1]
    for dr0 in range(2):
        dirs[0] = 1 if dr0 == 0 else -1
        T2[0] = _succ(t, pos, t1, dirs[0])
        G[0] = C[t1, T2[0]]
        D[0] = 0.0
        L = 0
        fresh = True
        while True:
            if fresh:                       # candidate list of level L
                t2 = T2[L]
                dr = dirs[L]
                nc[L] = 0
                ci[L] = 0
                B = breadth[L]
                for kk in range(K):
                    x3 = nbr[t2, kk]
                    if x3 < 0:
                        break
                    g = G[L] - C[t2, x3]
                    if g <= EPS:
                        break
                    if x3 == t1:
                        continue
                    x4 = _succ(t, pos, x3, -dr)
                    if x4 == t2:
                        continue
                    tabu = False
                    for q in range(L):       # (x3, x4) added earlier as (T2[q], c3[q, ci-1])
                        y3 = c3[q, ci[q] - 1]
                        if (T2[q] == x3 and y3 == x4) or (T2[q] == x4 and y3 == x3):
                            tabu = True
                            break
                    if tabu:
                        continue
                    val = C[x3, x4] - C[t2, x3]
                    # insertion into the sorted top-B list
                    k = nc[L]
                    if k < B:
                        nc[L] += 1
                    elif val <= C[c3[L, B - 1], c4[L, B - 1]] - C[t2, c3[L, B - 1]]:
                        continue
                    else:
                        k = B - 1
                    while k > 0 and val > C[c3[L, k - 1], c4[L, k - 1]] - C[t2, c3[L, k - 1]]:
                        c3[L, k] = c3[L, k - 1]
                        c4[L, k] = c4[L, k - 1]
                        k -= 1
                    c3[L, k] = x3
                    c4[L, k] = x4
                fresh = False
            if ci[L] >= nc[L]:              # level exhausted: undo the move that led here
                if L == 0:
                    break
                L -= 1
                # the move of level L made succ(t1) = T2[L + 1]; reverse it back
                _rev_path(t, pos, T2[L + 1], T2[L], dirs[L + 1])
                if _succ(t, pos, t1, dirs[L]) != T2[L]:
                    dirs[L] = -dirs[L]
                continue
            x3 = c3[L, ci[L]]
            x4 = c4[L, ci[L]]
            ci[L] += 1
            t2 = T2[L]
            dr = dirs[L]
            delta = C[t1, x4] + C[t2, x3] - C[t1, t2] - C[x3, x4]
            _rev_path(t, pos, t2, x4, dr)
            ndr = dr if _succ(t, pos, t1, dr) == x4 else -dr
            dtot = D[L] + delta
            if dtot < -EPS:                  # shorter tour: keep the chain
                qpush(t1, queue, inq, qs)
                for q in range(L + 1):
                    qpush(T2[q], queue, inq, qs)
                    qpush(c3[q, ci[q] - 1], queue, inq, qs)
                    qpush(c4[q, ci[q] - 1], queue, inq, qs)
                return dtot
            if L + 1 < maxd:
                L += 1
                dirs[L] = ndr
                T2[L] = x4
                G[L] = G[L - 1] - C[t2, x3] + C[x3, x4]
                D[L] = dtot
                fresh = True
            else:                            # deepest level: undo this move, next candidate
                _rev_path(t, pos, x4, t2, ndr)
                if _succ(t, pos, t1, dr) != t2:
                    dirs[L] = -dr
    return 0.0


@njit(cache=True)
def _local_search(t, pos, C, nbr, queue, inq, qs, tmp, breadth, w):
    """2-opt, or-opt, then the LK-style chain (when breadth is not empty) until the queue is
    empty. w = the chain's work arrays (_lk_work). Returns the total gain (<= 0)."""
    n = t.shape[0]
    c3, c4, nc, ci, dirs, G, D, T2 = w
    total = 0.0
    while qs[1] > 0:
        a = queue[qs[0]]
        qs[0] = (qs[0] + 1) % n
        qs[1] -= 1
        inq[a] = False
        d = _two_opt_node(a, t, pos, C, nbr, queue, inq, qs)
        if d < 0.0:
            total += d
            continue
        d = _or_opt_node(a, t, pos, C, nbr, queue, inq, qs, tmp)
        if d < 0.0:
            total += d
            continue
        if breadth.shape[0] > 1:
            total += _lk_node(a, t, pos, C, nbr, queue, inq, qs, breadth, c3, c4, nc, ci, dirs,
                              G, D, T2)
    return total


@njit(cache=True)
def _lk_work(breadth):
    d = max(1, breadth.shape[0])
    b = 1
    for x in breadth:
        b = max(b, x)
    return (np.empty((d, b), dtype=np.int64), np.empty((d, b), dtype=np.int64),
            np.zeros(d, dtype=np.int64), np.zeros(d, dtype=np.int64),
            np.zeros(d, dtype=np.int64), np.zeros(d), np.zeros(d), np.zeros(d, dtype=np.int64))


@njit(cache=True)
def _double_bridge(t, pos, C, queue, inq, qs, i, lb, lc, tmp):
    """... a | B | C | d ... -> ... a | C | B | d ... with B the lb nodes from position i and C
    the lc nodes after it (circular); the six end nodes go to the queue. Returns the cost
    change."""
    n = t.shape[0]
    a = t[(i - 1) % n]
    b1 = t[i]
    b2 = t[(i + lb - 1) % n]
    c1 = t[(i + lb) % n]
    c2 = t[(i + lb + lc - 1) % n]
    d = t[(i + lb + lc) % n]
    delta = C[a, c1] + C[c2, b1] + C[b2, d] - C[a, b1] - C[b2, c1] - C[c2, d]
    swap_adjacent(t, pos, i, lb, lc, tmp)
    for c in (a, b1, b2, c1, c2, d):
        qpush(c, queue, inq, qs)
    return delta


@njit(cache=True)
def _kick(t, pos, C, queue, inq, qs, maxw, rs, tmp):
    """Random double bridge on a window: ... a | B | C | d ... -> ... a | C | B | d ...
    (segments of 1..maxw nodes). Returns the cost change."""
    n = t.shape[0]
    lb = 1 + _rand(rs, maxw)
    lc = 1 + _rand(rs, maxw)
    i = _rand(rs, n)                             # B starts at position i
    if lb + lc + 2 > n:
        return 0.0
    return _double_bridge(t, pos, C, queue, inq, qs, i, lb, lc, tmp)


@njit(cache=True)
def _geo_kick(t, pos, C, nbr, queue, inq, qs, rs, tmp):
    """Double bridge between three spatially close points: a random node v, a random neighbour
    w of v and a random neighbour x of w (candidate lists); with the three cut positions
    p1 < p2 < p3 (after each node) the segments t[p1+1..p2] and t[p2+1..p3] swap places.
    Returns the cost change (0.0 when the three positions are not distinct)."""
    n = t.shape[0]
    K = nbr.shape[1]
    v = _rand(rs, n)
    w = nbr[v, _rand(rs, K)]
    if w < 0:
        return 0.0
    x = nbr[w, _rand(rs, K)]
    if x < 0 or x == v:
        return 0.0
    p1, p2, p3 = pos[v], pos[w], pos[x]
    if p1 > p2:
        p1, p2 = p2, p1
    if p2 > p3:
        p2, p3 = p3, p2
    if p1 > p2:
        p1, p2 = p2, p1
    if p3 - p1 < 2 or p2 == p1 or p3 == p2:
        return 0.0
    if t[(p3 + 1) % n] == t[p1]:
        return 0.0
    return _double_bridge(t, pos, C, queue, inq, qs, p1 + 1, p2 - p1, p3 - p2, tmp)


@njit(cache=True)
def _full_ls(t, pos, C, nbr, breadth):
    n = t.shape[0]
    queue = t.copy()
    inq = np.ones(n, dtype=np.bool_)
    qs = np.array([0, n], dtype=np.int64)
    tmp = np.empty(n, dtype=np.int64)
    return _local_search(t, pos, C, nbr, queue, inq, qs, tmp, breadth, _lk_work(breadth))


@njit(cache=True)
def _urand(rs):
    """Uniform float in [0, 1)."""
    return _rand(rs, 1 << 40) / float(1 << 40)


@njit(cache=True)
def _ils_batch(C, nbr, t, pos, best, state, n_iter, rs, maxw, target, stall, geo, breadth):
    """n_iter kick + local search iterations. state = [current cost, best cost, iterations,
    iteration of the last improvement, best cost of this trial, iterations since it improved];
    t / pos = the current tour, best = the best tour. A kick is kept when the tour is not
    worse after the local search, else undone; after ``stall`` iterations without a better tour in the trial (0 = never) a new trial starts from a
    nearest-neighbour tour. Stops early when the best cost reaches target."""
    n = t.shape[0]
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    qs = np.zeros(2, dtype=np.int64)
    tmp = np.empty(n, dtype=np.int64)
    save = t.copy()
    w = _lk_work(breadth)
    for _ in range(n_iter):
        if state[1] <= target:
            break
        if stall > 0 and state[5] >= stall:
            t[:] = _nearest_neighbour(C, _rand(rs, n))
            for k in range(n):
                pos[t[k]] = k
            _full_ls(t, pos, C, nbr, breadth)
            save[:] = t
            state[0] = _tour_cost(t, C)
            state[4] = state[0]
            state[5] = 0.0
        if geo > 0.0 and _urand(rs) < geo:
            dk = _geo_kick(t, pos, C, nbr, queue, inq, qs, rs, tmp)
        else:
            dk = _kick(t, pos, C, queue, inq, qs, maxw, rs, tmp)
        dl = _local_search(t, pos, C, nbr, queue, inq, qs, tmp, breadth, w)
        state[2] += 1.0
        state[5] += 1.0
        dlt = dk + dl
        if dlt <= 0.0:
            save[:] = t
            state[0] += dlt
            if state[0] < state[4] - EPS * (1.0 + abs(state[4])):
                state[0] = _tour_cost(t, C)          # exact value, no drift from the deltas
                state[4] = state[0]
                state[5] = 0.0
                if state[0] < state[1] - EPS * (1.0 + abs(state[1])):
                    state[1] = state[0]
                    state[3] = state[2]
                    best[:] = t
        else:
            t[:] = save
            for k in range(n):
                pos[t[k]] = k
    return 0


# ----------------------------------------------------------------------------- driver

def applicable(problem: GTSPProblem) -> bool:
    """Closed tour, singleton clusters, no precedences, symmetric cost."""
    return (problem.closed and not problem.precedences
            and all(len(c) == 1 for c in problem.clusters) and problem.is_symmetric())


def _seed_state(seed: int) -> np.ndarray:
    s = np.random.SeedSequence(int(seed)).generate_state(1, np.uint64)
    if s[0] == 0:
        s[0] = np.uint64(0x9E3779B97F4A7C15)
    return s


def ils(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
        max_iterations: int | None = None, target: float | None = None,
        params: ILSParams = ILSParams()):
    """Iterated 2-opt / or-opt local search for a closed symmetric TSP (``params``: ILSParams).

    Returns (tour, objective, stats) with the tour starting at the start cluster's node when one
    is given. Stops at the first of: time_limit (s), max_iterations kicks, or the best tour
    reaching ``target``. Raises ValueError when the problem is not ``applicable``.
    """
    t0 = time.perf_counter()
    if not isinstance(params, ILSParams):
        raise TypeError("params must be an ILSParams")
    if not applicable(problem):
        raise ValueError("ils needs a closed symmetric TSP (singleton clusters, no precedences)")
    node = np.array([c[0] for c in problem.clusters], dtype=np.int64)    # cluster -> node
    n = len(node)
    if n <= 3:
        tour = [int(v) for v in node]
        if problem.start_cluster is not None:
            s = problem.start_cluster
            tour = tour[s:] + tour[:s]
        return tour, problem.tour_cost(tour), {"iterations": 0, "time_limit_hit": False}
    C = np.ascontiguousarray(problem.cost[np.ix_(node, node)])
    nbr = neighbours(C, params.k_neighbours)
    rs = _seed_state(seed)
    t = _nearest_neighbour(C, int(_rand(rs, n)))
    pos = np.empty(n, dtype=np.int64)
    pos[t] = np.arange(n)
    breadth = np.asarray(params.lk_breadth, dtype=np.int64)
    _full_ls(t, pos, C, nbr, breadth)
    cur = _tour_cost(t, C)
    best = t.copy()
    state = np.array([cur, cur, 0.0, 0.0, cur, 0.0])
    stall = int(params.stall)
    maxw = max(1, min(params.kick_max, (n - 2) // 2))
    tgt = -np.inf if target is None else float(target) + 1e-9
    batch = 64
    time_hit = False
    t_best = time.perf_counter() - t0
    while True:
        if state[1] <= tgt:
            break
        if max_iterations is not None and state[2] >= max_iterations:
            break
        if time.perf_counter() - t0 >= time_limit:
            time_hit = True
            break
        nb = batch if max_iterations is None else int(min(batch, max_iterations - state[2]))
        tb = time.perf_counter()
        b_before = state[1]
        _ils_batch(C, nbr, t, pos, best, state, nb, rs, maxw, tgt, stall, params.geo, breadth)
        now = time.perf_counter()
        if state[1] < b_before:
            t_best = now - t0
        dt = now - tb
        # batches of ~10-40 ms: the time limit is kept and the Python overhead stays small
        if dt < 0.01:
            batch = min(2 * batch, 1 << 22)
        elif dt > 0.04 and batch > 1:
            batch //= 2
    tour = [int(v) for v in node[best]]
    if problem.start_cluster is not None:
        k = tour.index(int(node[problem.start_cluster]))
        tour = tour[k:] + tour[:k]
    stats = {"iterations": int(state[2]), "last_improvement": int(state[3]),
             "seconds_to_best": round(t_best, 4), "time_limit_hit": time_hit}
    return tour, problem.tour_cost(tour), stats


def compile_kernels():
    """Run every kernel once on a tiny instance so numba compiles (or loads) them."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, (12, 2))
    D = np.floor(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + 0.5)
    ils(GTSPProblem(D, [[v] for v in range(12)]), time_limit=5.0, max_iterations=20)
