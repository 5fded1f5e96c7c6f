"""Fewest synchronization points that enforce every zone order (thesis 3.3.1, model 3.2).

The precedence (event) graph of the programs has two nodes per segment, ``start(r, k)`` and
``end(r, k)``, and arcs

* ``start(r, k) -> end(r, k)`` (the segment runs) and ``end(r, k) -> start(r, k+1)`` (own
  sequence; the robot may wait between segments, at a *via-point*);
* one arc ``end(a, i) -> start(b, j)`` per *synchronization point*: robot ``a`` sets a signal
  after segment ``i``, robot ``b`` waits for it before segment ``j``.

A zone with order ``p`` before ``q`` is *enforced* when the graph has a path
``end(p, p_last) -> ... -> start(q, q_first)``: any chain of own-sequence arcs and signals, through
any robots (transitivity).  A synchronization point is *admissible* when the schedule already
satisfies it (``end(a, i) <= start(b, j)``): then the schedule, and so every zone order, is kept.
This is the covering model 3.2 with the "corner" of a zone moved anywhere along the graph.

Only non-dominated candidates are needed: for a pair ``(a, b)`` a point ``(i, j)`` implies every
``(i', j')`` with ``i' <= i`` and ``j' >= j``; so for each wait position ``j`` the latest admissible
signal ``i`` is kept, and for equal ``i`` the earliest ``j``.

Two methods: ``greedy`` (construction by largest number of newly enforced zones, then removal of
redundant points and 2-for-1 replacement) and ``milp`` (exact, HiGHS: one binary per candidate,
one unit flow per zone that may use a candidate arc only when it is chosen).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from robocell.highs import new_highs
from robocell.sync.problem import TIME_TOL, SyncInput

BIG = 1 << 30


@dataclass(frozen=True)
class Candidate:
    """An admissible synchronization point: ``a`` signals after ``i``, ``b`` waits before ``j``."""

    a: int
    i: int
    b: int
    j: int
    slack: float   # start(b, j) - end(a, i) in the schedule (>= 0)


def candidates(inp: SyncInput) -> list[Candidate]:
    """The non-dominated admissible synchronization points of every ordered robot pair."""
    ends = inp.ends()
    out = []
    for a in range(inp.num_robots):
        for b in range(inp.num_robots):
            if a == b or ends[a].size == 0 or inp.starts[b].size == 0:
                continue
            # latest signal i with end(a, i) <= start(b, j), for every j (ends are sorted)
            i_of_j = np.searchsorted(ends[a], inp.starts[b] + TIME_TOL, side="right") - 1
            last_i = -1
            for j, i in enumerate(i_of_j):
                if i < 0 or i == last_i:
                    continue
                last_i = int(i)
                out.append(Candidate(a, int(i), b, j, float(inp.starts[b][j] - ends[a][i])))
    return out


class Reach:
    """Reach table over flat segment indices; ``R[r]`` is robot r's (n_r, num_robots) block."""

    def __init__(self, flat, offsets):
        self.flat = flat
        self.offsets = offsets

    def __getitem__(self, r):
        return self.flat[self.offsets[r]:self.offsets[r + 1]]


