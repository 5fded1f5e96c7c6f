"""A lower bound on the min-max routing makespan from a linear program with subtour cuts.

The model, per robot r, on its vertices (home, and one vertex per task node it may use):

    min C
    sum_r y[t, r] = 1                          every task on one robot (fractional here)
    y[t, r] <= w[r]                            a robot that does a task leaves home (w = used)
    in(v) = out(v) = z[v],  in(home) = out(home) = w[r]       flow through the chosen nodes
    sum_{v node of t} z[v] = y[t, r]           one node (configuration) per task
    sum_t p[t, r] y[t, r] + sum_arcs c[a] x[a] <= C            every robot's load
    x(arcs leaving S) >= y[t, r]  for task sets S without home, t in S   (subtour cuts)
    0 <= everything <= 1 (C free above)

Every route of every robot is a 0/1 point of this model (arcs between nodes of the same task are
never used: a route visits one node per task), so its optimum is a lower bound on the routing
optimum; precedences are dropped. Subtour cuts are separated exactly (max-flow from each task to
home on the arc values of the LP solution), arcs are priced in (column generation: the LP starts
on the cheapest arcs of each vertex and takes in those with negative reduced cost).

The bound reported is the Lagrangian value L(pi) of the row duals pi over ALL arcs, computed
here from the model data, not read from the solver: L(pi) = sum_t pi_assign[t] + sum over every
column of min(0, reduced cost) (all columns lie in [0, 1]; the makespan rows' duals are scaled
to sum to one so that C drops out). L(pi) <= the LP optimum for any sign-feasible pi, so the bound
holds whatever the solver's tolerances, whichever arcs the LP held, and wherever the loop stopped.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from robocell.balancing.params import RoutingLPParams

RC_TOL = 1e-7


@dataclass
class _Robot:
    r: int
    tasks: np.ndarray          # vertex -> task (-1 = home, vertex 0)
    cost: np.ndarray           # (V, V) arc times, inf on forbidden arcs (same task, diagonal)
    proc: dict                 # task -> process time
    in_row: np.ndarray = None  # vertex -> row index
    out_row: np.ndarray = None
    z_col: np.ndarray = None   # vertex -> column (home: w)
    mk_row: int = -1
    have: np.ndarray = None    # (V, V) bool: arc already a column
    arc_col: dict = field(default_factory=dict)   # (u, v) -> column
    cuts: list = field(default_factory=list)      # [(row, member mask over vertices, task)]


@dataclass
class RoutingLP:
    """What the LP gives: `bound` (s, the Lagrangian value L(pi), None when nothing to bound),
    `additive` (per robot, from the duals of its rows: (alpha, K) with route(S) >= K +
    sum_{t in S} alpha[t] for every non-empty task set S of that robot, or None; see
    additive_route_bounds), and the loop's `stats`."""
    bound: float | None
    additive: list
    stats: dict


def routing_lp_bound(problem, **options) -> float | None:
    """The LP bound (s) of routing_lp(problem, **options)."""
    return routing_lp(problem, **options).bound


