"""Iterated local search for the closed symmetric TSP (singleton clusters, no precedences).

The GLNS-style ``lns`` removes and re-inserts clusters, an O(m^2) step per iteration that is the
right tool for GTSP but slow for a pure TSP. Here every iteration is a small local change:

* Tour: an array of nodes and the position of every node. A 2-opt reversal touches the shorter
  side of the cycle (the cost is symmetric, so either side gives the same cycle).
* Local search driven by a FIFO queue of nodes (don't-look bits: a node is examined again only
  when one of its tour edges changed), with the K nearest neighbours of every node as candidates
  (K = ``K_NEIGHBOURS``):
  - 2-opt, in the successor and the predecessor direction, first improvement;
  - or-opt: the segment of 1-3 nodes starting or ending at the node, moved next to a neighbour of
    one of its end nodes, in the better orientation (best move over the candidates).
* Kick: a double bridge on a short window (``... a | B | C | d ...`` -> ``... a | C | B | d ...``,
  segments of 1..``KICK_MAX`` nodes starting at a random position), the local search then starts
  from the six end nodes only.
* Acceptance: the new tour is kept when it is not worse than the current one (plateaus are walked
  on), else the kick is undone. No restarts.

The random numbers come from a xorshift generator whose state is carried from one compiled batch
to the next, so for a seed the run is the same whatever the batch sizes: a run stopped by an
iteration budget or a target value is deterministic; a run stopped by the time limit is not.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.sequencing.problem import GTSPProblem

K_NEIGHBOURS = 10
KICK_MAX = 50              # longest segment of a double-bridge kick
TEMP = 0.0                 # annealing temperature, in mean tour edges
GEO = 0.5                  # share of kicks that are geometric (_geo_kick)
STALL = 20000                  # iterations without improvement before a new trial (0 = never)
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


@njit(cache=True)
def _reverse(t, pos, i, j):
    """Reverse the tour path from position i forward to position j (circular); the shorter of
    the path and its complement is reversed (the same cycle for a symmetric cost)."""
    n = t.shape[0]
    ln = (j - i) % n + 1
    if 2 * ln > n:
        i, j = (j + 1) % n, (i - 1) % n
        ln = n - ln
    for _ in range(ln // 2):
        a = t[i]
        b = t[j]
        t[i] = b
        pos[b] = i
        t[j] = a
        pos[a] = j
        i = (i + 1) % n
        j = (j - 1) % n


@njit(cache=True)
def _move_segment(t, pos, i, L, pc, rev, tmp):
    """Move the segment at positions i..i+L-1 between positions pc and pc+1 (circular), reversed
    when rev. pc is outside the segment and pc + 1 != i."""
    n = t.shape[0]
    for k in range(L):
        tmp[k] = t[(i + k) % n]
    nf = (pc - (i + L - 1)) % n            # nodes between the segment end and pc (forward)
    nb = n - L - nf                        # nodes from pc+1 back to the segment start
    if nf <= nb:
        for k in range(nf):
            dst = (i + k) % n
            t[dst] = t[(i + L + k) % n]
            pos[t[dst]] = dst
        base = (i + nf) % n
    else:
        for k in range(nb):
            dst = (i + L - 1 - k) % n
            t[dst] = t[(i - 1 - k) % n]
            pos[t[dst]] = dst
        base = (i - nb) % n
    for k in range(L):
        c = tmp[L - 1 - k] if rev else tmp[k]
        q = (base + k) % n
        t[q] = c
        pos[c] = q


@njit(cache=True)
def _push(c, queue, inq, qs):
    """qs = [head, count]; circular FIFO of nodes, each at most once."""
    if not inq[c]:
        n = queue.shape[0]
        queue[(qs[0] + qs[1]) % n] = c
        qs[1] += 1
        inq[c] = True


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
                    _reverse(t, pos, pos[b], pos[c])
                else:
                    _reverse(t, pos, pos[c], pos[b])
                _push(a, queue, inq, qs)
                _push(b, queue, inq, qs)
                _push(c, queue, inq, qs)
                _push(d, queue, inq, qs)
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
                _move_segment(t, pos, i, L, bpc, brev, tmp)
                for c in (p, nx, s1, s2, u, w):
                    _push(c, queue, inq, qs)
                return bestd
    return 0.0


@njit(cache=True)
def _local_search(t, pos, C, nbr, queue, inq, qs, tmp):
    """2-opt + or-opt until the queue is empty. Returns the total gain (<= 0)."""
    n = t.shape[0]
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
        total += d
    return total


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
    a = t[(i - 1) % n]
    b1 = t[i]
    b2 = t[(i + lb - 1) % n]
    c1 = t[(i + lb) % n]
    c2 = t[(i + lb + lc - 1) % n]
    d = t[(i + lb + lc) % n]
    delta = C[a, c1] + C[c2, b1] + C[b2, d] - C[a, b1] - C[b2, c1] - C[c2, d]
    for k in range(lc):
        tmp[k] = t[(i + lb + k) % n]
    for k in range(lb):
        tmp[lc + k] = t[(i + k) % n]
    for k in range(lb + lc):
        q = (i + k) % n
        t[q] = tmp[k]
        pos[tmp[k]] = q
    for c in (a, b1, b2, c1, c2, d):
        _push(c, queue, inq, qs)
    return delta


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
    a = t[p1]
    b1 = t[p1 + 1]
    b2 = t[p2]
    c1 = t[p2 + 1]
    c2 = t[p3]
    d = t[(p3 + 1) % n]
    if d == a:
        return 0.0
    delta = C[a, c1] + C[c2, b1] + C[b2, d] - C[a, b1] - C[b2, c1] - C[c2, d]
    lb = p2 - p1
    lc = p3 - p2
    for k in range(lc):
        tmp[k] = t[p2 + 1 + k]
    for k in range(lb):
        tmp[lc + k] = t[p1 + 1 + k]
    for k in range(lb + lc):
        q = p1 + 1 + k
        t[q] = tmp[k]
        pos[tmp[k]] = q
    for c in (a, b1, b2, c1, c2, d):
        _push(c, queue, inq, qs)
    return delta


@njit(cache=True)
def _full_ls(t, pos, C, nbr):
    n = t.shape[0]
    queue = t.copy()
    inq = np.ones(n, dtype=np.bool_)
    qs = np.array([0, n], dtype=np.int64)
    tmp = np.empty(n, dtype=np.int64)
    return _local_search(t, pos, C, nbr, queue, inq, qs, tmp)


@njit(cache=True)
def _urand(rs):
    """Uniform float in [0, 1)."""
    return _rand(rs, 1 << 40) / float(1 << 40)


@njit(cache=True)
def _ils_batch(C, nbr, t, pos, best, state, n_iter, rs, maxw, target, temp, stall, geo):
    """n_iter kick + local search iterations. state = [current cost, best cost, iterations,
    iteration of the last improvement, best cost of this trial, iterations since it improved];
    t / pos = the current tour, best = the best tour. A kick that makes the tour worse by
    delta is kept with probability exp(-delta / temp) (temp = 0: never); after ``stall``
    iterations without a better tour in the trial (0 = never) a new trial starts from a
    nearest-neighbour tour. Stops early when the best cost reaches target."""
    n = t.shape[0]
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    qs = np.zeros(2, dtype=np.int64)
    tmp = np.empty(n, dtype=np.int64)
    save = t.copy()
    for _ in range(n_iter):
        if state[1] <= target:
            break
        if stall > 0 and state[5] >= stall:
            t[:] = _nearest_neighbour(C, _rand(rs, n))
            for k in range(n):
                pos[t[k]] = k
            _full_ls(t, pos, C, nbr)
            save[:] = t
            state[0] = _tour_cost(t, C)
            state[4] = state[0]
            state[5] = 0.0
        if geo > 0.0 and _urand(rs) < geo:
            dk = _geo_kick(t, pos, C, nbr, queue, inq, qs, rs, tmp)
        else:
            dk = _kick(t, pos, C, queue, inq, qs, maxw, rs, tmp)
        dl = _local_search(t, pos, C, nbr, queue, inq, qs, tmp)
        state[2] += 1.0
        state[5] += 1.0
        dlt = dk + dl
        if dlt <= 0.0 or (temp > 0.0 and _urand(rs) < np.exp(-dlt / temp)):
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
        max_iterations: int | None = None, target: float | None = None):
    """Iterated 2-opt / or-opt local search for a closed symmetric TSP.

    Returns (tour, objective, stats) with the tour starting at the start cluster's node when one
    is given. Stops at the first of: time_limit (s), max_iterations kicks, or the best tour
    reaching ``target``. Raises ValueError when the problem is not ``applicable``.
    """
    t0 = time.perf_counter()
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
    nbr = neighbours(C, K_NEIGHBOURS)
    rs = _seed_state(seed)
    t = _nearest_neighbour(C, int(_rand(rs, n)))
    pos = np.empty(n, dtype=np.int64)
    pos[t] = np.arange(n)
    _full_ls(t, pos, C, nbr)
    cur = _tour_cost(t, C)
    best = t.copy()
    state = np.array([cur, cur, 0.0, 0.0, cur, 0.0])
    temp = TEMP * cur / n
    stall = int(STALL)
    maxw = max(1, min(KICK_MAX, (n - 2) // 2))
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
        _ils_batch(C, nbr, t, pos, best, state, nb, rs, maxw, tgt, temp, stall, GEO)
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
