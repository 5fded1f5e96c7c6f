"""Exact GTSP by a MILP on HiGHS with lazily added cluster subtour cuts (closed tours).

Variables: y_v (node v visited), and x_e per edge (symmetric costs) or x_uv per arc (asymmetric)
between nodes of different clusters. Constraints: one node per cluster; degree 2 y_v (symmetric) or
in = out = y_v (asymmetric). Integer solutions with several cycles are cut off by the cluster-union
subtour cut (Fischetti, Salazar & Toth 1997): for the node set W of all clusters touched by one
cycle, x(delta(W)) >= 2 (symmetric) or x(out(W)) >= 1 (asymmetric) -- valid because every cluster
is visited exactly once. The loop re-solves until one cycle remains (then optimal) or time runs out
(the last MILP dual bound is still a valid lower bound).

Handles closed tours without precedences (start_cluster is free by rotation); other problems go to
the CP-SAT model.
"""
from __future__ import annotations

import time

import numpy as np

from robocell.sequencing.problem import GTSPProblem


def solve_milp(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
               hint_objective: float | None = None, verbose: bool = False):
    """Returns (tour | None, objective | None, bound | None, proven: bool, stats)."""
    import highspy

    t0 = time.perf_counter()
    if problem.precedences or not problem.closed:
        raise ValueError("milp handles closed tours without precedences")
    n, m = problem.num_nodes, problem.num_clusters
    node_cl = problem.node_cluster()
    C = problem.cost
    sym = problem.is_symmetric()
    if sym:
        iu, ju = np.triu_indices(n, 1)
    else:
        iu, ju = np.nonzero(~np.eye(n, dtype=bool))
    keep = node_cl[iu] != node_cl[ju]
    iu, ju = iu[keep], ju[keep]
    ne = len(iu)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("threads", 1)
    inf = highspy.kHighsInf
    nv = ne + n                     # x first, then y
    cost = np.concatenate([C[iu, ju], np.zeros(n)])
    h.addVars(nv, np.zeros(nv), np.ones(nv))
    h.changeColsCost(nv, np.arange(nv, dtype=np.int32), cost)
    h.changeColsIntegrality(nv, np.arange(nv, dtype=np.int32),
                            np.full(nv, highspy.HighsVarType.kInteger))
    # rows: cluster (sum y = 1); degree rows
    starts, idx, val, lo, up = [], [], [], [], []
    nnz = 0
    for c in problem.clusters:
        starts.append(nnz)
        idx.extend(ne + v for v in c)
        val.extend([1.0] * len(c))
        nnz += len(c)
        lo.append(1.0)
        up.append(1.0)
    e = np.arange(ne)
    if sym:
        inc = [[] for _ in range(n)]
        for k in range(ne):
            inc[iu[k]].append(k)
            inc[ju[k]].append(k)
        for v in range(n):
            starts.append(nnz)
            idx.extend(inc[v] + [ne + v])
            val.extend([1.0] * len(inc[v]) + [-2.0])
            nnz += len(inc[v]) + 1
            lo.append(0.0)
            up.append(0.0)
    else:
        order_out = np.argsort(iu, kind="stable")
        order_in = np.argsort(ju, kind="stable")
        out_ptr = np.searchsorted(iu[order_out], np.arange(n + 1))
        in_ptr = np.searchsorted(ju[order_in], np.arange(n + 1))
        for v in range(n):
            for arcs in (e[order_out[out_ptr[v]:out_ptr[v + 1]]],
                         e[order_in[in_ptr[v]:in_ptr[v + 1]]]):
                starts.append(nnz)
                idx.extend(arcs.tolist() + [ne + v])
                val.extend([1.0] * len(arcs) + [-1.0])
                nnz += len(arcs) + 1
                lo.append(0.0)
                up.append(0.0)
    h.addRows(len(lo), np.array(lo), np.array(up), nnz, np.array(starts, dtype=np.int32),
              np.array(idx, dtype=np.int32), np.array(val))
    if sym and m >= 3:
        # x(v : K) <= y_v: a visited node has its two neighbours in two different clusters
        rows_s, rows_i, nnz2 = [], [], 0
        ek = node_cl[ju]
        ek2 = node_cl[iu]
        by_v = [[] for _ in range(n)]
        for k in range(ne):
            by_v[iu[k]].append((int(ek[k]), k))
            by_v[ju[k]].append((int(ek2[k]), k))
        lo2, up2, st2, id2, va2 = [], [], [], [], []
        for v in range(n):
            groups = {}
            for K, k in by_v[v]:
                groups.setdefault(K, []).append(k)
            for K, ks in groups.items():
                if len(ks) < 2:
                    continue          # a single edge is already bounded by y_v via the degree row
                st2.append(nnz2)
                id2.extend(ks + [ne + v])
                va2.extend([1.0] * len(ks) + [-1.0])
                nnz2 += len(ks) + 1
                lo2.append(-inf)
                up2.append(0.0)
        if lo2:
            h.addRows(len(lo2), np.array(lo2), np.array(up2), nnz2, np.array(st2, dtype=np.int32),
                      np.array(id2, dtype=np.int32), np.array(va2))
    best_tour, best_obj, bound, proven = None, None, None, False
    rounds, cuts = 0, 0
    # root: LP relaxation with cluster-union subtour cuts separated exactly (Stoer-Wagner on the
    # cluster-contracted support graph; asymmetric x(out W) >= 1 <=> symmetrized x(delta W) >= 2)
    allv = np.arange(nv, dtype=np.int32)
    h.changeColsIntegrality(nv, allv, np.full(nv, highspy.HighsVarType.kContinuous))
    added = set()
    lp_rounds = 0
    while time.perf_counter() - t0 < 0.5 * time_limit and lp_rounds < 500:
        h.setOptionValue("time_limit", float(max(0.05, 0.5 * time_limit - (time.perf_counter() - t0))))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            break
        lp_rounds += 1
        lp_obj = float(h.getInfo().objective_function_value)
        bound = lp_obj if bound is None else max(bound, lp_obj)
        if verbose:
            print(f"lp round {lp_rounds}: {lp_obj:.1f}, {cuts} cuts, "
                  f"{time.perf_counter() - t0:.1f} s")
        if hint_objective is not None and _rounded_bound(problem, lp_obj) >= hint_objective - 1e-6:
            stats = {"lp_rounds": lp_rounds, "mip_rounds": 0, "cuts": cuts,
                     "seconds": time.perf_counter() - t0}
            return None, None, _rounded_bound(problem, lp_obj), False, stats
        xs = np.asarray(h.getSolution().col_value)[:ne]
        Wc = np.zeros((m, m))
        np.add.at(Wc, (node_cl[iu], node_cl[ju]), xs)
        Wc = Wc + Wc.T
        new = 0
        for val, side in _phase_cuts(Wc):
            if val >= 2.0 - 1e-6:
                continue
            key = frozenset(side) if len(side) <= m // 2 else frozenset(set(range(m)) - set(side))
            if key in added:
                continue
            added.add(key)
            _add_cut(h, problem, key, iu, ju, sym, n, inf)
            cuts += 1
            new += 1
        if new == 0:
            ys = np.asarray(h.getSolution().col_value)[ne:]
            for S, i in _node_cuts(xs, ys, iu, ju, node_cl, m, n, sym,
                                   t0 + 0.5 * time_limit):
                key = (S, i)
                if key in added:
                    continue
                added.add(key)
                W = np.zeros(n, dtype=bool)
                W[list(S)] = True
                crossing = (np.flatnonzero(W[iu] != W[ju]) if sym
                            else np.flatnonzero(W[iu] & ~W[ju]))
                idx = np.concatenate([crossing, [ne + i]]).astype(np.int32)
                val = np.concatenate([np.ones(len(crossing)), [-2.0 if sym else -1.0]])
                h.addRow(0.0, inf, len(idx), idx, val)
                cuts += 1
                new += 1
        if new == 0:
            break
    h.changeColsIntegrality(nv, allv, np.full(nv, highspy.HighsVarType.kInteger))
    while True:
        left = time_limit - (time.perf_counter() - t0)
        if left <= 0.05:
            break
        h.setOptionValue("time_limit", float(left))
        h.run()
        st = h.getModelStatus()
        info = h.getInfo()
        rounds += 1
        if info.mip_dual_bound is not None and np.isfinite(info.mip_dual_bound):
            bound = float(info.mip_dual_bound) if bound is None else max(bound,
                                                                         float(info.mip_dual_bound))
        if st == highspy.HighsModelStatus.kInfeasible:
            break
        if info.primal_solution_status != 2:       # no feasible integer point
            break
        xs = np.asarray(h.getSolution().col_value)
        sel = np.flatnonzero(xs[:ne] > 0.5)
        # components of the chosen edges
        succ = {}
        adj = {}
        for k in sel:
            a, b = int(iu[k]), int(ju[k])
            succ.setdefault(a, []).append(b)
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
        seen, comps = set(), []
        for v in adj:
            if v in seen:
                continue
            comp, stack = [], [v]
            seen.add(v)
            while stack:
                u = stack.pop()
                comp.append(u)
                for w in adj[u]:
                    if w not in seen:
                        seen.add(w)
                        stack.append(w)
            comps.append(comp)
        if len(comps) == 1 and st == highspy.HighsModelStatus.kOptimal:
            tour = _walk(comps[0], adj, succ, sym)
            best_tour, best_obj = tour, problem.tour_cost(tour)
            bound = best_obj
            proven = True
            break
        if len(comps) == 1:        # time limit inside the MILP with a single-cycle incumbent
            tour = _walk(comps[0], adj, succ, sym)
            best_tour, best_obj = tour, problem.tour_cost(tour)
            break
        for comp in comps:
            _add_cut(h, problem, set(int(node_cl[v]) for v in comp), iu, ju, sym, n, inf)
            cuts += 1
        if st != highspy.HighsModelStatus.kOptimal:
            break
    stats = {"lp_rounds": lp_rounds, "mip_rounds": rounds, "cuts": cuts,
             "seconds": time.perf_counter() - t0}
    return best_tour, best_obj, bound, proven, stats