def routing_lp(problem, *, time_limit: float = 30.0, max_rounds: int = 200, cuts: bool = True,
               init_arcs: int | None = None, stats: dict | None = None,
               params: RoutingLPParams = RoutingLPParams()) -> RoutingLP:
    """Solve the LP of the module docstring for `problem` (a RoutingProblem). Deterministic
    (single-threaded simplex); the time limit is a cap: when it stops the loop, the bound of the
    last complete round is returned and stats["time_limit_hit"] is set. cuts=False: no subtour
    cuts (the assignment relaxation); init_arcs: cheapest arcs per vertex in the first LP (the
    rest are priced in; default params.init_arcs). `stats` (optional) is filled in as well.
    params: RoutingLPParams."""
    if not isinstance(params, RoutingLPParams):
        raise TypeError("params must be a RoutingLPParams")
    if init_arcs is None:
        init_arcs = params.init_arcs
    import highspy
    from robocell.highs import new_highs
    t0 = time.perf_counter()
    p = problem
    n, R = p.num_tasks, p.num_robots
    stats = {} if stats is None else stats
    if n == 0:
        return RoutingLP(None, [None] * R, stats)
    inf = highspy.kHighsInf
    h = new_highs()
    h.setOptionValue("threads", 1)
    h.setOptionValue("random_seed", 0)
    h.setOptionValue("presolve", "off")      # re-solves start from the last basis
    h.setOptionValue("solver", "simplex")
    ncol = nrow = 0

    def add_cols(costs, ub):
        nonlocal ncol
        k = len(costs)
        h.addVars(k, np.zeros(k), np.asarray(ub, float))
        h.changeColsCost(k, np.arange(ncol, ncol + k, dtype=np.int32), np.asarray(costs, float))
        ncol += k
        return np.arange(ncol - k, ncol)

    def add_row(lo, hi, idx, val):
        nonlocal nrow
        h.addRow(lo, hi, len(idx), np.asarray(idx, dtype=np.int32), np.asarray(val, dtype=float))
        nrow += 1
        return nrow - 1

    C = int(add_cols([1.0], [inf])[0])
    ycol = {}
    for t in range(n):
        for r in range(R):
            if p.alternatives[t][r]:
                ycol[t, r] = int(add_cols([0.0], [1.0])[0])
    assign_row = np.array([add_row(1.0, 1.0, [ycol[t, r] for r in range(R) if (t, r) in ycol],
                                   [1.0] * sum((t, r) in ycol for r in range(R)))
                           for t in range(n)])
    robots = []
    use_row, cfg_row = {}, {}
    for r in range(R):
        c = np.asarray(p.cost[r], float)
        s = p.start_node[r]
        verts = [(-1, s)] + [(t, v) for t in range(n) if (t, r) in ycol for v in p.alternatives[t][r]]
        tasks = np.array([t for t, _ in verts])
        nodes = np.array([v for _, v in verts])
        cost = c[np.ix_(nodes, nodes)].copy()
        if not p.closed:
            cost[:, 0] = 0.0           # open routes end anywhere: the arc home is free
        cost[tasks[:, None] == tasks[None, :]] = np.inf   # same task (and the diagonal)
        rob = _Robot(r, tasks, cost, {t: float(p.process_time[t, r]) for t in set(tasks) - {-1}})
        w = int(add_cols([0.0], [1.0])[0])
        zc = np.concatenate([[w], add_cols(np.zeros(len(verts) - 1), np.ones(len(verts) - 1))])
        rob.z_col = zc.astype(int)
        rob.in_row = np.array([add_row(0.0, 0.0, [zc[k]], [-1.0]) for k in range(len(verts))])
        rob.out_row = np.array([add_row(0.0, 0.0, [zc[k]], [-1.0]) for k in range(len(verts))])
        for t in sorted(rob.proc):
            use_row[t, r] = add_row(-inf, 0.0, [ycol[t, r], w], [1.0, -1.0])
            ks = np.nonzero(tasks == t)[0]
            cfg_row[t, r] = add_row(0.0, 0.0, list(zc[ks]) + [ycol[t, r]], [1.0] * len(ks) + [-1.0])
        ts = sorted(rob.proc)
        rob.mk_row = add_row(-inf, 0.0, [ycol[t, r] for t in ts] + [C],
                             [rob.proc[t] for t in ts] + [-1.0])
        rob.have = np.zeros(cost.shape, dtype=bool)
        robots.append(rob)

    def add_arcs(rob, U, V):
        nonlocal ncol
        if len(U) == 0:
            return
        starts, idx, val = [], [], []
        for u, v in zip(U, V):
            starts.append(len(idx))
            idx += [rob.in_row[v], rob.out_row[u], rob.mk_row]
            val += [1.0, 1.0, float(rob.cost[u, v])]
            for row, mask, _ in rob.cuts:
                if mask[u] and not mask[v]:
                    idx.append(row)
                    val.append(1.0)
        k = len(U)
        h.addCols(k, np.zeros(k), np.zeros(k), np.ones(k), len(idx),
                  np.asarray(starts, dtype=np.int32), np.asarray(idx, dtype=np.int32),
                  np.asarray(val, dtype=float))
        for u, v, j in zip(U, V, range(ncol, ncol + k)):
            rob.have[u, v] = True
            rob.arc_col[int(u), int(v)] = j
        ncol += k

    for rob in robots:     # the first LP: the cheapest arcs of each vertex
        V = len(rob.tasks)
        k = min(init_arcs, V - 1)
        take = np.zeros((V, V), dtype=bool)
        order_out = np.argsort(rob.cost, axis=1, kind="stable")[:, :k]
        order_in = np.argsort(rob.cost, axis=0, kind="stable")[:k, :]
        take[np.repeat(np.arange(V), k), order_out.ravel()] = True
        take[order_in.ravel(), np.tile(np.arange(V), k)] = True
        take[0, :] = take[:, 0] = True           # every arc from and to home
        take &= np.isfinite(rob.cost)
        U, Vv = np.nonzero(take)
        add_arcs(rob, U, Vv)

    best = -np.inf
    lp_value = None
    additive = [None] * R
    rounds = pricing = num_cuts = 0
    limit_hit = False
    while rounds < max_rounds:
        rounds += 1
        # (HiGHS counts its time limit over all run() calls on one object)
        h.setOptionValue("time_limit", h.getRunTime() + max(0.1, time_limit - (time.perf_counter() - t0)))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            limit_hit = h.getModelStatus() == highspy.HighsModelStatus.kTimeLimit
            break
        sol = h.getSolution()
        pi = np.asarray(sol.row_dual)
        xval = np.asarray(sol.col_value)
        bound, rcs = _lagrangian(pi, robots, assign_row, use_row, cfg_row)
        if bound > best:
            best = bound
            additive = _additive(pi, robots, cfg_row)
        lp_value = h.getInfo().objective_function_value
        # price arcs in
        added = 0
        for rob, rc in zip(robots, rcs):
            rc = np.where(rob.have, 0.0, rc)
            neg = rc < -RC_TOL
            if not neg.any():
                continue
            U, V = _most_negative(rc, neg, params.price_per_vertex)
            add_arcs(rob, U, V)
            added += len(U)
        pricing += bool(added)
        # separate subtour cuts (valid inequalities, also while arcs are still being priced in)
        new = 0
        for rob in robots if cuts else ():
            for mask, t in _violated_cuts(rob, xval, ycol):
                cols = [rob.arc_col[u, v] for (u, v) in rob.arc_col if mask[u] and not mask[v]]
                row = add_row(0.0, inf, cols + [ycol[t, rob.r]], [1.0] * len(cols) + [-1.0])
                rob.cuts.append((row, mask, t))
                new += 1
        num_cuts += new
        if not new and not added:
            break
        if time.perf_counter() - t0 > time_limit:
            limit_hit = True
            break
    stats.update(lp_value=lp_value, rounds=rounds, pricing_rounds=pricing, cuts=num_cuts,
                 arcs=int(sum(r.have.sum() for r in robots)),
                 arcs_all=int(sum(np.isfinite(r.cost).sum() for r in robots)),
                 seconds=round(time.perf_counter() - t0, 3), time_limit_hit=limit_hit)
    return RoutingLP(float(best) if np.isfinite(best) else None, additive, stats)


