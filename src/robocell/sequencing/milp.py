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
               hint_objective: float | None = None):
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
    best_tour, best_obj, bound, proven = None, None, None, False
    rounds, cuts = 0, 0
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
            bound = best_obj if bound is None else bound
            proven = True
            break
        if len(comps) == 1:        # time limit inside the MILP with a single-cycle incumbent
            tour = _walk(comps[0], adj, succ, sym)
            best_tour, best_obj = tour, problem.tour_cost(tour)
            break
        for comp in comps:
            ks = sorted(set(int(node_cl[v]) for v in comp))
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
            cuts += 1
        if st != highspy.HighsModelStatus.kOptimal:
            break
    stats = {"rounds": rounds, "cuts": cuts, "seconds": time.perf_counter() - t0}
    return best_tour, best_obj, bound, proven, stats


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
