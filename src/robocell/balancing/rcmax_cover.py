"""R||Cmax at a fixed makespan C as an exact cover of near-optimal knapsack columns.

A schedule with makespan <= C gives every robot i a task set S_i with load <= C, every task in
exactly one set. For any multipliers u (one per task), sum_i u(S_i) = sum_j u_j, so with
KP_i(u) = max {u(S) : S fits robot i}:

    sum_i (KP_i(u) - u(S_i)) = sum_i KP_i(u) - sum_j u_j =: delta(u).

Every deficiency KP_i - u(S_i) is >= 0, so each set of the schedule has a deficiency <= delta; if
delta < 0 there is no schedule at all (the knapsack Lagrangian certificate). With good multipliers
(the Lagrangian probe's) delta is small and few task sets are that close to their robot's knapsack
optimum: `cover_search` enumerates the sets ("columns") with deficiency <= a threshold, exactly,
by a depth-first search pruned by knapsack tables, and asks CP-SAT for an exact cover (one column
per robot, each task in one). It starts with about COLUMN_TARGETS[0] columns and doubles the
pool while CP-SAT proves the pool has no cover; a pool that holds every column up to delta and has
no cover proves that no schedule of makespan <= C exists. This is the column-enumeration idea of
exact VRP methods (routes with reduced cost below the gap) applied to the knapsack columns of the
Lagrangian relaxation that the dedicated R||Cmax method uses (Åblad, Strömberg & Spensieri 2021).

Integer data only (loads compared exactly); no conflicts (the columns do not see them).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

COLUMN_TARGETS = (1000, 2000, 4000, 8000, 16000, 32000, 64000)
U_FLOOR = 0.01     # multipliers below U_FLOOR * (task's fastest time) are raised to it: a task
#                    worth nothing would multiply the columns (any u gives a valid delta)
POOL_SHARE = 0.3   # share of the remaining time for one pool (the last pool: all of it)
DFS_SHARE = 0.4    # ... of which the depth-first search gets that part, CP-SAT the rest
SCALE = 1e6        # multipliers scaled to integers with the largest about SCALE (exact sums)


@dataclass
class CoverResult:
    assignment: np.ndarray | None       # robot per task, makespan <= C; None if none found
    infeasible: bool                    # proven: no schedule with makespan <= C
    stats: dict = field(default_factory=dict)


def cover_search(T: np.ndarray, C: int, u: np.ndarray, time_limit: float, seed: int = 0,
                 targets=COLUMN_TARGETS) -> CoverResult:
    """Exact cover search at makespan C (integer times T, tasks x robots, -1 = not allowed) with
    multipliers u (any real vector; the Lagrangian probe's best ones keep the pools small)."""
    from robocell.balancing import _rcmax_fast as fast
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    T = np.ascontiguousarray(T, dtype=np.int64)
    n, m = T.shape
    C = int(C)
    stats = {"cover_pools": 0}
    ok = (T >= 0) & (T <= C)
    if not ok.any(axis=1).all():
        return CoverResult(None, True, stats)
    mins = np.where(ok, T, np.iinfo(np.int64).max).min(axis=1).astype(float)
    u = np.maximum(np.asarray(u, dtype=float), U_FLOOR * np.maximum(mins, 1.0))
    ui = np.maximum(1, np.floor(u * (SCALE / u.max()))).astype(np.int64)
    kp = fast.knapsack_values_int(T, C, ui)
    delta = int(kp.sum() - ui.sum())
    unit = SCALE / u.max()
    stats["cover_delta"] = round(delta / unit, 4)
    if delta < 0:
        return CoverResult(None, True, stats)
    jobs_of = []
    for i in range(m):
        jobs = np.flatnonzero(ok[:, i]).astype(np.int64)
        dens = ui[jobs] / np.maximum(1, T[jobs, i])
        jobs_of.append(np.ascontiguousarray(jobs[np.argsort(-dens, kind="stable")]))

    # most tasks a column can hold: the robot's shortest times that fit in C
    kmax = max(int(np.searchsorted(np.cumsum(np.sort(T[ok[:, i], i])), C, side="right"))
               for i in range(m))

    def enumerate_pool(thr, cap):
        out_jobs = np.empty(cap * max(1, kmax) + 1, dtype=np.int64)
        starts = np.empty(cap + 2, dtype=np.int64)
        defs = np.empty(cap + 1, dtype=np.int64)
        ncol = npos = 0
        robot = np.empty(cap + 1, dtype=np.int64)
        for i in range(m):
            c0 = ncol
            ncol, npos = fast.enum_columns(T, C, ui, i, jobs_of[i], int(kp[i]), int(thr),
                                           out_jobs, starts, defs, ncol, npos)
            if ncol < 0:
                return None
            robot[c0:ncol] = i
        return ncol, out_jobs, starts, robot, defs

    lo = 0
    for target in targets:
        if time.perf_counter() >= deadline:
            break
        # the largest threshold in [lo, delta] whose pool has at most `target` columns
        pool = enumerate_pool(delta, target)
        thr = delta
        if pool is None:
            a, b = lo, delta
            tol = max(1, delta // 2000)
            while b - a > tol and time.perf_counter() < deadline:
                mid = (a + b) // 2
                if enumerate_pool(mid, target) is None:
                    b = mid
                else:
                    a = mid
            thr = a
            pool = enumerate_pool(thr, target)
            if pool is None:
                break
        ncol, out_jobs, starts, robot, _ = pool
        complete = thr >= delta
        # portfolio per pool: the DFS (fast on few robots), then CP-SAT (fast on many); a pool
        # that neither settles in its share of the time gives way to the next, larger one
        stats["cover_pools"] += 1
        stats["cover_columns"] = ncol
        stats["cover_threshold"] = round(thr / unit, 4)
        last = target == targets[-1] or complete
        share = deadline - time.perf_counter() if last else max(1.0, POOL_SHARE * (deadline - time.perf_counter()))
        t_pool = time.perf_counter()
        status, cols = _exact_cover(n, m, ncol, out_jobs, starts, robot, pool[4], delta,
                                    min(deadline, t_pool + DFS_SHARE * share))
        if status == -1:
            status, cols = _cpsat_cover(n, m, ncol, out_jobs, starts, robot, seed,
                                        min(deadline, t_pool + share) - time.perf_counter())
        if status == 1:
            assign = np.full(n, -1, dtype=np.int64)
            for col in cols:
                assign[out_jobs[starts[col]:starts[col + 1]]] = robot[col]
            stats["cover_seconds"] = round(time.perf_counter() - t0, 3)
            return CoverResult(assign, False, stats)
        lo = thr
        if status == -1:
            continue                   # undecided: on to the next pool (a superset)
        if complete:
            stats["cover_seconds"] = round(time.perf_counter() - t0, 3)
            return CoverResult(None, True, stats)
    stats["cover_seconds"] = round(time.perf_counter() - t0, 3)
    return CoverResult(None, False, stats)


def _exact_cover(n, m, ncol, out_jobs, starts, robot, defs, delta, deadline, chunk=20000):
    """Exact cover of the n tasks and m robots by the pool's columns (each column: its tasks and
    its robot). Returns (1, columns) when found, (0, None) when there is none, (-1, None) when
    the deadline came first."""
    from robocell.balancing import _rcmax_fast as fast
    n_items = n + m
    W = (n_items + 63) // 64
    masks = np.zeros((ncol, W), dtype=np.uint64)
    sizes = np.diff(starts[:ncol + 1])
    col_of = np.repeat(np.arange(ncol), sizes)
    items = np.concatenate([out_jobs[:starts[ncol]], n + robot[:ncol]])
    cols = np.concatenate([col_of, np.arange(ncol)])
    np.bitwise_or.at(masks, (cols, items >> 6), np.left_shift(np.uint64(1), (items & 63).astype(np.uint64)))
    defs = np.ascontiguousarray(defs[:ncol], dtype=np.int64)
    order = np.lexsort((cols, defs[cols], items))   # per item: smallest deficiency first
    item_cols = np.ascontiguousarray(cols[order], dtype=np.int64)
    item_ptr = np.zeros(n_items + 1, dtype=np.int64)
    np.add.at(item_ptr, items + 1, 1)
    item_ptr = np.cumsum(item_ptr)
    depth_max = m + 1
    st_cov = np.zeros((depth_max + 1, W), dtype=np.uint64)
    st_cand = np.zeros(depth_max * ncol + 1, dtype=np.int64)
    st_ptr = np.zeros(depth_max + 1, dtype=np.int64)
    st_pos = np.zeros(depth_max + 1, dtype=np.int64)
    st_end = np.zeros(depth_max + 1, dtype=np.int64)
    st_col = np.zeros(depth_max + 1, dtype=np.int64)
    state = np.zeros(3, dtype=np.int64)
    st_def = np.zeros(depth_max + 1, dtype=np.int64)
    while True:
        res = fast.exact_cover_dfs(masks, item_ptr, item_cols, n_items, st_cov, st_cand, st_ptr,
                                   st_pos, st_end, st_col, state, chunk, defs, int(delta), n, st_def)
        if res == 1:
            return 1, st_col[:state[0]].copy()
        if res == 0:
            return 0, None
        if time.perf_counter() >= deadline:
            return -1, None


def _cpsat_cover(n, m, ncol, out_jobs, starts, robot, seed, time_limit):
    """The same exact cover on CP-SAT (one worker). Returns (1, columns), (0, None) or (-1, None)."""
    from ortools.sat.python import cp_model
    if time_limit <= 0.01:
        return -1, None
    model = cp_model.CpModel()
    xs = [model.NewBoolVar(f"c{c}") for c in range(ncol)]
    rows = [[] for _ in range(n + m)]
    for c in range(ncol):
        for j in out_jobs[starts[c]:starts[c + 1]]:
            rows[j].append(xs[c])
        rows[n + robot[c]].append(xs[c])
    for r in rows:
        model.AddExactlyOne(r)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.random_seed = int(seed)
    solver.parameters.max_time_in_seconds = time_limit
    status = solver.Solve(model)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return 1, np.array([c for c in range(ncol) if solver.Value(xs[c])], dtype=np.int64)
    if status == cp_model.INFEASIBLE:
        return 0, None
    return -1, None
