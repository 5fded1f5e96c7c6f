"""Compiled kernels for R||Cmax: iterated local search and the knapsack Lagrangian probe.

P / T are (tasks, robots) time matrices; P uses 1e18 for "not allowed", T uses -1.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

BIG = 1e17


@njit(cache=True)
def _loads(P, assign):
    n, m = P.shape
    loads = np.zeros(m)
    for j in range(n):
        loads[assign[j]] += P[j, assign[j]]
    return loads


@njit(cache=True)
def _chain_step(P, assign, loads, k, best):
    """Ejection chain of length 2 off the critical robot k: task j k -> i, task l i -> h, with all
    three changed loads below `best`. First improvement; True when applied."""
    n, m = P.shape
    # tasks per robot
    cnt = np.zeros(m, dtype=np.int64)
    for j in range(n):
        cnt[assign[j]] += 1
    start = np.zeros(m + 1, dtype=np.int64)
    for i in range(m):
        start[i + 1] = start[i] + cnt[i]
    pos = start[:m].copy()
    lst = np.empty(n, dtype=np.int64)
    for j in range(n):
        lst[pos[assign[j]]] = j
        pos[assign[j]] += 1
    for q in range(start[k], start[k + 1]):
        j = lst[q]
        newk = loads[k] - P[j, k]
        if newk >= best:
            continue
        for i in range(m):
            if i == k or P[j, i] >= BIG:
                continue
            newi = loads[i] + P[j, i]
            for r in range(start[i], start[i + 1]):
                l = lst[r]
                ni = newi - P[l, i]
                if ni >= best:
                    continue
                for h in range(m):
                    if h == i or h == k or P[l, h] >= BIG:
                        continue
                    if loads[h] + P[l, h] < best:
                        loads[k] = newk
                        loads[i] = ni
                        loads[h] += P[l, h]
                        assign[j] = i
                        assign[l] = h
                        return True
    return False


@njit(cache=True)
def local_search(P, assign, loads):
    """Moves and swaps that lower the load of the critical robot below the current makespan."""
    n, m = P.shape
    eps = 1e-9
    while True:
        k = 0
        for i in range(1, m):
            if loads[i] > loads[k]:
                k = i
        cmax = loads[k]
        best = cmax - eps * max(1.0, cmax)
        bj, bi, bl = -1, -1, -1
        for j in range(n):
            if assign[j] != k:
                continue
            newk = loads[k] - P[j, k]
            for i in range(m):
                if i == k or P[j, i] >= BIG:
                    continue
                v = max(newk, loads[i] + P[j, i])
                if v < best:
                    best, bj, bi, bl = v, j, i, -1
        if bj < 0:
            for j in range(n):
                if assign[j] != k:
                    continue
                for l in range(n):
                    i = assign[l]
                    if i == k or P[j, i] >= BIG or P[l, k] >= BIG:
                        continue
                    newk = loads[k] - P[j, k] + P[l, k]
                    newi = loads[i] - P[l, i] + P[j, i]
                    v = max(newk, newi)
                    if v < best:
                        best, bj, bi, bl = v, j, i, l
        if bj < 0:
            if not _chain_step(P, assign, loads, k, best):
                return
            continue
        loads[k] -= P[bj, k]
        loads[bi] += P[bj, bi]
        assign[bj] = bi
        if bl >= 0:
            loads[bi] -= P[bl, bi]
            loads[k] += P[bl, k]
            assign[bl] = k


@njit(cache=True)
def _work_step(P, assign, loads):
    """One move or swap between any two robots that lowers the total work (sum of loads) while
    both changed loads stay strictly below the makespan (the makespan never grows). First
    improvement; returns True when a step was applied."""
    n, m = P.shape
    cmax = loads.max()
    eps = 1e-9 * max(1.0, cmax)
    lim = cmax - eps
    for j in range(n):
        a = assign[j]
        for b in range(m):
            if b == a or P[j, b] >= BIG:
                continue
            if P[j, b] < P[j, a] - eps and loads[b] + P[j, b] < lim:
                loads[a] -= P[j, a]
                loads[b] += P[j, b]
                assign[j] = b
                return True
    for j in range(n):
        a = assign[j]
        for l in range(j + 1, n):
            b = assign[l]
            if a == b or P[j, b] >= BIG or P[l, a] >= BIG:
                continue
            d = P[j, b] + P[l, a] - P[j, a] - P[l, b]
            if d >= -eps:
                continue
            na = loads[a] - P[j, a] + P[l, a]
            nb = loads[b] - P[l, b] + P[j, b]
            if na < lim and nb < lim:
                loads[a] = na
                loads[b] = nb
                assign[j] = b
                assign[l] = a
                return True
    return False


@njit(cache=True)
def vnd(P, assign, loads):
    """Critical-robot moves/swaps (local_search), then total-work-reducing moves/swaps between
    any robots below the makespan, repeated until neither improves. The makespan never grows;
    terminates because (makespan, total work) decreases lexicographically."""
    while True:
        local_search(P, assign, loads)
        if not _work_step(P, assign, loads):
            return


@njit(cache=True)
def _greedy(P, fastest):
    n, m = P.shape
    mins = np.empty(n)
    for j in range(n):
        mins[j] = P[j].min()
    order = np.argsort(-mins)
    assign = np.zeros(n, dtype=np.int64)
    loads = np.zeros(m)
    for j in order:
        bi, bv = 0, np.inf
        for i in range(m):
            if P[j, i] >= BIG:
                continue
            v = P[j, i] if fastest else loads[i] + P[j, i]
            if v < bv or (v == bv and P[j, i] < P[j, bi]):
                bi, bv = i, v
        assign[j] = bi
        loads[bi] += P[j, bi]
    return assign


@njit(cache=True)
def _least_makespan_machine(P, loads, j):
    """The allowed machine for job j that keeps the makespan lowest (ties: the shorter time)."""
    base = loads.max()
    bi, bv, bp = -1, np.inf, np.inf
    for i in range(loads.shape[0]):
        if P[j, i] >= BIG:
            continue
        v = max(base, loads[i] + P[j, i])
        if v < bv or (v == bv and P[j, i] < bp):
            bi, bv, bp = i, v, P[j, i]
    return bi


@njit(cache=True)
def _ils_rounds(P, assign, best_assign, rounds, seed, temp):
    """`rounds` iterated-greedy steps (remove a few tasks, reinsert each where the makespan grows
    least, local search; accept with a constant-temperature rule); updates arrays in place."""
    np.random.seed(seed)
    n, m = P.shape
    loads = _loads(P, assign)
    cur = loads.max()
    best = _loads(P, best_assign).max()
    saved = assign.copy()
    removed = np.empty(n, dtype=np.int64)
    for _ in range(rounds):
        saved[:] = assign
        k = np.argmax(loads)
        num = min(n, 2 + np.random.randint(5))
        cnt = 0
        for _t in range(num):
            j = np.random.randint(n)
            if np.random.random() < 0.5:  # prefer tasks of the critical robot
                for _s in range(2 * n):
                    jj = np.random.randint(n)
                    if assign[jj] == k:
                        j = jj
                        break
            dup = False
            for q in range(cnt):
                if removed[q] == j:
                    dup = True
            if dup:
                continue
            removed[cnt] = j
            cnt += 1
            loads[assign[j]] -= P[j, assign[j]]
        for q in range(cnt):
            j = removed[q]
            bi = _least_makespan_machine(P, loads, j)
            assign[j] = bi
            loads[bi] += P[j, bi]
        vnd(P, assign, loads)
        v = loads.max()
        if v <= cur + 1e-9 or np.random.random() < np.exp(-(v - cur) / temp):
            cur = v
            if v < best - 1e-9:
                best = v
                best_assign[:] = assign
        else:
            assign[:] = saved
            loads = _loads(P, assign)
    return best


def iterated_local_search(P: np.ndarray, time_limit: float, seed: int, init=None,
                          target: float = -np.inf) -> np.ndarray:
    """Best assignment (robot per task) found by greedy + iterated local search within time_limit s
    (warm start from `init` when given); stops early once the makespan is <= target (a lower
    bound: nothing better exists)."""
    t_end = time.perf_counter() + time_limit
    P = np.ascontiguousarray(P, dtype=float)
    cands = []
    starts = [None] if init is not None else [True, False]
    for fastest in starts:
        a = np.array(init, dtype=np.int64) if fastest is None else _greedy(P, fastest)
        loads = _loads(P, a)
        vnd(P, a, loads)
        cands.append((loads.max(), a))
    cands.sort(key=lambda t: t[0])
    best = cands[0][1].copy()
    cur = best.copy()
    rnd = 0
    fin = P[P < BIG]
    temp = max(1e-9, 0.01 * float(fin.mean()) if fin.size else 1.0)
    val = cands[0][0]
    tol = 1e-9 * max(1.0, abs(target)) if np.isfinite(target) else 0.0
    while val > target + tol and time.perf_counter() < t_end:
        val = _ils_rounds(P, cur, best, 50, seed * 1000003 + rnd, temp)
        rnd += 1
    return best


@njit(cache=True, inline="always")
def reach_intervals(ws, cnt, cap, iv):
    """Capacities a subset of the items ws[:cnt] can load exactly lie in the union over k of
    [sum of the k lightest, sum of the k heaviest]; writes these intervals, clipped to [0, cap]
    and merged, into iv (rows [a, b], ascending) and returns their number. When the weights are
    large beside their spread (times 1000-1100: loads near 1000 k only) the knapsack tables need
    only a fraction of the capacities."""
    s = np.sort(ws[:cnt])
    lo = 0
    hi = 0
    nv = 0
    for q in range(cnt + 1):
        if q > 0:
            lo += s[q - 1]
            hi += s[cnt - q]
        if lo > cap:
            break
        b = min(hi, cap)
        if nv > 0 and lo <= iv[nv - 1, 1] + 1:
            iv[nv - 1, 1] = max(iv[nv - 1, 1], b)
        else:
            iv[nv, 0] = lo
            iv[nv, 1] = b
            nv += 1
    return nv


@njit(cache=True, inline="always")
def _dp_cells(V, row, w, p, hi, lo):
    """One item (weight w, profit p) into the knapsack table V at the cells hi, hi - 1, ..., lo
    (lo >= w; downwards, so each item counts once); row[c]: the item is in the best set at c."""
    for c in range(hi, lo - 1, -1):
        cand = V[c - w] + p
        if cand > V[c]:
            V[c] = cand
            row[c] = True
        else:
            row[c] = False


@njit(cache=True)
def knapsack_buffers(p):
    """Work arrays of knapsack_dp for up to len(p) items with profits like p: weights, profits,
    task numbers, reach intervals, the chosen set."""
    n = len(p)
    return (np.empty(n, dtype=np.int64), np.empty_like(p), np.empty(n, dtype=np.int64),
            np.empty((n + 1, 2), dtype=np.int64), np.zeros(n, dtype=np.bool_))


@njit(cache=True)
def knapsack_dp(ws, ps, cnt, cap, V, keep, iv, take, neg, table=False):
    """0-1 knapsack of the items (ws[:cnt], ps[:cnt]) in capacity cap by dynamic programming;
    keep[q, c] records whether item q is in the best set at c. Sets take[:cnt] to an optimal
    set and returns (its value, its load). Where the reachable loads (reach_intervals) are
    under half of 0..cap, the DP runs on them only, over exact loads (V[c] = best value of load
    exactly c, neg where none); else on every capacity, V[c] = best value within c (a monotone
    table: its branches are predictable, about 1.8 times faster than the exact-load DP on the
    same cells). table: leave V as best value within each capacity in either case."""
    nv = reach_intervals(ws, cnt, cap, iv)
    reach = 0
    for t in range(nv):
        reach += iv[t, 1] - iv[t, 0] + 1
    if 2 * reach > cap + 1:
        V[:cap + 1] = 0
        for q in range(cnt):
            _dp_cells(V, keep[q], ws[q], ps[q], cap, ws[q])
        best = V[cap]
        bc = cap
    else:
        V[:cap + 1] = neg
        V[0] = 0
        for q in range(cnt):
            for t in range(nv - 1, -1, -1):
                _dp_cells(V, keep[q], ws[q], ps[q], iv[t, 1], max(iv[t, 0], ws[q]))
        best = V[0]
        bc = 0
        for t in range(nv):
            for c in range(iv[t, 0], iv[t, 1] + 1):
                if V[c] > best:
                    best = V[c]
                    bc = c
    c = bc
    load = 0
    for q in range(cnt - 1, -1, -1):
        take[q] = c >= ws[q] and keep[q, c]
        if take[q]:
            c -= ws[q]
            load += ws[q]
    if table and 2 * reach <= cap + 1:
        for c in range(1, cap + 1):     # exact loads -> best within each capacity
            if V[c - 1] > V[c]:
                V[c] = V[c - 1]
    return best, load


@njit(cache=True)
def _knapsack_all(T, C, u, x, V, keep):
    """For every robot i: max sum u_j x_ij s.t. sum T_ji x_ij <= C; fills x (n,m) and V (m, C+1)
    (V[i, c]: robot i's best value within capacity c, for the free bounds of _largest_infeasible).

    Returns sum of the robots' knapsack values."""
    n, m = T.shape
    total = 0.0
    ws, ps, js, iv, take = knapsack_buffers(u)
    for i in range(m):
        Vi = V[i]
        cnt = 0
        for j in range(n):
            x[j, i] = 0
            w = T[j, i]
            if w < 0 or w > C or u[j] <= 0:
                continue
            ws[cnt] = w
            ps[cnt] = u[j]
            js[cnt] = j
            cnt += 1
        best, _ = knapsack_dp(ws, ps, cnt, C, Vi, keep, iv, take, -np.inf, True)
        total += best
        for q in range(cnt):
            if take[q]:
                x[js[q], i] = 1
    return total


@njit(cache=True)
def _largest_infeasible(V, usum, lb):
    """Largest c >= lb - 1 with usum - sum_i V[i, c] > tol (V[i, .] is non-decreasing in c);
    lb - 1 when none."""
    m, C1 = V.shape
    tol = 1e-7 * max(1.0, usum)
    lo, hi = lb - 1, C1 - 1   # invariant: c <= lo infeasible-or-known, answer in [lo, hi]
    if lo < 0:
        lo = -1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        tot = 0.0
        for i in range(m):
            tot += V[i, mid]
        if usum - tot > tol:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True)
