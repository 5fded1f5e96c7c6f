"""CP-SAT backend: integer start times, one ordering literal per zone (enforced linear constraints).

Durations are scaled to integers by the smallest power of ten (up to 10^6) that makes them exact;
if none does, they are rounded to microseconds and the result is at best FEASIBLE (the proven bound is
corrected by the total rounding error). The chosen orders are turned back into the exact earliest-start
schedule in floating point, so the reported objective is always exact for the returned schedule.
"""
from __future__ import annotations

import time

from robocell.result import SolveResult, Status

from .problem import CoordinationProblem, earliest_starts, makespan, solution_dict


def integer_scale(problem: CoordinationProblem, max_digits: int = 6) -> tuple[int, bool]:
    """(scale, exact): the smallest 10^k making every duration an integer within 1e-9 s."""
    for k in range(max_digits + 1):
        s = 10 ** k
        if all(abs(x * s - round(x * s)) <= 1e-9 * s for d in problem.durations for x in d):
            return s, True
    return 10 ** max_digits, False


def solve_cpsat(problem: CoordinationProblem, *, time_limit: float = 10.0, seed: int = 0,
                num_workers: int = 2, **_) -> SolveResult:
    from ortools.sat.python import cp_model

    t0 = time.perf_counter()
    scale, exact = integer_scale(problem)
    D = [[int(round(x * scale)) for x in d] for d in problem.durations]
    horizon = sum(sum(d) for d in D)
    m = cp_model.CpModel()
    S = []
    for name, d in zip(problem.robots, D):
        s = [m.new_int_var(0, horizon - sum(d[k:]), f"s_{name}_{k}") for k in range(len(d))]
        for k in range(len(d) - 1):
            m.add(s[k + 1] >= s[k] + d[k])
        S.append(s)
    cmax = m.new_int_var(max(sum(d) for d in D), horizon, "makespan")  # fixed orders: see below
    for s, d in zip(S, D):
        m.add(cmax >= s[-1] + d[-1])
    lits = []
    for i, z in enumerate(problem.zones):
        a, b = problem.robot_index(z.a), problem.robot_index(z.b)
        x = m.new_bool_var(f"a_first_{i}")
        m.add(S[b][z.b_first] >= S[a][z.a_last] + D[a][z.a_last]).only_enforce_if(x)
        m.add(S[a][z.a_first] >= S[b][z.b_last] + D[b][z.b_last]).only_enforce_if(~x)
        if z.first is not None:
            m.add(x == (1 if z.first == z.a else 0))
        lits.append(x)
    m.minimize(cmax)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = int(num_workers)
    solver.parameters.random_seed = int(seed)
    st = solver.solve(m)
    seconds = time.perf_counter() - t0
    stats = {"scale": scale, "exact_scale": exact, "branches": solver.num_branches}
    if st in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        starts = earliest_starts(problem, [bool(solver.value(x)) for x in lits])
        assert starts is not None, "CP-SAT orders must be acyclic"
        obj = makespan(problem, starts)
        bound = solver.best_objective_bound / scale
        if not exact:  # rounding by at most 0.5/scale per duration on the critical path
            bound -= 0.5 * sum(len(d) for d in D) / scale
        bound = min(bound, obj)
        status = Status.OPTIMAL if (st == cp_model.OPTIMAL and exact) else Status.FEASIBLE
        if status is Status.OPTIMAL:
            bound = obj
        return SolveResult("coordination", status, obj, bound, seconds, solution_dict(problem, starts),
                           "cpsat", None if st == cp_model.OPTIMAL else "time", stats)
    if st == cp_model.INFEASIBLE:  # only with fixed orders that deadlock
        return SolveResult("coordination", Status.INFEASIBLE, None, None, seconds, {}, "cpsat", None, stats)
    return SolveResult("coordination", Status.NO_SOLUTION, None, None, seconds, {}, "cpsat", "time", stats)