def _lagrangian(pi, robots, assign_row, use_row, cfg_row):
    """L(pi) over all columns (see the module docstring) and the arcs' reduced costs per robot.
    pi is made sign-feasible first: <= rows (use, makespan) <= 0, >= rows (cuts) >= 0."""
    pi = pi.copy()
    for rob in robots:
        pi[rob.mk_row] = min(pi[rob.mk_row], 0.0)
        for row, _, _ in rob.cuts:
            pi[row] = max(pi[row], 0.0)
    for row in use_row.values():
        pi[row] = min(pi[row], 0.0)
    mk = -np.array([pi[rob.mk_row] for rob in robots])
    if mk.sum() <= 0:
        return -np.inf, [np.zeros_like(rob.cost) for rob in robots]
    scale = 1.0 / mk.sum()           # C drops out: sum over makespan rows of -pi = 1
    pi *= scale
    total = float(pi[assign_row].sum())
    rcs = []
    for rob in robots:
        r = rob.r
        pm = pi[rob.mk_row]
        # y[t, r]: rows assign, use (+1), cfg (-1), makespan (p), cuts where t is the cut's task
        ycut = {}
        for row, _, t in rob.cuts:
            ycut[t] = ycut.get(t, 0.0) + pi[row]
        for t, pt in rob.proc.items():
            rc = -(pi[assign_row[t]] + pi[use_row[t, r]] - pi[cfg_row[t, r]] + pm * pt)
            total += min(0.0, rc + ycut.get(t, 0.0))
        # w: use rows (-1), home in/out (-1)
        rc_w = -(-sum(pi[use_row[t, r]] for t in rob.proc) - pi[rob.in_row[0]] - pi[rob.out_row[0]])
        total += min(0.0, rc_w)
        # z[v]: in/out (-1), cfg (+1)
        for k in range(1, len(rob.tasks)):
            rc_z = -(-pi[rob.in_row[k]] - pi[rob.out_row[k]] + pi[cfg_row[rob.tasks[k], r]])
            total += min(0.0, rc_z)
        # arcs: in(v), out(u), makespan (c), cuts crossed
        rc = -(pi[rob.out_row][:, None] + pi[rob.in_row][None, :] + pm * np.where(
            np.isfinite(rob.cost), rob.cost, 0.0))
        for row, mask, _ in rob.cuts:
            rc -= pi[row] * (mask[:, None] & ~mask[None, :])
        rc = np.where(np.isfinite(rob.cost), rc, 0.0)
        total += float(np.minimum(rc, 0.0).sum())
        rcs.append(rc)
    return total, rcs