def _fixings(T, C, u, g, V, fixed):
    """Mark (j, i) that cannot be 1 in a schedule with makespan <= C (Lagrangian reduced cost)."""
    n, m = T.shape
    tol = 1e-7 * max(1.0, u.sum())
    for j in range(n):
        for i in range(m):
            w = T[j, i]
            if w < 0 or w > C:
                fixed[j, i] = True
                continue
            # KP_i with j forced in <= u_j + V_i[C - w]
            if g + V[i, C] - max(u[j], 0.0) - V[i, C - w] > tol:
                fixed[j, i] = True


@njit(cache=True)
def _lagr_repair(P, x):
    """Lagrangian heuristic: schedule from the knapsack solutions x (n, m): each task (longest
    first) goes to the least loaded robot whose knapsack took it, else where the makespan grows
    least; then vnd. Returns (assignment, makespan)."""
    n, m = P.shape
    mins = np.empty(n)
    for j in range(n):
        mins[j] = P[j].min()
    order = np.argsort(-mins)
    assign = np.zeros(n, dtype=np.int64)
    loads = np.zeros(m)
    for j in order:
        bi, bv = -1, np.inf
        for i in range(m):
            if x[j, i] == 1 and P[j, i] < BIG and loads[i] + P[j, i] < bv:
                bi, bv = i, loads[i] + P[j, i]
        if bi < 0:
            bi = _least_makespan_machine(P, loads, j)
        assign[j] = bi
        loads[bi] += P[j, bi]
    vnd(P, assign, loads)
    return assign, loads.max()