def _rounded_bound(problem, bound):
    """With integral costs every tour cost is an integer: round the bound up (1e-6 tolerance)."""
    off = problem.cost[~np.eye(problem.num_nodes, dtype=bool)]
    if np.all(off == np.round(off)):
        return float(np.ceil(bound - 1e-6))
    return bound


def _add_cut(h, problem, ks, iu, ju, sym, n, inf):
    """x(delta(W)) >= 2 (symmetric) or x(out(W)) >= 1 for W = union of the clusters ks."""
    W = np.zeros(n, dtype=bool)
    for k in ks:
        W[problem.clusters[k]] = True
    if sym:
        crossing = np.flatnonzero(W[iu] != W[ju])
        rhs = 2.0
    else:
        crossing = np.flatnonzero(W[iu] & ~W[ju])
        rhs = 1.0
    h.addRow(rhs, inf, len(crossing), crossing.astype(np.int32), np.ones(len(crossing)))


def _node_cuts(xs, ys, iu, ju, node_cl, m, n, sym, deadline, scale=1_000_000):
    """Violated node GSECs x(delta(S)) >= 2 y_i (sym) / x(out(S)) >= y_i (asym), i in S, S
    disjoint from a whole cluster K: exact separation by max-flow from i to the contracted K."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow

    sup = xs > 1e-7
    a, b, w = iu[sup], ju[sup], np.rint(xs[sup] * scale).astype(np.int64)
    if sym:
        a, b, w = np.concatenate([a, b]), np.concatenate([b, a]), np.concatenate([w, w])
    found = []
    factor = 2.0 if sym else 1.0
    cand = np.flatnonzero(ys > 1e-4)
    for K in range(m):
        if time.perf_counter() > deadline:
            break
        inK = node_cl == K
        aa = np.where(inK[a], n, a)
        bb = np.where(inK[b], n, b)
        keep = aa != bb
        G = csr_matrix((w[keep], (aa[keep], bb[keep])), shape=(n + 1, n + 1), dtype=np.int64)
        G.sum_duplicates()
        G = G.astype(np.int32)
        for i in cand:
            if inK[i]:
                continue
            need = factor * ys[i] * scale
            res = maximum_flow(G, int(i), n)
            if res.flow_value >= need - 1e-6 * scale:
                continue
            R = (G - res.flow).tocsr()
            R.data[R.data <= 0] = 0
            R.eliminate_zeros()
            S = breadth_first_order(R, int(i), directed=True, return_predecessors=False)
            S = frozenset(int(v) for v in S if v < n)
            found.append((S, int(i)))
    return found


def _phase_cuts(W):
    """Stoer-Wagner: the cut of every phase as (value, list of original vertices on one side).

    The minimum over the phases is the global minimum cut of the symmetric weight matrix W.
    """
    W = W.astype(float).copy()
    m = len(W)
    groups = [[i] for i in range(m)]
    active = np.ones(m, dtype=bool)
    out = []
    for _ in range(m - 1):
        idx = np.flatnonzero(active)
        a0 = idx[0]
        in_a = np.zeros(m, dtype=bool)
        in_a[a0] = True
        w = W[a0].copy()
        prev, last = a0, a0
        for _ in range(len(idx) - 1):
            cand = np.where(active & ~in_a, w, -np.inf)
            z = int(np.argmax(cand))
            in_a[z] = True
            prev, last = last, z
            lastw = w[z]
            w += W[z]
        out.append((float(lastw), list(groups[last])))
        # merge last into prev
        W[prev] += W[last]
        W[:, prev] += W[:, last]
        W[prev, prev] = 0.0
        W[last] = 0.0
        W[:, last] = 0.0
        groups[prev] += groups[last]
        active[last] = False
    return out


def _walk(comp, adj, succ, sym):
    start = comp[0]
    tour, prev, cur = [start], None, start
    while True:
        nxt = succ[cur][0] if not sym else next(w for w in adj[cur] if w != prev) \
            if len(adj[cur]) > 1 or prev is None else adj[cur][0]
        if nxt == start:
            break
        tour.append(nxt)
        prev, cur = cur, nxt
        if len(tour) > len(comp):
            break
    return tour