def _most_negative(rc, neg, per_vertex):
    """Up to per_vertex arcs with the most negative reduced cost out of each vertex."""
    U, V = [], []
    for u in np.nonzero(neg.any(axis=1))[0]:
        vs = np.nonzero(neg[u])[0]
        vs = vs[np.argsort(rc[u, vs], kind="stable")[:per_vertex]]
        U.extend([u] * len(vs))
        V.extend(vs)
    return np.array(U, dtype=int), np.array(V, dtype=int)


def _violated_cuts(rob, xval, ycol, tol=1e-4):
    """Exactly separated subtour cuts x(out of S) >= y[t]: per task t with y > 0, the max flow
    from t to home on the task graph with the arc values as capacities; a flow below y[t] gives
    the min cut's source side S (as a vertex mask)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow
    tasks = rob.tasks
    T = sorted(rob.proc)
    tid = {t: k + 1 for k, t in enumerate(T)}     # 0 = home
    a, b, f = [], [], []
    for (u, v), j in rob.arc_col.items():
        if j < len(xval) and xval[j] > 1e-9:     # (arcs priced in this round are 0)
            a.append(tid.get(tasks[u], 0))
            b.append(tid.get(tasks[v], 0))
            f.append(xval[j])
    m = len(T) + 1
    scale = 1e6
    cap = coo_matrix((np.round(np.array(f) * scale).astype(np.int64), (a, b)), shape=(m, m)).tocsr()
    cap.sum_duplicates()
    cap = cap.astype(np.int32)
    seen = set()
    out = []
    for t in T:
        yv = xval[ycol[t, rob.r]]
        if yv < tol:
            continue
        res = maximum_flow(cap, tid[t], 0)
        if res.flow_value / scale >= yv - tol:
            continue
        F = res.flow.tocsr()
        resid = (cap - F).tocsr()
        resid.data = np.maximum(resid.data, 0)
        resid.eliminate_zeros()
        S = breadth_first_order(resid, tid[t], directed=True, return_predecessors=False)
        key = tuple(sorted(S))
        if key in seen or 0 in key:
            continue
        seen.add(key)
        inS = np.zeros(m, dtype=bool)
        inS[list(S)] = True
        mask = np.array([inS[tid.get(tt, 0)] if tt >= 0 else False for tt in tasks])
        out.append((mask, t))
    return out


def _additive(pi, robots, cfg_row):
    """Per robot r, from the LP's duals scaled by its makespan row's dual (sigma = pi / mu_r), a
    lower bound on its route time that is additive in its task set S: for a fixed S the route's
    0/1 point lies in r's part of the LP (flow rows, configuration rows, subtour cuts, with y the
    indicator of S and w = 1), whose Lagrangian at sigma over the box [0, 1] is
        K_r + sum_{t in S} alpha_r[t],   alpha_r[t] = sigma_cfg[t] + sum of sigma over t's cuts,
        K_r = sigma_in[home] + sigma_out[home] + sum over arcs and z of min(0, reduced cost).
    sigma need not be optimal for this to hold (only sign-feasible: cut rows >= 0). Robots whose
    makespan row has dual 0 get None."""
    out = []
    for rob in robots:
        mu = -min(pi[rob.mk_row], 0.0)
        if mu <= 1e-9:
            out.append(None)
            continue
        sg = pi / mu
        for row, _, _ in rob.cuts:
            sg[row] = max(sg[row], 0.0)
        cost = np.where(np.isfinite(rob.cost), rob.cost, 0.0)
        rc = cost - (sg[rob.out_row][:, None] + sg[rob.in_row][None, :])
        alpha = {t: float(sg[cfg_row[t, rob.r]]) for t in rob.proc}
        for row, mask, t in rob.cuts:
            rc -= sg[row] * (mask[:, None] & ~mask[None, :])
            alpha[t] += float(sg[row])
        rc = np.where(np.isfinite(rob.cost), rc, 0.0)
        K = float(np.minimum(rc, 0.0).sum()) + float(sg[rob.in_row[0]] + sg[rob.out_row[0]])
        for k in range(1, len(rob.tasks)):
            rc_z = sg[rob.in_row[k]] + sg[rob.out_row[k]] - sg[cfg_row[rob.tasks[k], rob.r]]
            K += min(0.0, float(rc_z))
        out.append((alpha, K))
    return out


def additive_rcmax_bound(problem, lp: RoutingLP, *, time_limit: float = 30.0, seed: int = 0,
                         unit: float = 1e-3, beat: float | None = None):
    """A lower bound (s) on the min-max routing makespan with whole tasks per robot: R||Cmax
    whose time of task t on robot r is process + alpha_r[t] from the LP's additive route bounds
    (robots without one: process + the cheapest arc into one of the task's nodes), plus one job
    per robot, on that robot only, of K_r (capped by the shortest one-task route of any robot:
    a robot the optimum leaves idle has load 0 <= that cap <= the optimum). Negative task times
    are raised to 0 and their sum taken from K_r (the function stays below the route time for
    every task set); a robot whose K_r would go negative falls back to the cheapest arcs.
    Times are rounded down to integer `unit`s. Returns (bound in s or None, SolveResult).

    beat: a bound already known (s). A short local search first looks for an assignment of
    makespan <= beat in this R||Cmax; when there is one, the R||Cmax optimum cannot exceed it and
    (None, None) is returned without the proof (the answer max(beat, bound) is the same either
    way, only found faster)."""
    from robocell.balancing.rcmax import RcmaxProblem, solve_rcmax
    p = problem
    n, R = p.num_tasks, p.num_robots
    single = np.inf
    for r in range(R):
        c = np.asarray(p.cost[r])
        s = p.start_node[r]
        for t in range(n):
            for v in p.alternatives[t][r]:
                back = c[v, s] if p.closed else 0.0
                single = min(single, c[s, v] + p.process_time[t, r] + back)
    times = np.full((n + R, R), np.inf)
    for r in range(R):
        fn = lp.additive[r] if r < len(lp.additive) else None
        row = _with_process(p, r, fn) if fn is not None else None
        if row is None:
            row = _with_process(p, r, _cheapest_arcs(p, r))
        alpha, K = row
        for t, v in alpha.items():
            times[t, r] = v
        times[n + r, r] = min(K, single)
    units = np.where(np.isfinite(times), np.floor(times / unit + 1e-9), np.inf)
    if beat is not None:
        from robocell.balancing import _rcmax_fast as fast
        P = np.where(np.isfinite(units), units, 1e18)
        target = np.floor(beat / unit + 1e-9)
        mach = fast.iterated_local_search(P, min(1.0, time_limit / 4), int(seed), target=target)
        if max(P[mach == r, r].sum() for r in range(R)) <= target:
            return None, None
    res = solve_rcmax(RcmaxProblem(units), time_limit=time_limit, seed=seed)
    return (None if res.bound is None else float(res.bound) * unit), res


def _with_process(p, r, fn):
    """(alpha, K) -> (task -> process + alpha >= 0, K minus the negative parts), or None when
    that K is negative."""
    alpha, K = fn
    out = {}
    for t, a in alpha.items():
        v = float(p.process_time[t, r]) + a
        if v < 0:
            K += v
            v = 0.0
        out[t] = v
    return (out, K) if K >= 0 else None


def _cheapest_arcs(p, r):
    """The simple additive route bound: each task's cheapest arc into one of its nodes (from home
    or another task's node), K = the cheapest arc into home (0 for open routes)."""
    from robocell.balancing.routing import cheapest_in_arcs
    c = np.asarray(p.cost[r], float)
    task_nodes = [v for row in p.alternatives for v in row[r]]
    K = float(c[task_nodes, p.start_node[r]].min()) if (p.closed and task_nodes) else 0.0
    return cheapest_in_arcs(p, r), K