def lagrangian_probe(T: np.ndarray, C: int, time_limit: float, seed: int):
    """Try to prove that no assignment has makespan <= C (integer times T, -1 = not allowed).

    Returns (proven, fixed, best_g, iterations): fixed[j, i] = pair proven absent from every
    schedule with makespan <= C (union over all multipliers tried; each is a valid certificate).
    """
    return lagrangian_probe_ls(T, C, time_limit, seed)[:4]


def lagrangian_probe_ls(T: np.ndarray, C: int, time_limit: float, seed: int, P=None,
                        repair_every: int = 5, state: dict | None = None):
    """lagrangian_probe plus the Lagrangian heuristic (P given: float times, 1e18 = not allowed):
    every `repair_every` iterations the knapsack solutions are repaired into a schedule; the probe
    stops as soon as one has makespan <= C. Returns (proven, fixed, best_g, iterations, found)
    with found = that assignment or None. `state` (a dict, optional) carries the multipliers and
    step size from one call to the next (warm start; any u >= 0 gives valid certificates); it
    records "from_mins" (the multipliers started at u = fastest time per task at this C, not from
    another capacity's) and "converged" (the last call ended because the step size ran out, so
    more time from the same start would not help)."""
    T = np.ascontiguousarray(T, dtype=np.int64)
    if P is not None:
        P = np.ascontiguousarray(P, dtype=float)
    n, m = T.shape
    fixed = np.zeros((n, m), dtype=np.bool_)
    if C < 0:
        fixed[:] = True
        return True, fixed, 1.0, 0, None
    allowed = T >= 0
    mins = np.where(allowed, T, np.iinfo(np.int64).max).min(axis=1).astype(float)
    u = mins.copy()
    theta0 = 1.0
    if state is not None and "u" in state and len(state["u"]) == n:
        u = np.array(state["u"], dtype=float)
        theta0 = max(1e-3, float(state.get("theta", 1.0)))
    elif state is not None:
        state["from_mins"] = True
    x = np.zeros((n, m), dtype=np.int64)
    V = np.zeros((m, C + 1))
    keep = np.zeros((n, C + 1), dtype=np.bool_)
    t_end = time.perf_counter() + time_limit
    theta, best_g, stall, it = theta0, -np.inf, 0, 0
    lb = int(state.get("lb", 0)) if state is not None else 0
    while time.perf_counter() < t_end and theta > 1e-4:
        kp = _knapsack_all(T, C, u, x, V, keep)
        g = u.sum() - kp
        it += 1
        if g > 1e-7 * max(1.0, u.sum()):
            if state is not None:
                state["lb"] = max(lb, C + 1)
            return True, fixed, g, it, None
        # the same tables bound every capacity c <= C: sum(u) > sum_i V_i[c] proves that no
        # schedule has makespan <= c (free lower bound c + 1)
        c_inf = _largest_infeasible(V, u.sum(), lb)
        if c_inf + 1 > lb:
            lb = c_inf + 1
            if state is not None:
                state["lb"] = lb
        _fixings(T, C, u, g, V, fixed)
        if np.any(fixed.all(axis=1)):
            return True, fixed, g, it, None
        if P is not None and it % repair_every == 1:
            a, val = _lagr_repair(P, x)
            if val <= C + 1e-9:
                return False, fixed, best_g if best_g > -np.inf else g, it, a
        if best_g == -np.inf or g > best_g + 1e-9 * max(1.0, abs(best_g)):
            best_g, stall = g, 0
            if state is not None:
                state["u_best"] = u.copy()
                state["g_best"] = g
        else:
            stall += 1
            if stall >= 8:
                theta *= 0.5
                stall = 0
        s = 1.0 - x.sum(axis=1)
        ss = float(s @ s)
        if ss == 0:
            # every task in exactly one knapsack: the knapsack solutions are a schedule of
            # makespan <= C (no certificate can exist at this C)
            return False, fixed, best_g if best_g > -np.inf else g, it, x.argmax(axis=1).astype(np.int64)
        target = max(1.0, 0.02 * abs(g))
        u = np.maximum(0.0, u + theta * (target - g) / ss * s)
        if state is not None:
            state["u"] = u
            state["theta"] = theta
    if state is not None:
        state["converged"] = theta <= 1e-4
    return False, fixed, best_g, it, None


