"""Sequential ordering (SOP): iterated local search with the SOP-3-exchange (Gambardella & Dorigo 2000).

The problem is turned into a Hamiltonian path over N nodes with both end nodes fixed:

* position 0 is the start node (the start cluster's node, or a virtual source with zero cost to
  every node when the start is free);
* position N-1 is a virtual sink: arc cost 0 into it for an open path, cost[v, start] for a closed
  tour (so the return arc is counted).

Local search: the path-preserving 3-exchange that swaps two adjacent segments
``h | L = seq[h+1..i] | R = seq[i+1..j] | j+1``  ->  ``h | R | L | j+1`` (no segment is reversed, so
the move costs O(1) to evaluate on asymmetric matrices). The lexicographic search fixes h, grows L one
node at a time and, for each L, grows R one node at a time. Precedence feasibility is kept by
labelling: every direct successor of a node of L gets the label of the current h; R cannot contain a
labelled node, and once R reaches one every longer R is infeasible too (the inner loop breaks). Only
pairs (x in L, y in R) change their relative order, and a violated transitive precedence implies a
violated direct one among those pairs, so the direct precedence lists suffice. First improvement.

Perturbation: a random double bridge on a short window (A B C D -> A C B D ... with precedence
check), one to three of them; acceptance when not worse than the current path (plateaus of equal cost
are common: many zero-cost arcs); return to the best path after a stall, and a fresh randomized
greedy construction after a longer stall. Every iteration reseeds numba's generator with seed +
iteration number, so a run stopped by an iteration budget or a target is deterministic for a seed.

Small instances (Held-Karp DP of <= 2^22 states) are solved exactly by ``held_karp`` instead.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.sequencing.params import SOPParams
from robocell.sequencing.problem import GTSPProblem

EPS = 1e-9


@njit(cache=True)
def _path_cost(seq, C):
    c = 0.0
    for k in range(seq.shape[0] - 1):
        c += C[seq[k], seq[k + 1]]
    return c


@njit(cache=True)
def _rotate(seq, tmp, h, i, j):
    """seq[h+1..j] = R + L with L = seq[h+1..i], R = seq[i+1..j]."""
    k = 0
    for q in range(i + 1, j + 1):
        tmp[k] = seq[q]
        k += 1
    for q in range(h + 1, i + 1):
        tmp[k] = seq[q]
        k += 1
    for q in range(k):
        seq[h + 1 + q] = tmp[q]


@njit(cache=True)
def _push(x, stack, instack, top):
    if not instack[x]:
        instack[x] = True
        stack[top] = x
        top += 1
    return top


@njit(cache=True)
def _apply(seq, pos, tmp, h, i, j, stack, instack, top):
    _rotate(seq, tmp, h, i, j)
    for q in range(h + 1, j + 1):
        pos[seq[q]] = q
    for q in (h, h + 1, h + 1 + j - i - 1, h + 1 + j - i, j, j + 1):
        top = _push(seq[q], stack, instack, top)
    return top


@njit(cache=True)
def _sop3(seq, pos, C, sptr, slist, pptr, plist, mark, stamp, tmp, stack, instack, top):
    """SOP-3-exchange local search to a local optimum, driven by a stack of nodes to examine
    (the "don't push" stack of Gambardella & Dorigo): for a node x at position p, the forward
    search with h = p and the backward search with j + 1 = p. Returns (gain <= 0, stamp)."""
    N = seq.shape[0]
    total = 0.0
    while top > 0:
        top -= 1
        x = stack[top]
        instack[x] = False
        p = pos[x]
        done = False
        # forward: h = p, L = seq[p+1..i] grows, R = seq[i+1..j] grows; label successors of L
        if p <= N - 4:
            h = p
            stamp += 1
            hn = seq[h]
            l1 = seq[h + 1]
            c_hl = C[hn, l1]
            tol = -EPS * (1.0 + abs(c_hl))
            for i in range(h + 1, N - 2):
                li = seq[i]
                for k in range(sptr[li], sptr[li + 1]):
                    mark[slist[k]] = stamp
                r1 = seq[i + 1]
                if mark[r1] == stamp:
                    continue
                base = C[hn, r1] - c_hl - C[li, r1]
                for j in range(i + 1, N - 1):
                    y = seq[j]
                    if mark[y] == stamp:
                        break
                    nj = seq[j + 1]
                    d = base + C[y, l1] + C[li, nj] - C[y, nj]
                    if d < tol:
                        top = _apply(seq, pos, tmp, h, i, j, stack, instack, top)
                        total += d
                        done = True
                        break
                if done:
                    break
        # backward: j + 1 = p, R = seq[i+1..j] grows to the left, L = seq[h+1..i] grows to the
        # left; label predecessors of R
        if not done and p >= 3:
            j = p - 1
            stamp += 1
            nj = seq[p]
            rj = seq[j]
            c_rn = C[rj, nj]
            tol = -EPS * (1.0 + abs(c_rn))
            for i in range(j - 1, 0, -1):
                r1 = seq[i + 1]
                for k in range(pptr[r1], pptr[r1 + 1]):
                    mark[plist[k]] = stamp
                li = seq[i]
                if mark[li] == stamp:
                    continue
                base = C[li, nj] - c_rn - C[li, r1]
                for h in range(i - 1, -1, -1):
                    l1 = seq[h + 1]
                    if mark[l1] == stamp:
                        break
                    hn = seq[h]
                    d = base + C[hn, r1] + C[rj, l1] - C[hn, l1]
                    if d < tol:
                        top = _apply(seq, pos, tmp, h, i, j, stack, instack, top)
                        total += d
                        done = True
                        break
                if done:
                    break
        if done:
            top = _push(x, stack, instack, top)
    return total, stamp


@njit(cache=True)
def _full_ls(seq, C, sptr, slist, pptr, plist, mark, stamp):
    N = seq.shape[0]
    pos = np.empty(N, dtype=np.int64)
    stack = np.empty(N, dtype=np.int64)
    instack = np.zeros(N, dtype=np.bool_)
    tmp = np.empty(N, dtype=np.int64)
    top = 0
    for q in range(N - 1, -1, -1):
        pos[seq[q]] = q
        top = _push(seq[q], stack, instack, top)
    return _sop3(seq, pos, C, sptr, slist, pptr, plist, mark, stamp, tmp, stack, instack, top)


@njit(cache=True)
def _construct(seq, C, sptr, slist, npred0, noise):
    """Randomized greedy: from the last placed node, the cheapest available node (all direct
    predecessors placed), cost perturbed by a relative noise. seq[0] and seq[N-1] are fixed."""
    N = seq.shape[0]
    npred = npred0.copy()
    placed = np.zeros(N, dtype=np.bool_)
    placed[seq[0]] = True
    placed[seq[N - 1]] = True
    s0 = seq[0]
    for k in range(sptr[s0], sptr[s0 + 1]):
        npred[slist[k]] -= 1
    cur = s0
    for pos in range(1, N - 1):
        best = np.inf
        bv = -1
        for v in range(N):
            if placed[v] or npred[v] > 0:
                continue
            val = C[cur, v]
            if noise > 0.0:
                val = val * (1.0 + noise * np.random.random()) + noise * np.random.random()
            if val < best:
                best = val
                bv = v
        if bv < 0:
            return False
        seq[pos] = bv
        placed[bv] = True
        for k in range(sptr[bv], sptr[bv + 1]):
            npred[slist[k]] -= 1
        cur = bv
    return True


@njit(cache=True)
def _kick(seq, sptr, slist, pos, tmp, maxlen):
    """Random precedence-feasible double bridge on a window: A B C -> C B A inside
    seq[h+1 .. h+w] (segments moved, not reversed; B may be empty). pos is kept up to date.
    Returns (h, w), h = -1 when no feasible kick was found."""
    N = seq.shape[0]
    for _ in range(50):
        la = 1 + np.random.randint(maxlen)
        lb = np.random.randint(maxlen + 1)
        lc = 1 + np.random.randint(maxlen)
        w = la + lb + lc
        if w > N - 2:
            continue
        h = np.random.randint(N - 1 - w)        # window seq[h+1 .. h+w], h+w <= N-2
        k = 0
        for q in range(h + 1 + la + lb, h + 1 + w):
            tmp[k] = seq[q]
            k += 1
        for q in range(h + 1 + la, h + 1 + la + lb):
            tmp[k] = seq[q]
            k += 1
        for q in range(h + 1, h + 1 + la):
            tmp[k] = seq[q]
            k += 1
        for q in range(w):
            pos[tmp[q]] = h + 1 + q
        ok = True
        for q in range(w):
            x = tmp[q]
            for kk in range(sptr[x], sptr[x + 1]):
                if pos[slist[kk]] <= h + 1 + q:
                    ok = False
                    break
            if not ok:
                break
        if not ok:
            for q in range(h + 1, h + 1 + w):
                pos[seq[q]] = q
            continue
        for q in range(w):
            seq[h + 1 + q] = tmp[q]
        return h, w
    return -1, 0


@njit(cache=True)
def _ils_batch(C, sptr, slist, pptr, plist, npred0, cur, best, state, n_iter, seed, stall_back,
               stall_restart, target, max_it, kick_max):
    """Up to n_iter ILS iterations. state = [cur_cost, best_cost, since_best, iterations, stamp,
    since_restart]."""
    N = cur.shape[0]
    tmp = np.empty(N, dtype=np.int64)
    pos = np.empty(N, dtype=np.int64)
    mark = np.zeros(N, dtype=np.int64)
    stack = np.empty(N, dtype=np.int64)
    instack = np.zeros(N, dtype=np.bool_)
    stamp = int(state[4])
    cand = np.empty(N, dtype=np.int64)
    maxlen = max(1, min(kick_max, (N - 2) // 3))
    for _ in range(n_iter):
        if state[1] <= target or (max_it > 0 and state[3] >= max_it):
            break
        np.random.seed(seed + int(state[3]))
        if state[5] >= stall_restart:
            # fresh randomized construction
            cand[0] = cur[0]
            cand[N - 1] = cur[N - 1]
            if _construct(cand, C, sptr, slist, npred0, 0.1 + 0.5 * np.random.random()):
                g, stamp = _full_ls(cand, C, sptr, slist, pptr, plist, mark, stamp)
                cur[:] = cand
                state[0] = _path_cost(cand, C)
            state[5] = 0.0
        else:
            back = state[2] > 0 and state[2] % stall_back == 0
            if back:
                cand[:] = best
                cc = state[1]
            else:
                cand[:] = cur
                cc = state[0]
            for q in range(N):
                pos[cand[q]] = q
            nk = 1 + np.random.randint(3)
            top = 0
            for _k in range(nk):
                h, w = _kick(cand, sptr, slist, pos, tmp, maxlen)
                if h >= 0:
                    for q in range(h, h + w + 2):
                        top = _push(cand[q], stack, instack, top)
            g, stamp = _sop3(cand, pos, C, sptr, slist, pptr, plist, mark, stamp, tmp, stack,
                             instack, top)
            new = _path_cost(cand, C)
            if back or new <= cc + EPS * (1.0 + abs(cc)):
                cur[:] = cand
                state[0] = new
        if state[0] < state[1] - EPS * (1.0 + abs(state[1])):
            best[:] = cur
            state[1] = state[0]
            state[2] = 0.0
            state[5] = 0.0
        else:
            state[2] += 1.0
            state[5] += 1.0
        state[3] += 1.0
    state[4] = stamp
    return 0


def _augment(problem: GTSPProblem):
    """(C, start index, sink index, node map) of the fixed-ends path model, or None if the
    problem is not a singleton-cluster ordering problem."""
    if any(len(c) != 1 for c in problem.clusters):
        return None
    n = problem.num_nodes
    s = problem.start_cluster
    if problem.closed and s is None:
        return None
    node = np.array([c[0] for c in problem.clusters], dtype=np.int64)   # cluster -> node
    virtual_start = s is None
    N = n + 1 + (1 if virtual_start else 0)
    C = np.zeros((N, N))
    C[:n, :n] = problem.cost[np.ix_(node, node)]        # indexed by cluster
    sink = N - 1
    if problem.closed:
        C[:n, sink] = problem.cost[node, node[s]]
    src = n if virtual_start else s
    np.fill_diagonal(C, 0.0)
    return C, src, sink, node, virtual_start


def _adjacency(N, pairs):
    lists = [[] for _ in range(N)]
    for a, b in pairs:
        lists[a].append(b)
    ptr = np.zeros(N + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(x) for x in lists])
    flat = np.asarray([y for x in lists for y in x], dtype=np.int64)
    return ptr, flat


def sop_ils(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
            max_iterations: int | None = None, target: float | None = None,
            params: SOPParams = SOPParams()):
    """Iterated SOP-3-exchange search. Returns (tour, objective, stats) or None when the problem
    has non-singleton clusters (or a closed tour without start): use lns then. ``params``:
    SOPParams."""
    t0 = time.perf_counter()
    if not isinstance(params, SOPParams):
        raise TypeError("params must be a SOPParams")
    aug = _augment(problem)
    if aug is None:
        return None
    C, src, sink, node, virtual_start = aug
    N = C.shape[0]
    n = problem.num_clusters
    sptr, slist = _adjacency(N, [(a, b) for a, b in problem.precedences])
    pptr, plist = _adjacency(N, [(b, a) for a, b in problem.precedences])
    npred0 = np.zeros(N, dtype=np.int64)
    for a, b in problem.precedences:
        npred0[b] += 1
    if n == 1:
        return [int(node[0])], 0.0, {"iterations": 0}
    cur = np.empty(N, dtype=np.int64)
    cur[0], cur[-1] = src, sink
    _seed_numba(seed)
    if not _construct(cur, C, sptr, slist, npred0, 0.0):
        return None
    stamp = 0
    g, stamp = _full_ls(cur, C, sptr, slist, pptr, plist, np.zeros(N, dtype=np.int64), stamp)
    cc = _path_cost(cur, C)
    best = cur.copy()
    state = np.array([cc, cc, 0.0, 0.0, float(stamp), 0.0])
    stall_back = max(50, 2 * N)
    stall_restart = max(2000, 40 * N)
    tgt = -np.inf if target is None else float(target) + 1e-9
    batch = 8
    time_hit = False
    while True:
        if state[1] <= tgt:
            break
        if max_iterations is not None and state[3] >= max_iterations:
            break
        if time.perf_counter() - t0 >= time_limit:
            time_hit = True
            break
        tb = time.perf_counter()
        nb = batch if max_iterations is None else int(min(batch, max_iterations - state[3]))
        _ils_batch(C, sptr, slist, pptr, plist, npred0, cur, best, state, nb, seed * 1_000_003,
                   stall_back, stall_restart, tgt, int(max_iterations or 0), params.kick_max)
        dt = time.perf_counter() - tb
        if dt < 0.01:
            batch = min(2 * batch, 1 << 20)
        elif dt > 0.04 and batch > 1:
            batch //= 2
    path = [int(v) for v in best[1:-1]] if virtual_start else [int(v) for v in best[:-1]]
    tour = [int(node[c]) for c in path]
    stats = {"iterations": int(state[3]), "time_limit_hit": time_hit}
    return tour, problem.tour_cost(tour), stats


@njit(cache=True)
def _seed_numba(seed):
    np.random.seed(seed)
