"""R||Cmax at a fixed makespan C by branch and price on (task, robot) pairs.

Feasibility of makespan <= C as a set-covering LP over robot task sets ("columns", load <= C):

    min sum_j a_j   s.t.  sum_{S ∋ j} x_S + a_j >= 1  (task j),  sum_{S of r} x_S <= 1  (robot r)

with artificial a_j >= 0. Columns are priced by one 0-1 knapsack per robot (capacity C, profits the
task duals pi). Any pi >= 0 with sum(pi) > sum_r KP_r(pi) proves that no schedule of makespan <= C
exists (the knapsack Lagrangian certificate, see rcmax_cover); the test is made exactly, with the
duals scaled to integers. A node whose LP value is 0 branches on the pair (task j, robot r) whose
x_jr = sum of r's columns holding j is closest to 1/2: j on r (r's knapsack holds j, no other
robot's does) or not (r's knapsack does not hold j), the branching of Ryan & Foster. A node where
every pair is integral holds a schedule.

Unlike rcmax_cover, nothing is enumerated: the columns come from pricing, so this scales to
instances whose near-optimal column pools are too large to enumerate (n = 200).
Integer data only; no conflicts.
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from robocell.balancing._rcmax_fast import knapsack_buffers, knapsack_dp
from robocell.balancing.params import BranchPriceParams
from robocell.balancing.rcmax_cover import CoverResult

SCALE = 1 << 30     # duals scaled to integers for the exact certificate


@njit(cache=True, inline="always")
def _robot_at_node(T, C, assigned, p, r):
    """(capacity left on robot r by the tasks the node assigns to it, their value under p)."""
    base = 0
    bval = p[0] * 0
    for j in range(T.shape[0]):
        if assigned[j] == r:
            base += T[j, r]
            bval += p[j]
    return C - base, bval


@njit(cache=True, inline="always")
def _free_item(T, assigned, allowed, p, j, r, cap):
    """Task j can enter robot r's knapsack at the node (free, allowed, fits, positive profit)."""
    w = T[j, r]
    return assigned[j] == -1 and allowed[j, r] and 0 <= w <= cap and p[j] > 0


@njit(cache=True)
def _node_knapsack(T, assigned, allowed, p, r, cap, V, keep, ws, ps, js, iv, take, neg):
    """Robot r's knapsack over the tasks free at the node (knapsack_dp); returns its value
    (take[q] marks the chosen tasks js[q]) and the number of free tasks."""
    cnt = 0
    for j in range(T.shape[0]):
        if _free_item(T, assigned, allowed, p, j, r, cap):
            ws[cnt] = T[j, r]
            ps[cnt] = p[j]
            js[cnt] = j
            cnt += 1
    best, _ = knapsack_dp(ws, ps, cnt, cap, V, keep, iv, take, neg)
    return best, cnt


@njit(cache=True)
def _price(T, C, assigned, allowed, pi, cols, vals, V, keep):
    """Knapsack per robot r at the node: tasks assigned to r are in, tasks assigned elsewhere
    or not allowed are out. Fills cols[r] (the best column) and vals[r] (its value pi(S));
    vals[r] = -1 when the assigned tasks alone exceed C."""
    n, m = T.shape
    ws, ps, js, iv, take = knapsack_buffers(pi)
    for r in range(m):
        cap, bval = _robot_at_node(T, C, assigned, pi, r)
        for j in range(n):
            cols[r, j] = assigned[j] == r
        if cap < 0:
            vals[r] = -1.0
            continue
        best, cnt = _node_knapsack(T, assigned, allowed, pi, r, cap, V, keep, ws, ps, js, iv,
                                   take, -np.inf)
        vals[r] = bval + best
        for q in range(cnt):
            if take[q]:
                cols[r, js[q]] = True


@njit(cache=True)
def _certificate(T, C, assigned, allowed, pii):
    """Exact test of the Lagrangian certificate at the node with integer profits pii >= 0:
    True when sum(pii) > sum_r KP_r(pii) (no schedule satisfies the node's branching)."""
    n, m = T.shape
    total = 0
    for j in range(n):
        total += pii[j]
    V = np.zeros(C + 1, dtype=np.int64)
    keep = np.empty((n, C + 1), dtype=np.bool_)    # (written before it is read)
    ws, ps, js, iv, take = knapsack_buffers(pii)
    neg = -(1 << 62)
    kp = 0
    for r in range(m):
        cap, bval = _robot_at_node(T, C, assigned, pii, r)
        if cap < 0:
            return True
        best, _ = _node_knapsack(T, assigned, allowed, pii, r, cap, V, keep, ws, ps, js, iv,
                                 take, neg)
        kp += bval + best
        if kp >= total:
            return False
    return total > kp