@njit(cache=True)
def knapsack_values_int(T, C, u):
    """Integer 0-1 knapsack value per robot: max sum u_j over tasks with sum T_ji <= C (u int64,
    tasks with u_j <= 0 or T_ji < 0 left out)."""
    n, m = T.shape
    out = np.zeros(m, dtype=np.int64)
    V = np.zeros(C + 1, dtype=np.int64)
    for i in range(m):
        V[:] = 0
        for j in range(n):
            w = T[j, i]
            if w < 0 or w > C or u[j] <= 0:
                continue
            p = u[j]
            for c in range(C, w - 1, -1):
                if V[c - w] + p > V[c]:
                    V[c] = V[c - w] + p
        out[i] = V[C]
    return out


@njit(cache=True)
def enum_columns(T, C, u, i, jobs, kp, thr, out_jobs, out_start, out_def, ncol, npos):
    """Append to the out arrays every subset S of `jobs` (tasks allowed on robot i, in this
    order) with load sum T_ji <= C and deficiency kp - sum_{j in S} u_j <= thr (u int64 > 0,
    kp = robot i's knapsack value), the empty set included. Depth-first over `jobs`, pruned by
    suffix knapsack tables. Returns (ncol, npos), or (-1, -1) when the out arrays are full."""
    k = len(jobs)
    S = np.zeros((k + 1, C + 1), dtype=np.int64)   # S[q, c]: best value of jobs[q:] in capacity c
    for q in range(k - 1, -1, -1):
        j = jobs[q]
        w = T[j, i]
        for c in range(C + 1):
            best = S[q + 1, c]
            if c >= w and S[q + 1, c - w] + u[j] > best:
                best = S[q + 1, c - w] + u[j]
            S[q, c] = best
    cap_cols = len(out_def)
    cap_pos = len(out_jobs)
    low = kp - thr
    chosen = np.empty(k + 1, dtype=np.int64)
    nxt = np.empty(k + 2, dtype=np.int64)
    loads = np.empty(k + 2, dtype=np.int64)
    vals = np.empty(k + 2, dtype=np.int64)
    nxt[0] = 0
    loads[0] = 0
    vals[0] = 0
    if vals[0] >= low:
        if ncol >= cap_cols:
            return -1, -1
        out_start[ncol] = npos
        out_def[ncol] = kp
        ncol += 1
        out_start[ncol] = npos
    depth = 0
    while depth >= 0:
        q = nxt[depth]
        if q >= k:
            depth -= 1
            continue
        nxt[depth] = q + 1
        rem = C - loads[depth]
        if vals[depth] + S[q, rem] < low:    # no completion from jobs[q:] reaches the threshold
            depth -= 1
            continue
        j = jobs[q]
        w = T[j, i]
        if w > rem:
            continue
        chosen[depth] = j
        loads[depth + 1] = loads[depth] + w
        vals[depth + 1] = vals[depth] + u[j]
        nxt[depth + 1] = q + 1
        depth += 1
        if vals[depth] >= low:
            if ncol >= cap_cols or npos + depth > cap_pos:
                return -1, -1
            out_start[ncol] = npos
            for d in range(depth):
                out_jobs[npos] = chosen[d]
                npos += 1
            out_def[ncol] = kp - vals[depth]
            ncol += 1
            out_start[ncol] = npos
    return ncol, npos