def reach_table(inp: SyncInput, arcs) -> Reach:
    """``R[r][k, s]``: the first segment ``j`` of robot ``s`` whose start is reachable from
    ``end(r, k)`` in the event graph with synchronization ``arcs`` ((a, i, b, j) tuples); BIG when
    none.  ``R[r][k, r] = k + 1``.  Raises RuntimeError if the arcs make the graph cyclic."""
    sizes = np.array([d.size for d in inp.durations], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    total = int(off[-1])
    robot_of = np.repeat(np.arange(len(sizes), dtype=np.int64), sizes)
    k_of = np.arange(total, dtype=np.int64) - off[robot_of]
    arcs = np.asarray(list(arcs), dtype=np.int64).reshape(-1, 4)
    src = off[arcs[:, 0]] + arcs[:, 1]
    dst = off[arcs[:, 2]] + arcs[:, 3]
    order = np.argsort(src, kind="stable")
    ptr = np.zeros(total + 1, dtype=np.int64)
    np.add.at(ptr, src + 1, 1)
    ptr = np.cumsum(ptr)
    R, ok = _reach_kernel(robot_of, k_of, sizes, ptr, dst[order], len(sizes))
    if not ok:
        raise RuntimeError("synchronization arcs form a cycle (deadlock)")
    return Reach(R, off)


try:
    from numba import njit
except ImportError:  # pragma: no cover
    def njit(*a, **k):
        return lambda f: f


@njit(cache=True)
def _reach_kernel(robot_of, k_of, sizes, ptr, arc_dst, n):
    total = robot_of.shape[0]
    indeg = np.zeros(total, np.int64)
    for g in range(total):
        if k_of[g] > 0:
            indeg[g] += 1
    for t in range(arc_dst.shape[0]):
        indeg[arc_dst[t]] += 1
    order = np.empty(total, np.int64)
    tail = 0
    for g in range(total):
        if indeg[g] == 0:
            order[tail] = g
            tail += 1
    head = 0
    while head < tail:
        g = order[head]
        head += 1
        if k_of[g] + 1 < sizes[robot_of[g]]:
            indeg[g + 1] -= 1
            if indeg[g + 1] == 0:
                order[tail] = g + 1
                tail += 1
        for t in range(ptr[g], ptr[g + 1]):
            h = arc_dst[t]
            indeg[h] -= 1
            if indeg[h] == 0:
                order[tail] = h
                tail += 1
    R = np.full((total, n), BIG, np.int64)
    if tail < total:
        return R, False
    for idx in range(total - 1, -1, -1):
        g = order[idx]
        r = robot_of[g]
        if k_of[g] + 1 < sizes[r]:
            for s in range(n):
                if R[g + 1, s] < R[g, s]:
                    R[g, s] = R[g + 1, s]
        for t in range(ptr[g], ptr[g + 1]):
            h = arc_dst[t]
            for s in range(n):
                if R[h, s] < R[g, s]:
                    R[g, s] = R[h, s]
            b = robot_of[h]
            if k_of[h] < R[g, b]:
                R[g, b] = k_of[h]
        R[g, r] = k_of[g] + 1
    return R, True


def _gains(R, P, cands_arr, uncovered):
    """Boolean matrix (uncovered zones x candidates): adding the candidate enforces the zone."""
    a, i, b, j = cands_arr
    # from start(b, j) (through end(b, j)): first reachable segment of every robot
    Rs = R.flat[R.offsets[b] + j]
    Rs[np.arange(len(b)), b] = j
    u = np.asarray(uncovered, dtype=np.int64)
    p, pl, q, qf = (x[u] for x in P)
    src = R.flat[R.offsets[p] + pl]                 # (Z, robots)
    src[np.arange(len(p)), p] = pl                  # end(p, p_last) reaches end(p, i), i >= p_last
    return (src[:, a] <= i[None, :]) & (Rs[:, q].T <= qf[:, None])


def _prec_arrays(precs):
    """The precedences as arrays (p, p_last, q, q_first), for _uncovered."""
    return tuple(np.array([getattr(pr, f) for pr in precs], dtype=np.int64)
                 for f in ("p", "p_last", "q", "q_first"))


def _uncovered(inp, P, arcs):
    """(reach table, indices of the precedences (arrays P) the arcs do not enforce yet)."""
    R = reach_table(inp, arcs)
    p, pl, q, qf = P
    if not len(p):
        return R, []
    ok = R.flat[R.offsets[p] + pl, q] <= qf
    return R, [int(z) for z in np.flatnonzero(~ok)]


def cover_greedy(inp: SyncInput, cands: list[Candidate], *, time_limit: float = 10.0,
                 restarts: int = 50, seed: int = 0):
    """Greedy construction + redundancy removal, repeated ``restarts`` times with randomized
    choices (the first run deterministic), then 2-for-1 replacement on the best; stops improving
    after ``time_limit`` s (restarts use at most half of it).  Returns the chosen candidates."""
    t0 = time.perf_counter()
    t_end = t0 + time_limit
    t_restarts = t0 + time_limit / 2
    precs = inp.precedences()
    P = _prec_arrays(precs)
    arr = tuple(np.array([getattr(c, f) for c in cands], dtype=np.int64) for f in "aibj")
    slack = np.array([c.slack for c in cands])
    rng = np.random.default_rng(seed)

    def construct(noise):
        chosen: list[int] = []
        R, unc = _uncovered(inp, P, [])
        while unc:
            gain = _gains(R, P, arr, unc).sum(axis=0)
            best = int(gain.max()) if gain.size else 0
            if best == 0:
                raise RuntimeError("a zone cannot be enforced by admissible synchronization points")
            if noise:
                # randomized: near-best points (within 1.5 zones) may win
                score = gain + rng.uniform(0.0, 1.5, gain.size) * (gain > 0)
                c = int(np.argmax(score))
            else:
                ties = np.flatnonzero(gain == best)
                c = int(ties[np.argmax(slack[ties])])   # most slack: least sensitive to timing
            chosen.append(c)
            R, unc = _uncovered(inp, P, [_arc(cands[k]) for k in chosen])
        return prune(chosen)

    def prune(ch):
        for c in sorted(ch, key=lambda k: slack[k]):          # drop tight points first
            rest = [k for k in ch if k != c]
            if not _uncovered(inp, P, [_arc(cands[k]) for k in rest])[1]:
                ch = rest
        return ch

    chosen = construct(False)
    for _ in range(restarts):
        if time.perf_counter() > t_restarts or len(chosen) <= 1:
            break
        other = construct(True)
        if len(other) < len(chosen):
            chosen = other
    improved = True
    while improved and len(chosen) >= 2:
        improved = False
        for x in range(len(chosen)):
            if time.perf_counter() > t_end:
                break
            for y in range(x + 1, len(chosen)):
                rest = [k for t, k in enumerate(chosen) if t not in (x, y)]
                R, unc = _uncovered(inp, P, [_arc(cands[k]) for k in rest])
                full = np.flatnonzero(_gains(R, P, arr, unc).all(axis=0))
                if full.size:
                    chosen = prune(rest + [int(full[np.argmax(slack[full])])])
                    improved = True
                    break
            if improved:
                break
    return [cands[k] for k in chosen]


def _arc(c: Candidate):
    return (c.a, c.i, c.b, c.j)


def cover_milp(inp: SyncInput, cands: list[Candidate], *, time_limit=30.0, seed=0, warm=None):
    """Exact covering MILP on HiGHS (flow formulation).

    Returns ``(chosen candidates or None, status, objective, bound)``: status "optimal",
    "feasible" (time limit with a solution) or "no_solution".
    """
    import highspy

    precs = inp.precedences()
    sizes = [d.size for d in inp.durations]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(int) * 2
    num_nodes = int(off[-1])

    def s_node(r, k):
        return int(off[r] + 2 * k)

    def e_node(r, k):
        return int(off[r] + 2 * k + 1)

    # Edges: (tail, head, candidate index or -1)
    edges = []
    for r in range(inp.num_robots):
        for k in range(sizes[r]):
            edges.append((s_node(r, k), e_node(r, k), -1))
            if k + 1 < sizes[r]:
                edges.append((e_node(r, k), s_node(r, k + 1), -1))
    for c_idx, c in enumerate(cands):
        edges.append((e_node(c.a, c.i), s_node(c.b, c.j), c_idx))
    tails = np.array([e[0] for e in edges], dtype=int)
    heads = np.array([e[1] for e in edges], dtype=int)
    succ = [[] for _ in range(num_nodes)]
    pred = [[] for _ in range(num_nodes)]
    for k, (t, h, _) in enumerate(edges):
        succ[t].append(h)
        pred[h].append(t)

    def reach(start, adj):
        seen = np.zeros(num_nodes, bool)
        seen[start] = True
        stack = [start]
        while stack:
            u = stack.pop()
            for v in adj[u]:
                if not seen[v]:
                    seen[v] = True
                    stack.append(v)
        return seen

    nc = len(cands)
    cols_lb, cols_ub, cost, integ = [0.0] * nc, [1.0] * nc, [1.0] * nc, [1] * nc
    rows = []      # (dict col->coef, lo, hi)
    flow_cols = []  # per zone: (src, dst, {edge index: column})
    for pr in precs:
        src, dst = e_node(pr.p, pr.p_last), s_node(pr.q, pr.q_first)
        keep = reach(src, succ) & reach(dst, pred)
        if not keep[dst]:
            return None, "infeasible", None, None
        eidx = np.flatnonzero(keep[tails] & keep[heads])
        base = len(cols_lb)
        col_of = {}
        for t, e in enumerate(eidx):
            col_of[e] = base + t
            cols_lb.append(0.0)
            cols_ub.append(1.0)
            cost.append(0.0)
            integ.append(0)
        balance = {}
        for e in eidx:
            balance.setdefault(tails[e], {})[col_of[e]] = 1.0
            balance.setdefault(heads[e], {}).setdefault(col_of[e], 0.0)
            balance[heads[e]][col_of[e]] -= 1.0
        for node, coefs in balance.items():
            rhs = 1.0 if node == src else (-1.0 if node == dst else 0.0)
            rows.append((coefs, rhs, rhs))
        for e in eidx:
            c_idx = edges[e][2]
            if c_idx >= 0:
                rows.append(({col_of[e]: 1.0, c_idx: -1.0}, -highspy.kHighsInf, 0.0))
        flow_cols.append((src, dst, col_of))

    h = new_highs()
    h.setOptionValue("time_limit", float(time_limit))
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("threads", 1)
    lp = highspy.HighsLp()
    ncol = len(cols_lb)
    lp.num_col_, lp.num_row_ = ncol, len(rows)
    lp.col_cost_ = np.array(cost)
    lp.col_lower_ = np.array(cols_lb)
    lp.col_upper_ = np.array(cols_ub)
    lp.row_lower_ = np.array([r[1] for r in rows])
    lp.row_upper_ = np.array([r[2] for r in rows])
    cols = [[] for _ in range(ncol)]
    for ri, (coefs, _, _) in enumerate(rows):
        for ci, v in coefs.items():
            cols[ci].append((ri, v))
    start, index, value = [0], [], []
    for col in cols:
        for ri, v in col:
            index.append(ri)
            value.append(v)
        start.append(len(index))
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.array(start, dtype=np.int32)
    lp.a_matrix_.index_ = np.array(index, dtype=np.int32)
    lp.a_matrix_.value_ = np.array(value)
    lp.integrality_ = [highspy.HighsVarType.kInteger if t else highspy.HighsVarType.kContinuous
                       for t in integ]
    h.passModel(lp)
    if warm:
        start_x = _warm_start(warm, cands, edges, flow_cols, ncol)
        if start_x is not None:
            h.setSolution(ncol, np.arange(ncol, dtype=np.int32), start_x)
    h.run()
    model_status = h.getModelStatus()
    info = h.getInfo()
    has_sol = info.primal_solution_status == 2   # kSolutionStatusFeasible
    bound = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else None
    if bound is not None:
        bound = float(np.ceil(bound - 1e-6))      # integer objective
    if model_status == highspy.HighsModelStatus.kInfeasible:
        return None, "infeasible", None, None
    if not has_sol:
        return None, "no_solution", None, bound
    x = np.array(h.getSolution().col_value[:nc])
    chosen = [cands[k] for k in np.flatnonzero(x > 0.5)]
    status = "optimal" if model_status == highspy.HighsModelStatus.kOptimal else "feasible"
    obj = float(len(chosen))
    if status == "optimal":
        bound = obj
    return chosen, status, obj, bound


def _warm_start(warm, cands, edges, flow_cols, ncol):
    """Full MILP solution from chosen candidates: x, and per zone one path's unit flow."""
    chosen = {cands.index(c) for c in warm}
    x = np.zeros(ncol)
    x[list(chosen)] = 1.0
    for src, dst, col_of in flow_cols:
        adj = {}
        for e in col_of:
            t, h, c_idx = edges[e]
            if c_idx < 0 or c_idx in chosen:
                adj.setdefault(t, []).append((h, e))
        parent = {src: None}
        stack = [src]
        while stack and dst not in parent:
            u = stack.pop()
            for v, e in adj.get(u, []):
                if v not in parent:
                    parent[v] = (u, e)
                    stack.append(v)
        if dst not in parent:
            return None
        v = dst
        while parent[v] is not None:
            u, e = parent[v]
            x[col_of[e]] = 1.0
            v = u
    return x


