"""``solve_coordination(problem, method=...)``: one entry point, several backends."""
from __future__ import annotations

from typing import Callable

from robocell.result import SolveResult, resolve_method

from .problem import CoordinationProblem


def _bnb(problem, **kw):
    from .bnb import solve_bnb
    return solve_bnb(problem, **kw)


def _cpsat(problem, **kw):
    from .cpsat import solve_cpsat
    return solve_cpsat(problem, **kw)


def _milp(problem, **kw):
    from .milp import solve_milp
    return solve_milp(problem, **kw)


def _pair(problem, **kw):
    from .twobot import solve_pair
    return solve_pair(problem, **kw)


METHODS: dict[str, Callable] = {"bnb": _bnb, "cpsat": _cpsat, "milp": _milp, "pair": _pair}


def solve_coordination(problem: CoordinationProblem, *, method: str | Callable = "bnb",
                       time_limit: float = 10.0, seed: int = 0, **options) -> SolveResult:
    """Minimize the makespan of a coordination problem.

    method: "bnb" (exact branch and bound, default), "cpsat" (OR-Tools CP-SAT, 2 workers),
    "milp" (big-M MILP on HiGHS), "pair" (exact two-robot DP; problems with two robots only) or a
    callable ``f(problem, time_limit=, seed=, **options) -> SolveResult``.
    solution = {"starts": {robot: [start time of each segment, s]}, "orders": [[zone, first robot]]}.
    """
    _, fn = resolve_method(method, METHODS, "coordination")
    return fn(problem, time_limit=time_limit, seed=seed, **options)


def infeasible_core(problem: CoordinationProblem, *, time_limit: float = 10.0,
                    method: str | Callable = "bnb") -> list | None:
    """A minimal set of zones that no schedule can keep together (deletion filter: drop each
    zone in turn, keep it out while the rest stays infeasible), or None when the problem is not
    proven infeasible. Every subset left is proven infeasible by `method`; removing any one zone
    of the result makes it feasible (proven, or not proven infeasible within the time)."""
    from robocell.result import Status

    def infeasible(zones) -> bool:
        res = solve_coordination(problem.with_zones(zones), method=method,
                                 time_limit=max(0.5, time_limit / 50))
        return res.status == Status.INFEASIBLE

    zones = list(problem.zones)
    if not infeasible(zones):
        return None
    k = 0
    while k < len(zones):
        trial = zones[:k] + zones[k + 1:]
        if infeasible(trial):
            zones = trial
        else:
            k += 1
    return zones