def bp_search(T: np.ndarray, C: int, time_limit: float, columns=None,
              dive_share: float = 0.3,
              params: BranchPriceParams = BranchPriceParams()) -> CoverResult:
    """Branch and price at makespan C (integer times T, tasks x robots, -1 = not allowed).
    columns: optional initial columns (ncol, out_jobs, starts, robot) as rcmax_cover enumerates
    them (column c: tasks out_jobs[starts[c]:starts[c + 1]] on robot[c], load <= C).
    dive_share: share of the time for the price-and-dive heuristic before the exhaustive search.
    params: BranchPriceParams. Returns a CoverResult (rcmax_cover's result type)."""
    import highspy
    if not isinstance(params, BranchPriceParams):
        raise TypeError("params must be a BranchPriceParams")
    P = params
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    T = np.ascontiguousarray(T, dtype=np.int64)
    n, m = T.shape
    C = int(C)
    stats = {"bp_nodes": 0, "bp_columns": 0, "bp_lps": 0}
    ok = (T >= 0) & (T <= C)
    if not ok.any(axis=1).all():
        return CoverResult(None, True, stats)
    allowed = ok.copy()
    assigned = np.full(n, -1, dtype=np.int64)

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("presolve", "off")
    inf = highspy.kHighsInf
    h.addRows(n, np.ones(n), np.full(n, inf), 0, np.zeros(n, np.int32), np.zeros(0, np.int32), np.zeros(0))
    h.addRows(m, np.full(m, -inf), np.ones(m), 0, np.zeros(m, np.int32), np.zeros(0, np.int32), np.zeros(0))
    # artificials: column j covers task j at cost 1
    h.addCols(n, np.ones(n), np.zeros(n), np.full(n, inf), n, np.arange(n, dtype=np.int32),
              np.arange(n, dtype=np.int32), np.ones(n))
    cap_cols = 1024
    masks = np.zeros((cap_cols, n), dtype=np.bool_)
    robs = np.zeros(cap_cols, dtype=np.int64)
    fixed = np.zeros(cap_cols, dtype=np.int64)     # branches on the stack excluding the column
    ncol = 0
    added_cols = [False]
    last = [None, None]     # the last LP's duals (task, robot)
    last_centre = [None]    # the last node's best dual (stability centre)

    def add_columns(new):
        nonlocal masks, robs, fixed, ncol, cap_cols
        if not new:
            return
        while ncol + len(new) > cap_cols:
            cap_cols *= 2
            masks = np.resize(masks, (cap_cols, n))
            robs = np.resize(robs, cap_cols)
            fixed = np.resize(fixed, cap_cols)
        starts, idx = [0], []
        for r, mask in new:
            masks[ncol] = mask
            robs[ncol] = r
            fixed[ncol] = 0
            ncol += 1
            idx.extend(np.flatnonzero(mask).tolist())
            idx.append(n + r)
            starts.append(len(idx))
        k = len(new)
        added_cols[0] = True
        h.addCols(k, np.zeros(k), np.zeros(k), np.ones(k), len(idx),
                  np.asarray(starts[:-1], dtype=np.int32), np.asarray(idx, dtype=np.int32),
                  np.ones(len(idx)))
        stats["bp_columns"] = ncol

    def purge():
        """Delete the nonbasic columns of worst reduced cost (at the last LP's duals) once the
        LP holds more than purge_at; pricing brings back any that is needed."""
        nonlocal ncol
        if ncol <= P.purge_at or last[0] is None:
            return
        pi, nu = last
        basis = h.getBasis()
        status = np.asarray([int(b) for b in basis.col_status[n:n + ncol]]) if basis.valid else None
        basic = status == int(highspy.HighsBasisStatus.kBasic) if status is not None else np.zeros(ncol, bool)
        score = masks[:ncol] @ pi - nu[robs[:ncol]]          # minus the reduced cost
        score[basic] = np.inf
        keep = np.zeros(ncol, dtype=bool)
        keep[np.argsort(-score, kind="stable")[:P.purge_keep]] = True
        keep |= basic
        gone = np.flatnonzero(~keep)
        if not len(gone):
            return
        h.deleteCols(len(gone), (gone + n).astype(np.int32))
        newidx = np.full(ncol, -1, dtype=np.int64)
        newidx[keep] = np.arange(int(keep.sum()))
        k = int(keep.sum())
        masks[:k] = masks[:ncol][keep]
        robs[:k] = robs[:ncol][keep]
        fixed[:k] = fixed[:ncol][keep]
        ncol = k
        for entry in stack:
            ex = newidx[entry[3]]
            entry[3] = ex[ex >= 0]
        stats["bp_purged"] = stats.get("bp_purged", 0) + len(gone)

    def violators(j, r, on):
        cols = np.arange(ncol)
        has = masks[:ncol, j]
        on_r = robs[:ncol] == r
        bad = (has != on_r) if on else (has & on_r)
        return cols[bad]

    def exclude(cols, d):
        was = fixed[cols] > 0
        fixed[cols] += d
        changed = cols[was != (fixed[cols] > 0)]
        if len(changed):
            h.changeColsBounds(len(changed), (changed + n).astype(np.int32), np.zeros(len(changed)),
                               np.where(fixed[changed] > 0, 0.0, 1.0))

    def fix(j, r, on):
        """Branching decision: task j on robot r (on) or not; returns the columns it excludes."""
        ex = violators(j, r, on)
        exclude(ex, 1)
        if on:
            assigned[j] = r
        else:
            allowed[j, r] = False
        return ex

    def unfix(j, r, on, ex):
        exclude(ex, -1)
        if on:
            assigned[j] = -1
        else:
            allowed[j, r] = True

    def certified(q):
        """Price at duals q (fills pcols, vals); True when q proves the node infeasible (exact
        integer test). Returns (proven, Lagrangian value)."""
        _price(T, C, assigned, allowed, q, pcols, vals, V, keep)
        if np.any(vals < 0):
            return True, np.inf
        lagr = q.sum() - vals.sum()
        return lagr > 1e-9 and _certificate(T, C, assigned, allowed, np.floor(q * SCALE).astype(np.int64)), lagr

    def result(assignment, infeasible):
        stats["bp_seconds"] = round(time.perf_counter() - t0, 3)
        return CoverResult(assignment, infeasible, stats)

    if columns is not None:
        # (ncol, out_jobs, starts, robot) as rcmax_cover enumerates them
        k, out_jobs, starts, robot = columns
        seeds = []
        for c in range(k):
            mask = np.zeros(n, dtype=bool)
            mask[out_jobs[starts[c]:starts[c + 1]]] = True
            if mask.any():
                seeds.append((int(robot[c]), mask))
        add_columns(seeds)

    pcols = np.zeros((m, n), dtype=np.bool_)
    vals = np.zeros(m)
    V = np.zeros(C + 1)
    keep = np.zeros((n, C + 1), dtype=np.bool_)
    stack = []   # the branchings of the current node: [j, r, on, excluded columns, tried both]

    def node():
        """Column generation at the node: 'infeasible', 'cover' (assignment) or ('branch', j, r, x)."""
        centre = [None, -np.inf]
        if last_centre[0] is not None:
            # the parent's best dual may already prove the child infeasible (no LP needed)
            q = last_centre[0]
            proven, lagr = certified(q)
            if proven:
                stats["bp_pruned_early"] = stats.get("bp_pruned_early", 0) + 1
                return "infeasible", None
            centre[0], centre[1] = q.copy(), lagr
        while True:
            if time.perf_counter() >= deadline:
                return "time", None
            # primal simplex after new columns (the basis stays primal feasible), dual simplex
            # after a branching (bounds changed: it stays dual feasible)
            h.setOptionValue("simplex_strategy", 4 if added_cols[0] else 1)
            added_cols[0] = False
            h.setOptionValue("time_limit", h.getRunTime() + max(0.01, deadline - time.perf_counter()))
            h.run()
            stats["bp_lps"] += 1
            stats["bp_iters"] = stats.get("bp_iters", 0) + h.getInfo().simplex_iteration_count
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                return "time", None
            z = h.getInfo().objective_function_value
            y = np.asarray(h.getSolution().row_dual)
            pi = np.clip(y[:n], 0.0, 1.0)
            nu = -np.minimum(y[n:], 0.0)
            last[0], last[1] = pi, nu
            if z < 1e-9:
                break                     # LP value 0: optimal (no column can lower it)
            added = False
            # Wentges smoothing: price at a point between the best dual (stability centre) and
            # the LP's; columns that price out for the LP duals are added, else (mispricing) the
            # LP duals are priced themselves
            for point in (("smooth", "lp") if centre[0] is not None and P.alpha > 0 else ("lp",)):
                q = pi if point == "lp" else P.alpha * centre[0] + (1 - P.alpha) * pi
                proven, lagr = certified(q)
                if np.isfinite(lagr) and (centre[0] is None or lagr > centre[1]):
                    centre[0], centre[1] = q.copy(), lagr    # (a certificate's dual too: it
                    last_centre[0] = centre[0]               # is tried first at the next node)
                if proven:
                    return "infeasible", None
                new = [(r, pcols[r].copy()) for r in range(m)
                       if pcols[r] @ pi - nu[r] > 1e-9]
                if new:
                    add_columns(new)
                    added = True
                    break
                stats["bp_misprice"] = stats.get("bp_misprice", 0) + (point == "smooth")
            if not added:
                break
        if z > 1e-9:
            # LP optimum > 0 but the scaled certificate failed (rounding): branch anyway (safe)
            stats["bp_rounding"] = stats.get("bp_rounding", 0) + 1
        x = np.asarray(h.getSolution().col_value)[n:n + ncol]
        pos = np.flatnonzero(x > 1e-9)
        X = np.zeros((n, m))
        for c in pos:
            X[masks[c], robs[c]] += x[c]
        frac = np.abs(X - 0.5)
        frac[assigned >= 0, :] = 1.0
        j, r = np.unravel_index(int(np.argmin(frac)), frac.shape)
        if frac[j, r] > 0.5 - 1e-6 and z < 1e-9:
            a = np.full(n, -1, dtype=np.int64)
            for c in pos:
                if x[c] > 0.5:
                    a[masks[c] & (a < 0)] = robs[c]
            a[assigned >= 0] = assigned[assigned >= 0]
            if (a >= 0).all():
                return "cover", a
        return "branch", (j, r, X[j, r] >= 0.5, X)

    def dive_picks(info):
        """Branchings of the dive: every free task whose best pair value is >= dive_fix on its
        robot, or else the largest fractional pair; each (task, robot, on)."""
        X = info[3].copy()
        X[assigned >= 0, :] = -1.0
        best_r = X.argmax(axis=1)
        best_x = X[np.arange(n), best_r]
        picks = np.flatnonzero(best_x >= P.dive_fix)
        if not len(picks):
            picks = [int(np.argmax(np.where(best_x < 1 - 1e-6, best_x, -1.0)))]
        return [(int(j), int(best_r[j]), True) for j in picks]

    def proof_picks(info):
        """Ryan-Foster branching on the pair closest to 1/2, the side it leans to first."""
        j, r, on, _ = info
        return [(j, r, on)]

    def undo_to(k):
        """Undo the branchings stack[k:]."""
        while len(stack) > k:
            j, r, on, ex, _ = stack.pop()
            unfix(j, r, on, ex)

    def search(end, picks, dive=False, first=None):
        """Depth-first branch and price until `end`: ('cover', assignment), ('infeasible', None)
        when the tree is exhausted (a proof), ('time', None) with every branching undone. The
        dive stops at its first dead end instead (('time', None): it proves nothing). first: the
        current node's (kind, info) when its column generation is done already."""
        while True:
            if first is not None:
                (kind, info), first = first, None
            elif time.perf_counter() >= end:
                kind = "time"
            else:
                stats["bp_nodes"] += 1
                purge()
                kind, info = node()
            if kind == "time":
                undo_to(0)
                return "time", None
            if kind == "cover":
                return "cover", info
            if kind == "branch":
                for j, r, on in picks(info):
                    stack.append([j, r, on, fix(j, r, on), False])
                stats["bp_depth"] = max(stats.get("bp_depth", 0), len(stack))
                continue
            # infeasible node: reverse the deepest branching whose other side is untried
            stats["bp_pruned"] = stats.get("bp_pruned", 0) + 1
            open_ = [k for k, e in enumerate(stack) if not e[4]]
            if dive or not open_:
                undo_to(0)
                return ("time", None) if dive else ("infeasible", None)
            k = open_[-1]
            j, r, on = stack[k][:3]
            undo_to(k)
            stack.append([j, r, not on, fix(j, r, not on), True])

    # the root's column generation (both searches need it), then a dive for a schedule: depth
    # first, fixing the pairs the LP is nearly sure of (dive_picks), until a schedule, a dead end
    # or dive_share of the time left; then the search for a proof (proof_picks) from the root
    # again (the columns stay)
    stats["bp_nodes"] += 1
    root = node()
    if root[0] != "branch":
        return result(root[1], root[0] == "infeasible")
    if dive_share > 0:
        dive_end = time.perf_counter() + dive_share * (deadline - time.perf_counter())
        kind, info = search(dive_end, dive_picks, dive=True, first=root)
        stats["bp_dive_nodes"] = stats["bp_nodes"]
        if kind == "cover":
            stats["bp_found_by"] = "dive"
            return result(info, False)
        root = None      # the dive's columns changed the root's LP: solved again
    kind, info = search(deadline, proof_picks, first=root)
    return result(info, kind == "infeasible")
