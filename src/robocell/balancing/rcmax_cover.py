"""R||Cmax at a fixed makespan C as an exact cover of near-optimal knapsack columns.

A schedule with makespan <= C gives every robot i a task set S_i with load <= C, every task in
exactly one set. For any multipliers u (one per task), sum_i u(S_i) = sum_j u_j, so with
KP_i(u) = max {u(S) : S fits robot i}:

    sum_i (KP_i(u) - u(S_i)) = sum_i KP_i(u) - sum_j u_j =: delta(u).

Every deficiency KP_i - u(S_i) is >= 0, so each set of the schedule has a deficiency <= delta; if
delta < 0 there is no schedule at all (the knapsack Lagrangian certificate). With good multipliers
(the Lagrangian probe's) delta is small and few task sets are that close to their robot's knapsack
optimum: `cover_search` enumerates the sets ("columns") with deficiency <= a threshold, exactly,
by a depth-first search pruned by knapsack tables, and looks for an exact cover (one column per
robot, each task in one): a bitset depth-first search, then, for a pool that holds every column
up to delta, branching on (task, robot) pairs over the set-partitioning LP (its LP pruning
decides where the other two branch blindly), then CP-SAT. A complete pool of at most
complete_direct columns is searched at once; otherwise pools of about column_targets[0],
column_targets[1], ... columns in turn (a cover in a small pool is found faster). A complete pool
without cover proves that no schedule of makespan <= C exists. This is the column-enumeration idea of
exact VRP methods (routes with reduced cost below the gap) applied to the knapsack columns of the
Lagrangian relaxation that the dedicated R||Cmax method uses (Åblad, Strömberg & Spensieri 2021).

Integer data only (loads compared exactly); no conflicts (the columns do not see them). The
lower-case names are fields of CoverParams (robocell.balancing.params).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from robocell.balancing.params import CoverParams

# A complete pool (every column up to delta) of at most lp_max_columns: the DFS gets the first
# complete_shares[0] of its time, the LP branching (_lp_branch_cover) the next [1], CP-SAT the rest
# (on JobsCorre/131 at C = 174, 5090 columns, only the LP branching proves in time that there is
# no cover). A complete pool of at most complete_direct columns is searched without the smaller
# pools before it (they cannot prove anything, and a cover is in it too).
SCALE = 1e6        # multipliers scaled to integers with the largest about SCALE (exact sums)


@dataclass
class CoverResult:
    """What a search at a fixed makespan C found (cover_search and rcmax_bp.bp_search)."""
    assignment: np.ndarray | None       # robot per task, makespan <= C; None if none found
    infeasible: bool                    # proven: no schedule with makespan <= C
    stats: dict = field(default_factory=dict)


def cover_search(T: np.ndarray, C: int, u: np.ndarray, time_limit: float, seed: int = 0,
                 targets=None, direct: int | None = None,
                 bp_time_limit: float | None = None,
                 params: CoverParams = CoverParams()) -> CoverResult:
    """Exact cover search at makespan C (integer times T, tasks x robots, -1 = not allowed) with
    multipliers u (any real vector; the Lagrangian probe's best ones keep the pools small).
    targets: the pool sizes tried in turn (default params.column_targets); a complete pool of at
    most `direct` (default params.complete_direct) columns is tried alone instead. bp_time_limit:
    the time limit instead of time_limit when the complete pool is too large for the LP
    branching and the search goes to branch and price (rcmax_bp). params: CoverParams."""
    from robocell.balancing import _rcmax_fast as fast
    if not isinstance(params, CoverParams):
        raise TypeError("params must be a CoverParams")
    P = params
    targets = P.column_targets if targets is None else tuple(targets)
    direct = P.complete_direct if direct is None else int(direct)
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
    u = np.maximum(np.asarray(u, dtype=float), P.u_floor * np.maximum(mins, 1.0))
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

    # the complete pool, if the LP branching can take it (a pool of at most `direct` columns is
    # searched at once; a larger one is reached by the pools of growing size)
    full = enumerate_pool(delta, max(direct, P.lp_max_columns))
    if full is not None and full[0] <= direct:
        targets = (direct,)
    # a complete pool too large for the LP branching: a few small pools (schedules are often in
    # them), then branch and price seeded with the last one (rcmax_bp: proofs without the pool)
    use_bp = full is None
    pool_share = P.pool_share
    if use_bp:
        targets = tuple(t for t in targets if t <= P.bp_seed_columns) or targets[:1]
        pool_share = P.bp_pool_share
        if bp_time_limit is not None:
            deadline = t0 + bp_time_limit
    stats["cover_bp"] = use_bp
    lo = 0
    pool = None
    for target in targets:
        if time.perf_counter() >= deadline:
            break
        # the largest threshold in [lo, delta] whose pool has at most `target` columns
        pool = full if full is not None and full[0] <= target else enumerate_pool(delta, target)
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
                break          # more columns than target even at the lowest threshold
        ncol, out_jobs, starts, robot, _ = pool
        complete = thr >= delta
        # portfolio per pool: the DFS (fast on few robots), for a complete pool the LP branching
        # (proofs), then CP-SAT (fast on many robots); a pool that none settles in its share of
        # the time gives way to the next, larger one
        stats["cover_pools"] += 1
        stats["cover_columns"] = ncol
        stats["cover_threshold"] = round(thr / unit, 4)
        last = (target == targets[-1] and not use_bp) or complete
        share = deadline - time.perf_counter() if last else max(1.0, pool_share * (deadline - time.perf_counter()))
        t_pool = time.perf_counter()
        end = min(deadline, t_pool + share)
        use_lp = complete and ncol <= P.lp_max_columns
        stats["cover_lp_branch"] = use_lp
        f_dfs = P.complete_shares[0] if use_lp else P.dfs_share
        status, cols = _exact_cover(n, m, ncol, out_jobs, starts, robot, pool[4], delta,
                                    min(deadline, t_pool + f_dfs * share))
        by = "dfs"
        if status == -1 and use_lp:
            status, cols = _lp_branch_cover(n, m, ncol, out_jobs, starts, robot, pool[4], delta,
                                            min(end, t_pool + sum(P.complete_shares) * share))
            by = "lp_branch"
        if status == -1:
            status, cols = _cpsat_cover(n, m, ncol, out_jobs, starts, robot, seed, end)
            by = "cpsat"
        if status == 1 or (status == 0 and complete):
            stats["cover_decided_by"] = by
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
    if use_bp and time.perf_counter() < deadline - 0.05:
        from robocell.balancing.rcmax_bp import bp_search
        seed_cols = pool[:4] if pool is not None else None
        res = bp_search(T, C, deadline - time.perf_counter(), columns=seed_cols,
                        dive_share=P.bp_dive_share, params=P.bp)
        stats.update(res.stats)
        if res.assignment is not None or res.infeasible:
            stats["cover_decided_by"] = "bp"
        stats["cover_seconds"] = round(time.perf_counter() - t0, 3)
        return CoverResult(res.assignment, res.infeasible, stats)
    stats["cover_seconds"] = round(time.perf_counter() - t0, 3)
    return CoverResult(None, False, stats)


def _exact_cover(n, m, ncol, out_jobs, starts, robot, defs, delta, deadline, chunk=1000):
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
        t = time.perf_counter()
        if t >= deadline:
            return -1, None
        res = fast.exact_cover_dfs(masks, item_ptr, item_cols, n_items, st_cov, st_cand, st_ptr,
                                   st_pos, st_end, st_col, state, chunk, defs, int(delta), n, st_def)
        if res == 1:
            return 1, st_col[:state[0]].copy()
        if res == 0:
            return 0, None
        # chunks of about 0.05-0.2 s (a node costs more the more columns per task): the deadline
        # is checked between chunks
        dt = time.perf_counter() - t
        if dt < 0.05:
            chunk *= 2
        elif dt > 0.2:
            chunk = max(10, chunk // 2)


def _cpsat_cover(n, m, ncol, out_jobs, starts, robot, seed, deadline):
    """The same exact cover on CP-SAT (one worker) until the deadline (time.perf_counter()).
    Returns (1, columns), (0, None) or (-1, None)."""
    from ortools.sat.python import cp_model
    if deadline - time.perf_counter() <= 0.01:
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
    time_limit = deadline - time.perf_counter()      # after building the model
    if time_limit <= 0.01:
        return -1, None
    solver.parameters.max_time_in_seconds = time_limit
    status = solver.Solve(model)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return 1, np.array([c for c in range(ncol) if solver.Value(xs[c])], dtype=np.int64)
    if status == cp_model.INFEASIBLE:
        return 0, None
    return -1, None


def _lp_branch_cover(n, m, ncol, out_jobs, starts, robot, defs, delta, deadline):
    """The same exact cover by branching on (task, robot) pairs over the set-partitioning LP
    (HiGHS dual simplex, warm started): each node solves the LP of the pool with the columns its
    branch excludes fixed to 0, a node whose LP is infeasible is pruned, and the most fractional
    pair x_jr = sum of the robot's columns holding the task (closest to 1/2) is branched on: task
    j on robot r (the other robots' columns with j and r's without j out) or not (r's columns with
    j out); a node where every pair is integral has an integral LP solution, a cover (the branching
    of Ryan & Foster for set partitioning). The LP holds the row sum(deficiency x) = delta (valid
    for every cover, see the module docstring): without it the zero-objective LPs are far slower.
    Runs until the deadline (time.perf_counter()). Returns (1, columns), (0, None) or (-1, None)."""
    import highspy
    if deadline - time.perf_counter() <= 0.05:
        return -1, None
    sizes = np.diff(starts[:ncol + 1])
    tasks = out_jobs[:starts[ncol]]
    col_of = np.repeat(np.arange(ncol), sizes)
    rob = np.asarray(robot[:ncol])
    # column c: its tasks, its robot's row n + robot, the deficiency row n + m
    index = np.empty(starts[ncol] + 2 * ncol, dtype=np.int32)
    value = np.ones(len(index))
    col_start = np.zeros(ncol + 1, dtype=np.int64)
    col_start[1:] = np.cumsum(sizes + 2)
    pos = col_start[col_of] + (np.arange(len(tasks)) - starts[col_of])
    index[pos] = tasks
    index[col_start[1:] - 2] = n + rob
    index[col_start[1:] - 1] = n + m
    value[col_start[1:] - 1] = np.asarray(defs[:ncol], dtype=float)
    lp = highspy.HighsLp()
    lp.num_col_ = ncol
    lp.num_row_ = n + m + 1
    lp.col_cost_ = np.zeros(ncol)
    lp.col_lower_ = np.zeros(ncol)
    lp.col_upper_ = np.ones(ncol)
    rhs = np.ones(n + m + 1)
    rhs[-1] = float(delta)
    lp.row_lower_ = rhs
    lp.row_upper_ = rhs
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = col_start.astype(np.int32)
    lp.a_matrix_.index_ = index
    lp.a_matrix_.value_ = value
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("presolve", "off")     # keeps the simplex basis from node to node
    h.passModel(lp)
    order = np.argsort(tasks, kind="stable")
    task_ptr = np.searchsorted(tasks[order], np.arange(n + 1))
    task_cols = col_of[order]
    fixed = np.zeros(ncol, dtype=np.int64)    # how many branches on the stack exclude the column

    def exclude(cols, d):
        was = fixed[cols] > 0
        fixed[cols] += d
        changed = cols[was != (fixed[cols] > 0)]
        if len(changed):
            h.changeColsBounds(len(changed), changed.astype(np.int32), np.zeros(len(changed)),
                               np.where(fixed[changed] > 0, 0.0, 1.0))

    stack = []     # (columns the branch excludes, the other branch's or None)
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            return -1, None
        h.setOptionValue("time_limit", h.getRunTime() + left)   # HiGHS's clock runs over all runs
        h.run()
        status = h.getModelStatus()
        if status == highspy.HighsModelStatus.kOptimal:
            x = np.asarray(h.getSolution().col_value)
            X = np.zeros((n, m))
            w = x[col_of]
            np.add.at(X, (tasks, rob[col_of]), w)
            frac = np.abs(X - 0.5)
            j, r = np.unravel_index(int(np.argmin(frac)), frac.shape)
            if frac[j, r] > 0.5 - 1e-6:
                return 1, np.flatnonzero(x > 0.5).astype(np.int64)
            has_j = np.zeros(ncol, dtype=bool)
            has_j[task_cols[task_ptr[j]:task_ptr[j + 1]]] = True
            on_r = rob == r
            on = np.flatnonzero(has_j != on_r)        # j on r: columns that contradict it
            off = np.flatnonzero(has_j & on_r)        # j not on r
            a, b = (on, off) if X[j, r] >= 0.5 else (off, on)
            exclude(a, 1)
            stack.append((a, b))
            continue
        if status != highspy.HighsModelStatus.kInfeasible:
            return -1, None
        while stack:                              # infeasible node: backtrack
            a, b = stack.pop()
            exclude(a, -1)
            if b is not None:
                exclude(b, 1)
                stack.append((b, None))
                break
        else:
            return 0, None