@njit(cache=True, inline="always")
def _disjoint(masks, c, st_cov, depth, W):
    """Column c covers none of the items covered at this depth."""
    for w in range(W):
        if masks[c, w] & st_cov[depth, w]:
            return False
    return True


@njit(cache=True)
def exact_cover_dfs(masks, item_ptr, item_cols, n_items, st_cov, st_cand, st_ptr, st_pos,
                    st_end, st_col, state, node_limit, defs, delta, first_robot, st_def):
    """Exact cover by depth-first search (Knuth's algorithm X on bitsets): choose the uncovered
    item with the fewest columns disjoint from the covered set, branch over those columns.
    masks (columns x words, uint64): items of each column; item_ptr/item_cols: columns of each
    item (CSR). The search state lives in the st_* arrays and state = [depth, nodes, started],
    so a call can resume where the previous one stopped after `node_limit` more nodes.
    Pruning: items first_robot.. are the robots (one column each); defs the columns'
    deficiencies, which sum to exactly delta over any cover: a node whose deficiencies so far plus
    each uncovered robot's smallest compatible deficiency exceed delta has no cover below it.
    Returns 1 (cover found: st_col[:depth] are its columns), 0 (none exists) or -1 (node limit)."""
    W = masks.shape[1]
    depth = state[0]
    nodes = 0
    if state[2] == 0:
        state[2] = 1
        depth = 0
        for w in range(W):
            st_cov[0, w] = 0
        st_pos[0] = -1          # depth 0 not expanded yet
        st_def[0] = 0
    while True:
        if depth < 0:
            state[0] = depth
            return 0
        if st_pos[depth] == -1:
            # expand: choose the item with the fewest compatible columns
            nodes += 1
            best_it, best_cnt = -1, 1 << 60
            for it in range(n_items):
                if (st_cov[depth, it >> 6] >> np.uint64(it & 63)) & np.uint64(1):
                    continue
                cnt = 0
                for q in range(item_ptr[it], item_ptr[it + 1]):
                    c = item_cols[q]
                    ok = _disjoint(masks, c, st_cov, depth, W)
                    if ok:
                        cnt += 1
                        if cnt >= best_cnt:
                            break
                if cnt < best_cnt:
                    best_it, best_cnt = it, cnt
                    if cnt == 0:
                        break
            if best_it == -1:           # everything covered
                state[0] = depth
                return 1
            if best_cnt == 0:
                depth -= 1
                continue
            need = st_def[depth]
            for it in range(first_robot, n_items):
                if (st_cov[depth, it >> 6] >> np.uint64(it & 63)) & np.uint64(1):
                    continue
                lo = 1 << 62
                for q in range(item_ptr[it], item_ptr[it + 1]):
                    c = item_cols[q]
                    if defs[c] >= lo:
                        continue
                    ok = _disjoint(masks, c, st_cov, depth, W)
                    if ok:
                        lo = defs[c]
                need += lo
                if need > delta:
                    break
            if need > delta:
                depth -= 1
                continue
            start = 0 if depth == 0 else st_end[depth - 1]
            k = start
            for q in range(item_ptr[best_it], item_ptr[best_it + 1]):
                c = item_cols[q]
                ok = _disjoint(masks, c, st_cov, depth, W)
                if ok:
                    st_cand[k] = c
                    k += 1
            st_ptr[depth] = start
            st_end[depth] = k
            st_pos[depth] = start
        if st_pos[depth] >= st_end[depth]:
            depth -= 1
            continue
        if nodes >= node_limit:
            state[0] = depth
            state[1] += nodes
            return -1
        c = st_cand[st_pos[depth]]
        st_pos[depth] += 1
        st_col[depth] = c
        for w in range(W):
            st_cov[depth + 1, w] = st_cov[depth, w] | masks[c, w]
        st_def[depth + 1] = st_def[depth] + defs[c]
        depth += 1
        st_pos[depth] = -1
