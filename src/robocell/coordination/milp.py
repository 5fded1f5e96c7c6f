"""Big-M MILP of the thesis (formulation 3.1, after Pallottino et al. 2002) solved by HiGHS.

Variables: start time s of every segment (s), makespan c, one binary b_z per zone (1: robot a
first). Constraints: s_0 >= 0, s_{k+1} >= s_k + d_k, c >= s_last + d_last, and per zone
    s_b[b_first] >= s_a[a_last] + d_a[a_last] - M (1 - b_z)
    s_a[a_first] >= s_b[b_last] + d_b[b_last] - M b_z
with M = the sum of all durations (a valid horizon). Gap tolerances are set to zero so that
"optimal" means proven optimal. The chosen orders are turned back into the exact earliest-start
schedule.
"""
from __future__ import annotations

import time

import numpy as np

from robocell.highs import new_highs
from robocell.result import SolveResult, Status

from .problem import CoordinationProblem, earliest_starts, makespan, solution_dict




def solve_milp(problem: CoordinationProblem, *, time_limit: float = 10.0, seed: int = 0,
               threads: int = 1, **_) -> SolveResult:
    import highspy

    t0 = time.perf_counter()
    inf = highspy.kHighsInf
    offs, n_s = [], 0
    for d in problem.durations:
        offs.append(n_s)
        n_s += len(d)
    c_col = n_s
    n_z = problem.num_zones
    n_cols = n_s + 1 + n_z
    M = problem.horizon()
    lb = np.zeros(n_cols)
    ub = np.full(n_cols, inf)
    ub[n_s + 1:] = 1.0
    for i, f in enumerate(problem.fixed_orders()):  # fixed orders: fix the binary
        if f:
            lb[n_s + 1 + i] = ub[n_s + 1 + i] = 1.0 if f > 0 else 0.0
    rows_lo, starts, idx, val = [], [], [], []

    def row(lo, cols, coefs):
        rows_lo.append(lo)
        starts.append(len(idx))
        idx.extend(cols)
        val.extend(coefs)

    for r, d in enumerate(problem.durations):
        o = offs[r]
        for k in range(len(d) - 1):
            row(d[k], [o + k + 1, o + k], [1.0, -1.0])
        row(d[-1], [c_col, o + len(d) - 1], [1.0, -1.0])
    for i, z in enumerate(problem.zones):
        a, b = problem.robot_index(z.a), problem.robot_index(z.b)
        da, db = problem.durations[a][z.a_last], problem.durations[b][z.b_last]
        bz = n_s + 1 + i
        # s_b[bf] - s_a[al] - M b >= da - M
        row(da - M, [offs[b] + z.b_first, offs[a] + z.a_last, bz], [1.0, -1.0, -M])
        # s_a[af] - s_b[bl] + M b >= db
        row(db, [offs[a] + z.a_first, offs[b] + z.b_last, bz], [1.0, -1.0, M])
    h = new_highs()
    h.setOptionValue("time_limit", float(max(time_limit, 1e-3)))
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("threads", int(threads))
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 1e-9)
    h.addVars(n_cols, lb, ub)
    if n_z:
        zi = np.arange(n_s + 1, n_cols, dtype=np.int32)
        h.changeColsIntegrality(n_z, zi, np.array([highspy.HighsVarType.kInteger] * n_z))
    h.changeColsCost(1, np.array([c_col], dtype=np.int32), np.array([1.0]))
    nr = len(rows_lo)
    h.addRows(nr, np.array(rows_lo), np.full(nr, inf), len(idx), np.array(starts, dtype=np.int32),
              np.array(idx, dtype=np.int32), np.array(val))
    h.run()
    seconds = time.perf_counter() - t0
    ms = h.getModelStatus()
    info = h.getInfo()
    stats = {"nodes": int(getattr(info, "mip_node_count", 0)), "model_status": str(ms)}
    has_sol = info.primal_solution_status == 2  # kSolutionStatusFeasible
    if ms == highspy.HighsModelStatus.kInfeasible:  # only with fixed orders that deadlock
        return SolveResult("coordination", Status.INFEASIBLE, None, None, seconds, {}, "milp", None, stats)
    if not has_sol:
        return SolveResult("coordination", Status.NO_SOLUTION, None, None, seconds, {}, "milp",
                           "time", stats)
    x = np.asarray(h.getSolution().col_value)
    starts_ = earliest_starts(problem, [bool(v > 0.5) for v in x[n_s + 1:]])
    assert starts_ is not None, "MILP orders must be acyclic"
    obj = makespan(problem, starts_)
    proven = ms == highspy.HighsModelStatus.kOptimal
    bound = obj if proven else min(obj, float(info.mip_dual_bound))
    status = Status.OPTIMAL if proven else Status.FEASIBLE
    return SolveResult("coordination", status, obj, bound, seconds, solution_dict(problem, starts_),
                       "milp", None if proven else "time", stats)
