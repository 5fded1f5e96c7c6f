"""Exact GTSP by a MILP on HiGHS with a root cutting-plane loop (closed tours).

Variables: y_v (node v visited), and x_e per edge (symmetric costs) or x_uv per arc (asymmetric)
between nodes of different clusters. Constraints: one node per cluster; degree 2 y_v (symmetric) or
in = out = y_v (asymmetric); x(v : K) <= y_v.

Root LP: repeatedly solve and add violated
  * cluster-union subtour cuts (Fischetti, Salazar & Toth 1997): for W a union of clusters,
    x(delta(W)) >= 2 (sym) / x(out(W)) >= 1 (asym), separated exactly by Stoer-Wagner on the
    cluster-contracted support graph;
  * cluster-pair GSECs: for clusters K_a != K_b and a node set S,
    x(delta(S)) >= 2 (y(S & K_a) + y(K_b - S) - 1) (asym: x(out(S)) >= y(S & K_a) + y(K_b - S) - 1),
    valid because a tour through a node of K_a in S and a node of K_b outside S leaves S; separated
    exactly by one max-flow per cluster pair (see ``_pair_cuts``).
  * blossoms (2-matching inequalities, symmetric) x(T) - x(delta(H) - T) <= |T| - 1 by the
    odd-component heuristic (``_blossom_cuts``).
Cuts go in the sparse equivalent form x(E(T)) <= ... (T the smaller side, by the degree
equations); cuts with slack are dropped between rounds. Long roots (dense model, from round
root_fix_from on): reduced-cost fixing against the hint in every round (edges with reduced cost
above UB - LB deleted, nodes fixed at 0; the hint's stay), and (from round vk_lazy_from) the
x(v : K) <= y_v rows with slack dropped and separated lazily (all back for the MILP). Roots
whose LP has many nonzeros at round root_fix_early (40d198, the 39-40 cluster instances) fix
from that round on. From the fixing round on, tight cut rows with a zero dual are dropped too (a degenerate LP keeps many of them; the rows
are dense, and HiGHS's time per iteration grows with the nonzeros); a cut separated again after
such a drop stays while tight, so the loop cannot cycle. The root runs for lp_share of the time, or
up to root_extend while the bound's recent climb extrapolates to the hint (40d198's root closes the
gap by itself after about 90 rounds). When the (integer-rounded) LP bound reaches the
heuristic's objective the heuristic tour is optimal. Otherwise the MILP is solved with the
binding cuts, the heuristic tour as incumbent (edges and nodes whose LP reduced cost exceeds
UB - LB fixed at 0; HiGHS's sub-MIP heuristics off, mip_submip_heuristics), and cuts at integer
solutions with several cycles: HiGHS is interrupted at
such an improving solution (its callbacks cannot reject it), which is cut off by cluster-union and
cluster-pair cuts, and the MILP is solved again with the incumbent, until one cycle remains (then
optimal) or time runs out (the last dual bound is still a valid lower bound).

Sparse mode (symmetric, > sparse_min_nodes nodes): the model starts with candidate edges (each
node's sparse_k cheapest, the cheapest of every cluster pair, the hint tour) and prices the
others with the LP duals; LP value + negative reduced costs is the valid bound; the MILP gets the
edges whose reduced cost is within UB - LB (its bound is a proof only if all of them fit).

Handles closed tours without precedences (start_cluster is free by rotation); other problems go to
the CP-SAT model. The lower-case names are the fields of GTSPMilpParams.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.highs import new_highs
from robocell.sequencing.params import GTSPMilpParams
from robocell.sequencing.problem import GTSPProblem


def gtsp_milp(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
              hint_objective: float | None = None, hint_tour=None, lp_only: bool = False,
              verbose: bool = False, sparse: bool | None = None,
              params: GTSPMilpParams = GTSPMilpParams()):
    """The backend of solve_gtsp's milp method. Returns (tour | None, objective | None,
    bound | None, proven: bool, stats). ``params``: GTSPMilpParams.

    ``lp_only``: stop after the root LP cutting-plane loop (bound only; used by the tests).
    ``sparse``: start from a candidate edge set (with the hint tour's edges) and price the others
    (default: symmetric with more than params.sparse_min_nodes nodes; needs hint_tour)."""
    import highspy

    t0 = time.perf_counter()
    P = params
    if not isinstance(P, GTSPMilpParams):
        raise TypeError("params must be a GTSPMilpParams")
    if problem.precedences or not problem.closed:
        raise ValueError("milp handles closed tours without precedences")
    n, m = problem.num_nodes, problem.num_clusters
    node_cl = problem.node_cluster()
    C = problem.cost
    sym = problem.is_symmetric()
    if sparse is None:
        sparse = sym and n > P.sparse_min_nodes
    # (the hint tour keeps the restricted LP feasible)
    sparse = bool(sparse and sym and m >= 3 and hint_tour is not None and len(hint_tour) == m)
    if sparse:
        iu, ju = _candidate_edges(C, node_cl, problem.clusters, hint_tour, P.sparse_k,
                                  P.sparse_per_pair)
    else:
        if sym:
            iu, ju = np.triu_indices(n, 1)
        else:
            iu, ju = np.nonzero(~np.eye(n, dtype=bool))
        keep = node_cl[iu] != node_cl[ju]
        iu, ju = iu[keep], ju[keep]
    ne = len(iu)
    # column layout: x of the initial edges, then y (yoff + v), then x of priced edges (xcol)
    yoff = ne
    xcol = np.arange(ne, dtype=np.int64)
    h = new_highs()
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("threads", 1)
    inf = highspy.kHighsInf
    nv = ne + n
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
        idx.extend(yoff + v for v in c)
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
            idx.extend(inc[v] + [yoff + v])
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
                idx.extend(arcs.tolist() + [yoff + v])
                val.extend([1.0] * len(arcs) + [-1.0])
                nnz += len(arcs) + 1
                lo.append(0.0)
                up.append(0.0)
    h.addRows(len(lo), np.array(lo), np.array(up), nnz, np.array(starts, dtype=np.int32),
              np.array(idx, dtype=np.int32), np.array(val))
    vk_v, vk_k = [], []             # the (v, K) of each x(v : K) <= y_v row, in row order
    vk_lazy = P.vk_lazy and sym and m >= 3 and not sparse   # (pricing needs every row's dual)
    vk_base = set()                 # (v, K) of the x(v : K) <= y_v base rows still in the LP
    if sym and m >= 3 and not vk_lazy:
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
                id2.extend(ks + [yoff + v])
                va2.extend([1.0] * len(ks) + [-1.0])
                nnz2 += len(ks) + 1
                lo2.append(-inf)
                up2.append(0.0)
                vk_v.append(v)
                vk_k.append(K)
        if lo2:
            h.addRows(len(lo2), np.array(lo2), np.array(up2), nnz2, np.array(st2, dtype=np.int32),
                      np.array(id2, dtype=np.int32), np.array(va2))
    vk_v, vk_k = np.array(vk_v, dtype=np.int64), np.array(vk_k, dtype=np.int64)
    vk_row = np.full((n, m), -1, dtype=np.int64)
    vk_row[vk_v, vk_k] = m + n + np.arange(len(vk_v))
    best_tour, best_obj, bound, proven = None, None, None, False
    rounds, cuts, blossoms = 0, 0, 0
    hint_edges, hint_nodes = set(), set()     # (kept free by reduced-cost fixing)
    if hint_tour is not None:
        t = [int(v) for v in hint_tour]
        hint_nodes = set(t)
        for a, b in zip(t, t[1:] + t[:1]):
            hint_edges |= {(a, b), (b, a)} if sym else {(a, b)}
    yfixed = np.zeros(n, dtype=bool)          # nodes fixed at 0 by reduced-cost fixing
    root_fixed = 0                            # edges removed and nodes fixed in the root loop
    # root: LP relaxation with cluster-union subtour cuts separated exactly (Stoer-Wagner on the
    # cluster-contracted support graph; asymmetric x(out W) >= 1 <=> symmetrized x(delta W) >= 2)
    allv = np.arange(nv, dtype=np.int32)
    h.changeColsIntegrality(nv, allv, np.full(nv, highspy.HighsVarType.kContinuous))
    added = set()
    ever, sticky = set(), set()   # keys of every cut added so far; of those added again

    def new_cut(key) -> bool:
        """Whether the cut `key` is not in the LP; if so it is recorded as added (and as sticky
        when it was added before and dropped since)."""
        if key in added:
            return False
        added.add(key)
        (sticky if key in ever else ever).add(key)
        return True
    zero_dropped = 0              # tight cut rows dropped for a zero dual
    cut_keys = []       # (key, upper, node mask T) of each cut row, in row order after nbase
    cut_age = np.zeros(0, dtype=int)   # rounds in a row with slack, per cut row
    nbase = h.getNumRow()
    lp_rounds = 0
    have = None
    if sparse:
        have = np.zeros((n, n), dtype=bool)
        have[iu, ju] = True
        have[ju, iu] = True
        have[node_cl[:, None] == node_cl[None, :]] = True
    priced_ok = not sparse      # True once the LP is optimal over all edges (bound valid)
    priced, last_price = 0, -1
    lp_obj, last_lp, hist, new_hist = None, None, [], []
    rd = cd = None
    lp_end = P.lp_share * time_limit      # root loop deadline (extended while the bound climbs)
    trace = []                          # (seconds, LP value) per root round
    fix_from = P.root_fix_from            # root fixing and zero-dual cut dropping from that round
    while time.perf_counter() - t0 < lp_end and lp_rounds < 500:
        # (for an LP, HiGHS's time_limit is on its run time summed over all run() calls of the
        # object: measured with highspy 1.16; for a MIP it is per run)
        h.setOptionValue("time_limit", h.getRunTime()
                         + float(max(0.05, lp_end - (time.perf_counter() - t0))))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            priced_ok = not sparse
            if verbose:
                print("LP status", h.modelStatusToString(h.getModelStatus()))
            break
        lp_rounds += 1
        lp_obj = float(h.getInfo().objective_function_value)
        if not sparse:
            bound = lp_obj if bound is None else max(bound, lp_obj)
        if verbose:
            print(f"lp round {lp_rounds}: {lp_obj:.1f}, {cuts} cuts, {h.getNumRow()} rows, "
                  f"{len(iu)} edges, {h.getNumNz()} nonzeros, {h.getInfo().simplex_iteration_count} "
                  f"iterations, HiGHS {h.getRunTime():.1f} s, CPU {time.process_time():.1f} s, "
                  f"{time.perf_counter() - t0:.1f} s")
        if (hint_objective is not None and bound is not None
                and _rounded_bound(problem, bound) >= hint_objective - 1e-6):
            stats = {"lp_rounds": lp_rounds, "mip_rounds": 0, "cuts": cuts, "edges": len(iu),
                     "root_fixed": root_fixed, "zero_dropped": zero_dropped,
                     "seconds": time.perf_counter() - t0}
            return None, None, _rounded_bound(problem, bound), False, stats
        if lp_rounds == P.root_fix_early and h.getNumNz() >= P.root_fix_early_nnz:
            fix_from = P.root_fix_early
        hist.append(lp_obj)
        trace.append((time.perf_counter() - t0, lp_obj))
        if P.root_extend and not sparse and hint_objective is not None and len(trace) > 10:
            # a bound that climbs steadily (40d198: about 90 rounds, each a few units) reaches
            # the hint sooner in the root than in HiGHS's branch and bound: keep cutting while
            # the rate of the last 10 rounds extrapolates to the hint within root_extend
            (ta, la), (tb, lb) = trace[-11], trace[-1]
            rate = (lb - la) / max(tb - ta, 1e-9)
            need = float(hint_objective) - lb
            lp_end = (P.root_extend * time_limit if rate > 0 and tb + need / rate
                      <= P.root_extend * time_limit else P.lp_share * time_limit)
        # tailing off: flat bound over stall_rounds rounds with few cuts per round (a flat
        # bound with many cuts, e.g. 36brg180's plateaus, can still jump)
        stalled = (len(hist) > P.stall_rounds
                   and lp_obj <= hist[-1 - P.stall_rounds] + 1e-5 * max(1.0, abs(lp_obj))
                   and np.mean(new_hist[-P.stall_rounds:]) < P.stall_cuts)
        if stalled and not sparse:
            break           # tailing off (cuts keep coming without raising the bound)
        sol = h.getSolution()
        cols = np.asarray(sol.col_value)
        xs = cols[xcol]
        ys = cols[yoff:yoff + n]
        rd = np.asarray(sol.row_dual) if sparse else None    # duals of the rows still in the LP
        cd = np.asarray(sol.col_dual)
        if (P.root_fixing and not sparse and hint_objective is not None
                and lp_rounds >= fix_from):
            # reduced-cost fixing inside the loop (smaller LP and cut rows); see _root_fixing
            gap = float(hint_objective) - lp_obj + 1e-6 * max(1.0, abs(hint_objective))
            iu, ju, xcol, yoff, cd, keep_e, nfix = _root_fixing(h, iu, ju, xcol, yoff, cd, n,
                                                                gap, hint_edges, hint_nodes,
                                                                yfixed, P.root_fix_min_drop)
            xs = xs[keep_e]
            root_fixed += int((~keep_e).sum()) + nfix
            if verbose and (nfix or not keep_e.all()):
                print(f"  root fixing (gap {gap:.1f}): {int((~keep_e).sum())} edges removed, "
                      f"{nfix} nodes fixed, {len(iu)} edges left")
        last_lp = ((iu, ju, xs), ys)
        if len(cut_keys) > P.drop_min_cuts:
            # drop cuts with slack (keeps the LP small; a dropped cut may be separated again)
            rv = np.asarray(sol.row_value)[nbase:]
            ru = np.array([k[1] for k in cut_keys])
            loose = ru - rv > 1e-3
            if P.drop_zero_dual and lp_rounds >= fix_from:
                # (a degenerate LP has many tight cuts with a zero dual: they go too)
                rdu = np.asarray(sol.row_dual)[nbase:]
                # (a cut that was dropped and separated again stays while tight: no cycling)
                zero = (~loose & (np.abs(rdu) < 1e-9)
                        & np.array([k[0] not in sticky for k in cut_keys], dtype=bool))
                zero_dropped += int(zero.sum())
                loose |= zero
            if len(cut_age) < len(cut_keys):
                cut_age = np.concatenate([cut_age, np.zeros(len(cut_keys) - len(cut_age), int)])
            cut_age = np.where(loose, cut_age + 1, 0)
            if vk_lazy:         # (the lazy x(v : K) <= y_v rows stay: no cycling in and out)
                cut_age[[i for i, k in enumerate(cut_keys)
                         if isinstance(k[0], tuple) and k[0][0] == "vk"]] = 0
            slack = np.flatnonzero(cut_age >= P.drop_age)
            if len(slack) > 0:
                h.deleteRows(len(slack), (nbase + slack).astype(np.int32))
                drop = set(slack.tolist())
                for i in slack:
                    added.discard(cut_keys[i][0])
                cut_keys = [k for i, k in enumerate(cut_keys) if i not in drop]
                cut_age = np.delete(cut_age, slack)
                if sparse:
                    rd = np.delete(rd, nbase + slack)
        if (P.vk_lazy_late and not vk_lazy and not sparse and sym and m >= 3
                and lp_rounds >= P.vk_lazy_from and len(vk_v)):
            # a long root: the x(v : K) <= y_v rows with slack go, the others stay, violated
            # ones come back as cuts (the MILP gets all of them again)
            rvk = np.asarray(sol.row_value)[m + n:m + n + len(vk_v)]
            gone = np.flatnonzero(rvk < -1e-3)
            if len(gone):
                h.deleteRows(len(gone), (m + n + gone).astype(np.int32))
                nbase -= len(gone)
            kept = np.ones(len(vk_v), dtype=bool)
            kept[gone] = False
            vk_base = set(zip(vk_v[kept].tolist(), vk_k[kept].tolist()))
            vk_lazy = True
            vk_row = None       # (the row layout changed; used by sparse pricing only)
        Wc = np.zeros((m, m))
        np.add.at(Wc, (node_cl[iu], node_cl[ju]), xs)
        Wc = Wc + Wc.T
        new = 0
        buf = _RowBuffer()
        # (sparse and stalled: no separation; price, and stop if nothing is priced in)
        for val, side in (_phase_cuts(Wc) if not stalled else []):
            if val >= 2.0 - 1e-6:
                continue
            key = frozenset(side) if len(side) <= m // 2 else frozenset(set(range(m)) - set(side))
            if not new_cut(key):
                continue
            cut_keys.append((key, *_add_cut(buf, problem, key, iu, ju, sym, n, inf, xcol)))
            cuts += 1
            new += 1
        if m >= 3 and not stalled:  # (the cluster-pair cuts dominate the cluster-union ones)
            pend = []
            for S, ka, kb in _pair_cuts(xs, ys, iu, ju, node_cl, problem.clusters, m, n, sym,
                                        t0 + lp_end, P.max_pair_cuts):
                key = (S, ka, kb)
                if not new_cut(key):
                    continue
                pend.append(key)
            for key, T in zip(pend, _add_pair_cuts(buf, problem, pend, iu, ju, n, yoff, xcol)):
                cut_keys.append((key, 1.0, T))
                cuts += 1
                new += 1
        if vk_lazy and not stalled:
            for v, K in _vk_cuts(iu, ju, xs, ys, node_cl, n, m):
                key = ("vk", v, K)
                if not new_cut(key):
                    continue
                cut_keys.append((key, *_add_vk(buf, problem, v, K, iu, ju, n, yoff, xcol)))
                cuts += 1
                new += 1
        if sym and m >= 3 and not stalled:
            for H, teeth in _blossom_cuts(iu, ju, xs, n):
                key = ("blossom", H, teeth)
                if not new_cut(key):
                    continue
                cut_keys.append((key, *_add_blossom(buf, H, teeth, iu, ju, n, yoff, xcol)))
                cuts += 1
                blossoms += 1
                new += 1
        if sparse and (new == 0 or lp_rounds - last_price >= P.price_every):
            # price every absent edge with the LP duals (degree, x(v:K) and cut rows); the LP
            # value plus the negative reduced costs (each x <= 1) is a valid lower bound
            last_price = lp_rounds
            pu, pw, prc, negsum = _price(C, node_cl, rd, m, n, vk_row, nbase, cut_keys, have,
                                         -1e-7, P.price_add)
            lag = lp_obj + negsum
            bound = lag if bound is None else max(bound, lag)
            if verbose:
                print(f"  pricing: {len(pu)} edges with negative reduced cost (sum {negsum:.1f}),"
                      f" bound {bound:.1f}")
            if len(pu) == 0 and new == 0:
                priced_ok = True
                break
            if len(pu):
                hist, new_hist = [], []
                buf.flush(h)
                iu, ju, xcol = _add_edges(h, C, node_cl, iu, ju, xcol, pu, pw, m, vk_row, nbase,
                                          cut_keys, have)
                priced += len(pu)
                new += len(pu)
        buf.flush(h)
        new_hist.append(new)
        if new == 0:
            break
    root_bound = bound
    if (not lp_only and len(cut_keys) > 0
            and h.getModelStatus() == highspy.HighsModelStatus.kOptimal):
        # the MILP keeps the binding cuts only
        rv = np.asarray(h.getSolution().row_value)[nbase:]
        ru = np.array([k[1] for k in cut_keys])
        slack = np.flatnonzero(ru - rv > 1e-3)
        if len(slack) > 0:
            h.deleteRows(len(slack), (nbase + slack).astype(np.int32))
            drop = set(slack.tolist())
            cut_keys = [k for i, k in enumerate(cut_keys) if i not in drop]
            if rd is not None:
                rd = np.delete(rd, nbase + slack)
    complete = True         # the MILP's edge set holds every edge of a tour cheaper than hint
    nfixed = 0
    if priced_ok and hint_objective is not None and lp_obj is not None:
        # reduced-cost fixing with the duals of the last LP: a tour using edge e (node v) costs
        # >= LB + rc_e; only edges with rc_e <= UB - LB can be in a tour at least as cheap as
        # the incumbent (the hint's own edges and nodes stay free so that it stays feasible)
        gap = float(hint_objective) - lp_obj + 1e-6 * max(1.0, abs(hint_objective))
        npriced = 0
        if sparse:
            pu, pw, prc, _ = _price(C, node_cl, rd, m, n, vk_row, nbase, cut_keys, have, gap,
                                    P.sparse_max_edges)
            complete = len(pu) < P.sparse_max_edges
            npriced = len(pu)
            if len(pu):
                iu, ju, xcol = _add_edges(h, C, node_cl, iu, ju, xcol, pu, pw, m, vk_row, nbase,
                                          cut_keys, have)
        old = len(iu) - npriced
        drop_e = np.array([k for k in np.flatnonzero(cd[xcol[:old]] > gap)
                           if (int(iu[k]), int(ju[k])) not in hint_edges], dtype=np.int64)
        fix = np.array([yoff + v for v in np.flatnonzero(cd[yoff:yoff + n] > gap).tolist()
                        if v not in hint_nodes], dtype=np.int32)
        if len(fix):
            h.changeColsBounds(len(fix), fix, np.zeros(len(fix)), np.zeros(len(fix)))
        if len(drop_e) and not lp_only:
            # the edges go (HiGHS renumbers the remaining columns in order)
            keep = np.ones(h.getNumCol(), dtype=bool)
            keep[xcol[drop_e]] = False
            h.deleteCols(len(drop_e), xcol[drop_e].astype(np.int32))
            newidx = np.cumsum(keep) - 1
            ke = np.ones(len(iu), dtype=bool)
            ke[drop_e] = False
            iu, ju, xcol = iu[ke], ju[ke], newidx[xcol[ke]]
            yoff = int(newidx[yoff])
        nfixed = len(fix) + len(drop_e)
        if verbose:
            print(f"  reduced-cost fixing (gap {gap:.1f}): {npriced} edges priced in, "
                  f"{len(drop_e)} edges removed, {len(fix)} nodes fixed at 0, {len(iu)} edges "
                  f"left, complete={complete}")
    elif sparse:
        complete = False
    ne = len(iu)
    nv = h.getNumCol()
    allv = np.arange(nv, dtype=np.int32)
    if lp_only:
        stats = {"lp_rounds": lp_rounds, "mip_rounds": 0, "cuts": cuts, "edges": ne,
                 "priced": priced, "blossoms": blossoms, "root_fixed": root_fixed,
                 "zero_dropped": zero_dropped,
                 "seconds": time.perf_counter() - t0}
        if last_lp is not None:
            stats["lp_x"], stats["lp_y"] = last_lp    # ((iu, ju, x), y) of the last LP solved
        return None, None, bound, False, stats
    if vk_lazy:
        # the MILP gets every x(v : K) <= y_v row with two or more edges (HiGHS's branch and
        # bound has no separation of them; without them it was slower on 35si175)
        have_vk = {k[0][1:] for k in cut_keys if isinstance(k[0], tuple) and k[0][0] == "vk"}
        have_vk |= vk_base
        buf = _RowBuffer()
        for v, K in _vk_pairs(iu, ju, node_cl):
            if (v, K) not in have_vk:
                _add_vk(buf, problem, v, K, iu, ju, n, yoff, xcol)
        buf.flush(h)
    h.changeColsIntegrality(nv, allv, np.full(nv, highspy.HighsVarType.kInteger))
    hs = None
    if hint_tour is not None and len(hint_tour) == m:
        # the heuristic tour as the MILP incumbent (prunes the branch and bound)
        pos = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(iu, ju))}
        x0 = np.zeros(nv)
        t = [int(v) for v in hint_tour]
        ok = True
        for u, v in zip(t, t[1:] + t[:1]):
            k = pos.get((min(u, v), max(u, v)) if sym else (u, v))
            if k is None:
                ok = False
                break
            x0[xcol[k]] += 1.0
        x0[yoff + np.array(t)] = 1.0
        if ok and x0[xcol].max() <= 1.0:
            hs = highspy.HighsSolution()
            hs.col_value = x0.tolist()
            hs.value_valid = True
    # an improving integer solution with several cycles (the MILP has only some subtour cuts):
    # stop HiGHS there (it would prune with that too-low incumbent), cut it off, solve again
    found = []

    def on_solution(e):
        x = np.asarray(e.data_out.mip_solution)
        if len(x) >= yoff + n and len(_components(iu, ju, x[xcol] > 0.5)) > 1:
            found.append(x.copy())

    def on_interrupt(e):
        e.interrupt(bool(found))      # (the flag persists in HiGHS from one run to the next)

    flow = None
    if P.flow_from_start:
        flow = _add_flow(h, highspy, iu, ju, xcol, yoff, n, m, sym, problem.clusters)
        if hs is not None:
            hs = _flow_solution(hs, hint_tour, flow, m, node_cl)
    h.cbMipImprovingSolution.subscribe(on_solution)
    h.cbMipInterrupt.subscribe(on_interrupt)
    h.setOptionValue("mip_heuristic_effort", P.mip_heuristic_effort if hs is not None else 0.05)
    if hs is not None and not P.mip_submip_heuristics:
        for opt in ("mip_heuristic_run_rins", "mip_heuristic_run_rens",
                    "mip_heuristic_run_root_reduced_cost"):
            h.setOptionValue(opt, False)
    h.setOptionValue("mip_rel_gap", 0.0)      # default 1e-4 would stop short of a proof
    if verbose:
        h.setOptionValue("output_flag", True)
    h.setOptionValue("mip_abs_gap", 1e-9)
    while True:
        left = time_limit - (time.perf_counter() - t0)
        if left <= 0.05:
            break
        h.setOptionValue("time_limit", float(left))   # (per run for a MIP, unlike an LP)
        if hs is not None:
            h.setSolution(hs)
        found.clear()
        h.run()
        st = h.getModelStatus()
        info = h.getInfo()
        rounds += 1
        if (complete and info.mip_dual_bound is not None and np.isfinite(info.mip_dual_bound)):
            # (with a restricted edge set the MILP bound is valid only if reduced-cost fixing
            # kept every edge that can be in a tour at least as cheap as the incumbent)
            bound = float(info.mip_dual_bound) if bound is None else max(bound,
                                                                         float(info.mip_dual_bound))
        if found:
            for x in found:
                _cut_integer_point(h, problem, x, iu, ju, xcol, yoff, node_cl, sym, n, m, inf,
                                   t0 + time_limit)
                cuts += 1
            continue
        if st == highspy.HighsModelStatus.kInfeasible:
            break
        if info.primal_solution_status != 2:       # no feasible integer point
            break
        xs = np.asarray(h.getSolution().col_value)[xcol]
        sel = np.flatnonzero(xs > 0.5)
        # components of the chosen edges
        succ = {}
        adj = {}
        for k in sel:
            a, b = int(iu[k]), int(ju[k])
            succ.setdefault(a, []).append(b)
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
        comps = _components(iu, ju, sel)
        if len(comps) == 1 and st == highspy.HighsModelStatus.kOptimal:
            tour = _walk(comps[0], adj, succ, sym)
            best_tour, best_obj = tour, problem.tour_cost(tour)
            # "optimal" for HiGHS is up to its gap tolerances: proven only if the (rounded) dual
            # bound reaches the tour's cost
            rb = _rounded_bound(problem, bound) if bound is not None else -np.inf
            if rb >= best_obj - 1e-6 * max(1.0, abs(best_obj)):
                bound = best_obj
                proven = True
            else:
                bound = None if bound is None else rb
            break
        if len(comps) == 1:        # time limit inside the MILP with a single-cycle incumbent
            tour = _walk(comps[0], adj, succ, sym)
            best_tour, best_obj = tour, problem.tour_cost(tour)
            break
        for comp in comps:
            _add_cut(h, problem, set(int(node_cl[v]) for v in comp), iu, ju, sym, n, inf, xcol)
            cuts += 1
        if st != highspy.HighsModelStatus.kOptimal:
            break
    stats = {"lp_rounds": lp_rounds, "mip_rounds": rounds, "cuts": cuts, "edges": ne,
             "fixed": nfixed, "root_fixed": root_fixed, "blossoms": blossoms,
             "zero_dropped": zero_dropped,
             "seconds": time.perf_counter() - t0}
    if sparse:
        stats.update(priced=priced, priced_ok=priced_ok, complete=complete,
                     root_bound=root_bound)
    return best_tour, best_obj, bound, proven, stats


def _add_flow(h, highspy, iu, ju, xcol, yoff, n, m, sym, clusters):
    """Single-commodity flow: the nodes of the smallest cluster K0 send (m - 1) y_v, every other
    node v consumes y_v, arc flow <= (m - 1) x. A cycle that misses K0 gets no supply, so every
    integer point is one cycle. Returns (first flow column, {(tail, head): arc index}, K0)."""
    k0 = int(np.argmin([len(c) for c in clusters]))
    tails = np.concatenate([iu, ju]) if sym else iu
    heads = np.concatenate([ju, iu]) if sym else ju
    xc = np.concatenate([xcol, xcol]) if sym else xcol
    na = len(tails)
    first = h.getNumCol()
    big = float(m - 1)
    h.addCols(na, np.zeros(na), np.zeros(na), np.full(na, big), 0, np.zeros(na, dtype=np.int32),
              np.zeros(0, dtype=np.int32), np.zeros(0))
    fc = first + np.arange(na)
    h.changeColsIntegrality(na, fc.astype(np.int32),
                            np.full(na, highspy.HighsVarType.kContinuous))
    # f_a - (m - 1) x_a <= 0
    idx = np.stack([fc, xc], axis=1).ravel().astype(np.int32)
    val = np.tile([1.0, -big], na)
    h.addRows(na, np.full(na, -np.inf), np.zeros(na), 2 * na,
              (2 * np.arange(na)).astype(np.int32), idx, val)
    # out - in - (m - 1) y_v = 0 (v in K0); out - in + y_v = 0 (others)
    in0 = np.zeros(n, dtype=bool)
    in0[clusters[k0]] = True
    rows_i, rows_v, rows_r = [fc, fc, yoff + np.arange(n)], [np.ones(na), -np.ones(na),
                                                             np.where(in0, -big, 1.0)], \
        [tails, heads, np.arange(n)]
    r = np.concatenate(rows_r)
    o = np.argsort(r, kind="stable")
    ci, cv, r = np.concatenate(rows_i)[o], np.concatenate(rows_v)[o], r[o]
    starts = np.searchsorted(r, np.arange(n)).astype(np.int32)
    h.addRows(n, np.zeros(n), np.zeros(n), len(ci), starts, ci.astype(np.int32), cv)
    arc = {(int(a), int(b)): i for i, (a, b) in enumerate(zip(tails, heads))}
    return first, arc, k0


def _flow_solution(hs, tour, flow, m, node_cl):
    """The incumbent with the flow values of its tour (m - 1 units leave its K0 node)."""
    import highspy
    first, arc, k0 = flow
    t = [int(v) for v in tour]
    r = next(i for i, v in enumerate(t) if node_cl[v] == k0)
    t = t[r:] + t[:r]
    col = list(hs.col_value) + [0.0] * len(arc)
    for i in range(m):
        a = arc.get((t[i], t[(i + 1) % m]))
        if a is None:
            return hs
        col[first + a] = float(m - 1 - i)
    out = highspy.HighsSolution()
    out.col_value = col
    out.value_valid = True
    return out


def _components(iu, ju, sel):
    """Connected components (node lists) of the edges iu[sel]-ju[sel]."""
    adj = {}
    for a, b in zip(iu[sel].tolist(), ju[sel].tolist()):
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
    return comps


def _cut_integer_point(h, problem, x, iu, ju, xcol, yoff, node_cl, sym, n, m, inf, deadline):
    """Cut off an integer point with several cycles: the cluster-union cut of every cycle and
    the violated cluster-pair cuts (exact separation on the point)."""
    xs = x[xcol]
    for comp in _components(iu, ju, xs > 0.5):
        _add_cut(h, problem, set(int(node_cl[v]) for v in comp), iu, ju, sym, n, inf, xcol)
    if m >= 3:
        buf = _RowBuffer()
        for S, ka, kb in _pair_cuts(xs, x[yoff:yoff + n], iu, ju, node_cl, problem.clusters, m,
                                    n, sym, deadline):
            _add_pair_cut(buf, problem, S, ka, kb, iu, ju, sym, n, yoff, inf, xcol)
        buf.flush(h)


def _candidate_edges(C, node_cl, clusters, hint_tour, sparse_k, sparse_per_pair):
    """Initial edges of the sparse model (i < j): each node's k cheapest edges to other clusters,
    the per_pair cheapest edges of every cluster pair, and the hint tour's edges."""
    n, k, per_pair = len(C), min(sparse_k, len(C) - 1), sparse_per_pair
    pairs = set()
    D = C + np.where(node_cl[:, None] == node_cl[None, :], np.inf, 0.0)
    nn = np.argpartition(D, k, axis=1)[:, :k]
    for v in range(n):
        for w in nn[v]:
            if np.isfinite(D[v, w]):
                pairs.add((min(v, int(w)), max(v, int(w))))
    m = len(clusters)
    for a in range(m):
        Ka = np.asarray(clusters[a])
        for b in range(a + 1, m):
            Kb = np.asarray(clusters[b])
            sub = C[np.ix_(Ka, Kb)].ravel()
            q = min(per_pair, len(sub))
            for f in np.argpartition(sub, q - 1)[:q]:
                u, w = int(Ka[f // len(Kb)]), int(Kb[f % len(Kb)])
                pairs.add((min(u, w), max(u, w)))
    if hint_tour is not None:
        t = [int(v) for v in hint_tour]
        for a, b in zip(t, t[1:] + t[:1]):
            pairs.add((min(a, b), max(a, b)))
    arr = np.array(sorted(pairs), dtype=np.int64)
    return arr[:, 0], arr[:, 1]


def _price(C, node_cl, row_dual, m, n, vk_row, nbase, cut_keys, have, thresh, cap, block=512):
    """Reduced costs of the absent edges (symmetric model): c_uw - pi_u - pi_w - (duals of the
    x(u : K_w) and x(w : K_u) rows) - (duals of the cut rows whose node set holds u and w).
    Returns (u, w, rc) of the at most ``cap`` cheapest with rc <= thresh, and the sum of the
    negative reduced costs over all absent edges."""
    pi = row_dual[m:m + n]
    Dvk = np.where(vk_row >= 0, row_dual[np.maximum(vk_row, 0)], 0.0)
    mu = row_dual[nbase:]              # the cut rows in the solved LP (the first of cut_keys)
    nz = np.flatnonzero(np.abs(mu) > 1e-12)
    A = (np.array([cut_keys[i][2] for i in nz], dtype=float) if len(nz)
         else np.zeros((0, n)))
    w = mu[nz]
    Us, Ws, Rs = [], [], []
    negsum = 0.0
    for r0 in range(0, n, block):
        r1 = min(n, r0 + block)
        rc = C[r0:r1] - pi[r0:r1, None] - pi[None, :]
        rc -= Dvk[r0:r1][:, node_cl]
        rc -= Dvk[:, node_cl[r0:r1]].T
        if len(w):
            rc -= (A[:, r0:r1].T * w) @ A
        bad = have[r0:r1].copy()
        bad |= np.arange(n)[None, :] <= np.arange(r0, r1)[:, None]
        rc[bad] = np.inf
        negsum += float(np.minimum(rc, 0.0).sum())
        uu, ww = np.nonzero(rc <= thresh)
        Us.append(uu + r0)
        Ws.append(ww)
        Rs.append(rc[uu, ww])
    U, W, R = np.concatenate(Us), np.concatenate(Ws), np.concatenate(Rs)
    if len(U) > cap:
        o = np.argpartition(R, cap - 1)[:cap]
        U, W, R = U[o], W[o], R[o]
    return U, W, R, negsum


def _add_edges(h, C, node_cl, iu, ju, xcol, U, W, m, vk_row, nbase, cut_keys, have):
    """Append edges (U[i] < W[i]) as LP columns with their coefficients in the degree, x(v : K)
    and current cut rows. Returns the extended (iu, ju, xcol)."""
    k = len(U)
    n = len(C)
    first = h.getNumCol()
    masks = (np.array([ck[2] for ck in cut_keys], dtype=bool) if cut_keys
             else np.zeros((0, n), dtype=bool))
    rows_e, cols_e = [m + U, m + W], [np.arange(k), np.arange(k)]
    for a, b in ((U, W), (W, U)):
        r = vk_row[a, node_cl[b]]
        ok = np.flatnonzero(r >= 0)
        rows_e.append(r[ok])
        cols_e.append(ok)
    if len(masks):
        ci, ei = np.nonzero(masks[:, U] & masks[:, W])
        rows_e.append(nbase + ci)
        cols_e.append(ei)
    rows_a, cols_a = np.concatenate(rows_e), np.concatenate(cols_e)
    o = np.lexsort((rows_a, cols_a))
    rows_a, cols_a = rows_a[o], cols_a[o]
    starts = np.searchsorted(cols_a, np.arange(k)).astype(np.int32)
    h.addCols(k, C[U, W].astype(float), np.zeros(k), np.ones(k), len(rows_a), starts,
              rows_a.astype(np.int32), np.ones(len(rows_a)))
    have[U, W] = True
    have[W, U] = True
    return (np.concatenate([iu, U]), np.concatenate([ju, W]),
            np.concatenate([xcol, first + np.arange(k)]))


def _root_fixing(h, iu, ju, xcol, yoff, cd, n, gap, hint_edges, hint_nodes, yfixed,
                 min_drop):
    """Reduced-cost fixing in the root loop (dense model): with the duals of an optimal LP of
    value LB, a tour using edge e (node v) costs >= LB + rc_e; only tours at most as costly as the
    hint (UB) matter, so nodes with rc_v > UB - LB are fixed at 0 and edges with rc_e > UB - LB
    or an end fixed at 0 are deleted (when at least min_drop go; the hint's edges and nodes stay,
    so the LP keeps the hint and its value stays <= UB: min(UB, later LP values) is a valid bound
    and the MILP on the rest proves optimality). Returns the updated (iu, ju, xcol, yoff, cd),
    the kept-edge mask over the old edges and the number of newly fixed nodes."""
    newfix = np.array([v for v in np.flatnonzero((cd[yoff:yoff + n] > gap) & ~yfixed).tolist()
                       if v not in hint_nodes], dtype=np.int64)
    if len(newfix):
        yfixed[newfix] = True
        fc = (yoff + newfix).astype(np.int32)
        h.changeColsBounds(len(fc), fc, np.zeros(len(fc)), np.zeros(len(fc)))
    bad = (cd[xcol] > gap) | yfixed[iu] | yfixed[ju]
    drop = np.array([k for k in np.flatnonzero(bad)
                     if (int(iu[k]), int(ju[k])) not in hint_edges], dtype=np.int64)
    keep_e = np.ones(len(iu), dtype=bool)
    if len(drop) < min_drop:
        return iu, ju, xcol, yoff, cd, keep_e, len(newfix)
    keep = np.ones(h.getNumCol(), dtype=bool)
    keep[xcol[drop]] = False
    h.deleteCols(len(drop), xcol[drop].astype(np.int32))    # (HiGHS renumbers in order)
    newidx = np.cumsum(keep) - 1
    keep_e[drop] = False
    return (iu[keep_e], ju[keep_e], newidx[xcol[keep_e]], int(newidx[yoff]), cd[keep], keep_e,
            len(newfix))


def _rounded_bound(problem, bound):
    """With integral costs every tour cost is an integer: round the bound up (1e-6 tolerance)."""
    off = problem.cost[~np.eye(problem.num_nodes, dtype=bool)]
    if np.all(off == np.round(off)):
        return float(np.ceil(bound - 1e-6))
    return bound


class _RowBuffer:
    """Collects rows and adds them in one addRows call (HiGHS addRow one by one is slow)."""

    def __init__(self):
        self.lo, self.up, self.starts, self.idx, self.val = [], [], [], [], []
        self.nnz = 0

    def addRow(self, lo, up, nnz, idx, val):
        self.lo.append(lo)
        self.up.append(up)
        self.starts.append(self.nnz)
        self.idx.append(np.asarray(idx, dtype=np.int32))
        self.val.append(np.asarray(val, dtype=float))
        self.nnz += int(nnz)

    def addRows(self, lo, up, starts, idx, val):
        """Several rows in CSR form (starts relative to idx)."""
        self.lo.extend(np.asarray(lo, dtype=float).tolist())
        self.up.extend(np.asarray(up, dtype=float).tolist())
        self.starts.extend((self.nnz + np.asarray(starts, dtype=np.int64)).tolist())
        self.idx.append(np.asarray(idx, dtype=np.int32))
        self.val.append(np.asarray(val, dtype=float))
        self.nnz += len(idx)

    def flush(self, h):
        if self.lo:
            h.addRows(len(self.lo), np.array(self.lo, dtype=float), np.array(self.up, dtype=float),
                      self.nnz, np.array(self.starts, dtype=np.int32),
                      np.concatenate(self.idx).astype(np.int32), np.concatenate(self.val))
        self.__init__()


def _add_cut(h, problem, ks, iu, ju, sym, n, inf, xcol):
    """Cluster-union subtour cut for W = union of the clusters ks: x(delta(W)) >= 2 (symmetric) or
    x(out(W)) >= 1, added in the sparse equivalent form x(E(T)) <= |clusters in T| - 1 with T the
    smaller of W and its complement (equal by the degree equations and one node per cluster)."""
    m = problem.num_clusters
    ks = set(int(k) for k in ks)
    sizes = sum(len(problem.clusters[k]) for k in ks)
    if sizes > n - sizes:
        ks = set(range(m)) - ks
    W = np.zeros(n, dtype=bool)
    for k in ks:
        W[problem.clusters[k]] = True
    inside = xcol[np.flatnonzero(W[iu] & W[ju])]
    h.addRow(-inf, float(len(ks) - 1), len(inside), inside.astype(np.int32),
             np.ones(len(inside)))
    return float(len(ks) - 1), W


def _add_pair_cuts(buf, problem, keys, iu, ju, n, yoff, xcol):
    """The rows of _add_pair_cut for many (S, K_a, K_b) at once (compiled). Returns the node
    mask T of each."""
    if not keys:
        return []
    node_cl = problem.node_cluster().astype(np.int64)
    k = len(keys)
    inS = np.zeros((k, n), dtype=bool)
    for i, (S, _, _) in enumerate(keys):
        inS[i, list(S)] = True
    flip = inS.sum(axis=1) > n // 2
    T = inS ^ flip[:, None]
    ka = np.array([c[1] for c in keys], dtype=np.int64)
    kb = np.array([c[2] for c in keys], dtype=np.int64)
    starts, idx, val = _pair_rows(inS, T, ka, kb, node_cl, iu.astype(np.int64),
                                  ju.astype(np.int64), xcol.astype(np.int64), int(yoff))
    buf.addRows(np.full(k, -np.inf), np.ones(k), starts, idx, val)
    return list(T)


@njit(cache=True)
def _pair_rows(inS, T, ka, kb, node_cl, iu, ju, xcol, yoff):
    """CSR rows x(E(T)) - y(T) + y(S & K_a) + y(K_b - S) (see _add_pair_cut)."""
    k, n = inS.shape
    ne = iu.shape[0]
    cnt = np.zeros(k + 1, dtype=np.int64)
    for r in range(k):
        c = 0
        for e in range(ne):
            if T[r, iu[e]] and T[r, ju[e]]:
                c += 1
        for v in range(n):
            cf = (-1 if T[r, v] else 0) + (1 if inS[r, v] and node_cl[v] == ka[r] else 0) \
                + (1 if (not inS[r, v]) and node_cl[v] == kb[r] else 0)
            if cf != 0:
                c += 1
        cnt[r + 1] = cnt[r] + c
    idx = np.empty(cnt[k], dtype=np.int32)
    val = np.empty(cnt[k])
    for r in range(k):
        q = cnt[r]
        for e in range(ne):
            if T[r, iu[e]] and T[r, ju[e]]:
                idx[q] = xcol[e]
                val[q] = 1.0
                q += 1
        for v in range(n):
            cf = (-1 if T[r, v] else 0) + (1 if inS[r, v] and node_cl[v] == ka[r] else 0) \
                + (1 if (not inS[r, v]) and node_cl[v] == kb[r] else 0)
            if cf != 0:
                idx[q] = yoff + v
                val[q] = float(cf)
                q += 1
    return cnt[:k], idx, val


def _add_pair_cut(h, problem, S, ka, kb, iu, ju, sym, n, yoff, inf, xcol):
    """x(delta(S)) >= 2 (y(S & K_a) + y(K_b - S) - 1) (sym; x(out(S)) >= y(S & K_a) + y(K_b - S)
    - 1 asym), in the sparse equivalent form (degree equations) for T = the smaller of S and its
    complement:  x(E(T)) - y(T) + y(S & K_a) + y(K_b - S) <= 1."""
    inS = np.zeros(n, dtype=bool)
    inS[list(S)] = True
    T = inS if inS.sum() <= n // 2 else ~inS
    inside = xcol[np.flatnonzero(T[iu] & T[ju])]
    coef = {}
    for v in np.flatnonzero(T):
        coef[int(v)] = -1.0
    for v in problem.clusters[ka]:
        if inS[v]:
            coef[v] = coef.get(v, 0.0) + 1.0
    for v in problem.clusters[kb]:
        if not inS[v]:
            coef[v] = coef.get(v, 0.0) + 1.0
    yv = [v for v, c in coef.items() if c != 0.0]
    idx = np.concatenate([inside, yoff + np.array(yv, dtype=np.int64)]).astype(np.int32)
    val = np.concatenate([np.ones(len(inside)), np.array([coef[v] for v in yv], dtype=float)])
    h.addRow(-inf, 1.0, len(idx), idx, val)
    return 1.0, T


def _vk_cuts(iu, ju, xs, ys, node_cl, n, m, eps=1e-6):
    """Violated x(v : K) <= y_v (v not in cluster K): [(v, K)]."""
    A = np.zeros((n, m))
    np.add.at(A, (iu, node_cl[ju]), xs)
    np.add.at(A, (ju, node_cl[iu]), xs)
    vv, kk = np.nonzero(A > ys[:, None] + eps)
    return list(zip(vv.tolist(), kk.tolist()))


def _vk_pairs(iu, ju, node_cl):
    """The (v, K) with at least two edges between node v and cluster K."""
    m1 = int(node_cl.max()) + 1
    vs = np.concatenate([iu, ju])
    ks = np.concatenate([node_cl[ju], node_cl[iu]])
    pk, cnt = np.unique(vs * m1 + ks, return_counts=True)
    pk = pk[cnt >= 2]
    return list(zip((pk // m1).tolist(), (pk % m1).tolist()))


def _add_vk(h, problem, v, K, iu, ju, n, yoff, xcol):
    """x(v : K) - y_v <= 0 as a row (mask: no node set; dense mode only)."""
    inK = np.zeros(n, dtype=bool)
    inK[problem.clusters[K]] = True
    ks = np.flatnonzero(((iu == v) & inK[ju]) | ((ju == v) & inK[iu]))
    idx = np.concatenate([xcol[ks], [yoff + v]]).astype(np.int32)
    val = np.concatenate([np.ones(len(ks)), [-1.0]])
    h.addRow(-np.inf, 0.0, len(idx), idx, val)
    return 0.0, None


def _blossom_cuts(iu, ju, xs, n, eps=1e-6):
    """Violated 2-matching (blossom) inequalities by the odd-component heuristic (Padberg-Hong):
    handle H = a connected component of the fractional edges, teeth T = the edges of delta(H) at
    1, |T| odd >= 3, pairwise node-disjoint. Valid for the GTSP since a set of cycles crosses
    every cut an even number of times: x(T) - x(delta(H) - T) <= |T| - 1 (each x <= 1).
    Returns [(H as a frozenset of nodes, teeth as a frozenset of edge indices)]."""
    frac = np.flatnonzero((xs > eps) & (xs < 1.0 - eps))
    if len(frac) == 0:
        return []
    parent = np.arange(n)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for k in frac:
        ra, rb = find(int(iu[k])), find(int(ju[k]))
        if ra != rb:
            parent[ra] = rb
    comp = {}
    for k in frac:
        for v in (int(iu[k]), int(ju[k])):
            comp.setdefault(find(v), set()).add(v)
    out = []
    sup = np.flatnonzero(xs > eps)
    for H in comp.values():
        if len(H) < 3:
            continue
        inH = np.zeros(n, dtype=bool)
        inH[list(H)] = True
        cross = sup[inH[iu[sup]] != inH[ju[sup]]]
        teeth = cross[xs[cross] >= 1.0 - eps]
        if len(teeth) < 3 or len(teeth) % 2 == 0:
            continue
        ends = np.concatenate([iu[teeth], ju[teeth]])
        if len(np.unique(ends)) < 2 * len(teeth):
            continue
        lhs = xs[teeth].sum() - (xs[cross].sum() - xs[teeth].sum())
        if lhs > len(teeth) - 1 + 1e-6:
            out.append((frozenset(H), frozenset(int(t) for t in teeth)))
    return out


def _add_blossom(h, H, teeth, iu, ju, n, yoff, xcol):
    """Blossom x(T) - x(delta(H) - T) <= |T| - 1 in the sparse equivalent form (degree
    equations) x(E(H)) + x(T) - y(H) <= (|T| - 1) / 2."""
    inH = np.zeros(n, dtype=bool)
    inH[list(H)] = True
    inside = np.flatnonzero(inH[iu] & inH[ju])
    tk = np.array(sorted(teeth), dtype=np.int64)
    hv = np.array(sorted(H), dtype=np.int64)
    idx = np.concatenate([xcol[inside], xcol[tk], yoff + hv]).astype(np.int32)
    val = np.concatenate([np.ones(len(inside) + len(tk)), -np.ones(len(hv))])
    rhs = (len(tk) - 1) / 2.0
    h.addRow(-np.inf, rhs, len(idx), idx, val)
    return rhs, inH


def _pair_cuts(xs, ys, iu, ju, node_cl, clusters, m, n, sym, deadline, max_cuts=None):
    """Violated generalized subtour cuts for a pair of clusters (K_a, K_b), S a node set:

        x(delta(S)) >= 2 (y(S & K_a) + y(K_b - S) - 1)     (symmetric; x(out(S)) >= ... asym)

    valid because a tour visiting a node of K_a inside S and a node of K_b outside S crosses
    delta(S) twice (leaves S once). With y(K_a) = 1 the right side is 2 (1 - y(K_a - S) +
    y(K_b - S) - 1), so the cut is violated iff the min s-t cut of the support graph with arcs
    s -> v (v in K_a, capacity 2 y_v) and v -> t (v in K_b, capacity 2 y_v) is below 2: exact
    separation by one max-flow per (ordered, asym; unordered, sym) pair (compiled Edmonds-Karp,
    stopped as soon as the flow reaches 2). Dominates the node GSEC x(delta(S)) >= 2 y_i (S
    disjoint from a cluster) and, for S a union of clusters, the cluster-union cut."""
    sup = xs > 1e-9
    a, b, w = iu[sup], ju[sup], xs[sup]
    if sym:
        a, b, w = np.concatenate([a, b]), np.concatenate([b, a]), np.concatenate([w, w])
    f = 2.0 if sym else 1.0
    yw = f * np.maximum(ys, 0.0)
    cptr = np.zeros(m + 1, dtype=np.int64)
    cptr[1:] = np.cumsum([len(c) for c in clusters])
    cnodes = np.concatenate([np.asarray(c, dtype=np.int64) for c in clusters])
    pairs = [(ka, kb) for ka in range(m) for kb in range(ka + 1 if sym else 0, m) if ka != kb]
    found, seen, viol = [], set(), []
    chunk = max(1, len(pairs) // 8)
    for c0 in range(0, len(pairs), chunk):
        if time.perf_counter() > deadline:
            break
        pa = np.array([p[0] for p in pairs[c0:c0 + chunk]], dtype=np.int64)
        pb = np.array([p[1] for p in pairs[c0:c0 + chunk]], dtype=np.int64)
        flows, masks = _sep_pairs(n, a.astype(np.int64), b.astype(np.int64),
                                  w.astype(float), cptr, cnodes, yw, pa, pb, f * (1.0 - 1e-6))
        for i in np.flatnonzero(flows < f * (1.0 - 1e-6)):
            S = frozenset(np.flatnonzero(masks[i]).tolist())
            key = (S, int(pa[i]), int(pb[i]))
            if not S or key in seen:
                continue
            seen.add(key)
            found.append(key)
            viol.append(float(flows[i]))
    if max_cuts is not None and len(found) > max_cuts:
        o = np.argsort(viol, kind="stable")[:max_cuts]     # the most violated (smallest flow)
        found = [found[i] for i in sorted(o)]
    return found


@njit(cache=True)
def _sep_pairs(n, ea, eb, ew, cptr, cnodes, yw, pa, pb, thresh):
    """Max-flow (Edmonds-Karp, float capacities) from a source joined to the nodes of cluster
    pa[p] (capacity yw) to a sink joined from the nodes of pb[p], for every pair p; stops once the
    flow reaches ``thresh``. Returns the flows and, where below thresh, the source side (min cut)."""
    npairs = pa.shape[0]
    src, snk, N = n, n + 1, n + 2
    maxc = 0
    for c in range(cptr.shape[0] - 1):
        maxc = max(maxc, cptr[c + 1] - cptr[c])
    M = ea.shape[0] + 2 * maxc
    flows = np.zeros(npairs)
    masks = np.zeros((npairs, n), dtype=np.bool_)
    tail = np.empty(2 * M, dtype=np.int64)
    head = np.empty(2 * M, dtype=np.int64)
    res = np.empty(2 * M)
    ptr = np.empty(N + 1, dtype=np.int64)
    adj = np.empty(2 * M, dtype=np.int64)
    fill = np.empty(N, dtype=np.int64)
    par = np.empty(N, dtype=np.int64)
    queue = np.empty(N, dtype=np.int64)
    vis = np.zeros(N, dtype=np.bool_)
    for p in range(npairs):
        k = 0
        for e in range(ea.shape[0]):
            tail[2 * k], head[2 * k], res[2 * k] = ea[e], eb[e], ew[e]
            tail[2 * k + 1], head[2 * k + 1], res[2 * k + 1] = eb[e], ea[e], 0.0
            k += 1
        ka, kb = pa[p], pb[p]
        for j in range(cptr[ka], cptr[ka + 1]):
            v = cnodes[j]
            if yw[v] > 1e-12:
                tail[2 * k], head[2 * k], res[2 * k] = src, v, yw[v]
                tail[2 * k + 1], head[2 * k + 1], res[2 * k + 1] = v, src, 0.0
                k += 1
        for j in range(cptr[kb], cptr[kb + 1]):
            v = cnodes[j]
            if yw[v] > 1e-12:
                tail[2 * k], head[2 * k], res[2 * k] = v, snk, yw[v]
                tail[2 * k + 1], head[2 * k + 1], res[2 * k + 1] = snk, v, 0.0
                k += 1
        na = 2 * k
        ptr[:] = 0
        for i in range(na):
            ptr[tail[i] + 1] += 1
        for u in range(N):
            ptr[u + 1] += ptr[u]
        for u in range(N):
            fill[u] = ptr[u]
        for i in range(na):
            adj[fill[tail[i]]] = i
            fill[tail[i]] += 1
        total = 0.0
        while True:
            vis[:] = False
            vis[src] = True
            qh, qt = 0, 1
            queue[0] = src
            while qh < qt and not vis[snk]:
                u = queue[qh]
                qh += 1
                for q in range(ptr[u], ptr[u + 1]):
                    arc = adj[q]
                    v = head[arc]
                    if not vis[v] and res[arc] > 1e-9:
                        vis[v] = True
                        par[v] = arc
                        queue[qt] = v
                        qt += 1
            if not vis[snk]:
                break
            bott = np.inf
            v = snk
            while v != src:
                arc = par[v]
                bott = min(bott, res[arc])
                v = tail[arc]
            v = snk
            while v != src:
                arc = par[v]
                res[arc] -= bott
                res[arc ^ 1] += bott
                v = tail[arc]
            total += bott
            if total >= thresh:
                break
        flows[p] = total
        if total < thresh:
            for v in range(n):
                masks[p, v] = vis[v]
    return flows, masks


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
