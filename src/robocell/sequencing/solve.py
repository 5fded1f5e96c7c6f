"""Entry points: solve_gtsp, solve_tsp, solve_sop (method= a registered name or a callable).

Methods (``METHODS``):
  auto       Held-Karp when the DP is small (about < 0.5 s), otherwise large / ils / sop / lns as
             described below
  held_karp  exact dynamic programming (numba); refuses instances with > 2^25 DP states
  cpsat      exact CP-SAT circuit model (hinted by a short lns run); optimal when proven in time
  milp       exact HiGHS MILP, root LP with cluster-union and cluster-pair subtour cuts, lns
             incumbent, lazy cluster subtour cuts (closed tours without precedences;
             others go to cpsat); the strongest exact method for GTSP-LIB instances. Few
             clusters with many nodes (bounded_held_karp_small) go to the pruned Held-Karp
             (held_karp.held_karp_bounded) instead
  lns        GLNS-style large-neighbourhood search (heuristic, status feasible, no bound)
  large      closed symmetric GTSP/TSP without precedences, neighbour-list 2-opt / or-opt, cluster
             optimization and iterated local search (large.py), keeps short time limits on
             thousands of clusters, a cheap valid bound; auto picks it above
             large.AUTO_CLUSTERS clusters or when lns's non-interruptible start would take more
             than the time limit (large.prefer_large); others go to lns
  ils        closed symmetric TSP (singleton clusters, no precedences): iterated 2-opt / or-opt /
             LK-style local search with double-bridge kicks (ils.py; heuristic, status feasible,
             no bound); others go to lns. auto picks it for those problems when Held-Karp is too
             big and large is not chosen
  sop        sequential ordering (singleton clusters with precedences or an open path): Held-Karp
             when small, else iterated SOP-3-exchange local search (sop.py); others go to lns.
             auto picks it for singleton-cluster problems with precedences

A custom method is a callable ``f(problem, time_limit=..., seed=...) -> list[int]`` (a tour); its
tour is checked and costed here.
"""
from __future__ import annotations

import time
from typing import Callable

import numpy as np

from robocell.errors import StationError
from robocell.params import pick
from robocell.result import Limit, SolveResult, Status, resolve_method
from robocell.sequencing.params import (GTSPMilpParams, ILSParams, LargeParams, LNSParams,
                                       SOPParams)
from robocell.sequencing.problem import GTSPProblem, check_tour

AUTO_MAX_STATES = 1 << 22
AUTO_MAX_WORK = 3e8
BOUNDED_HK_MAX_WORK = 1e9     # relaxations of one start node's DP (milp's held_karp_bounded rule)


def _result(kind, status, tour, obj, bound, t0, method, limit=None, stats=None):
    return SolveResult(problem=kind, status=status, objective=obj, bound=bound,
                       seconds=time.perf_counter() - t0,
                       solution={"tour": [] if tour is None else [int(v) for v in tour]},
                       method=method, limit=limit, stats=stats or {})


def _trivially_infeasible(problem: GTSPProblem) -> bool:
    s = problem.start_cluster
    return s is not None and any(b == s for _, b in problem.precedences)


def _m_held_karp(problem, kind, time_limit, seed, t0, params=None):
    from robocell.sequencing.held_karp import held_karp
    tour, obj = held_karp(problem)
    if tour is None:
        return _result(kind, Status.INFEASIBLE, None, None, None, t0, "held_karp")
    return _result(kind, Status.OPTIMAL, tour, obj, obj, t0, "held_karp")


def _m_lns(problem, kind, time_limit, seed, t0, params=None, **kw):
    from robocell.sequencing.lns import lns
    tour, obj, stats = lns(problem, time_limit=max(0.0, time_limit - (time.perf_counter() - t0)),
                           seed=seed, params=pick(params, LNSParams), **kw)
    limit = Limit.TIME if stats.get("time_limit_hit") else None
    return _result(kind, Status.FEASIBLE, tour, obj, None, t0, "lns", limit, stats)


def _m_cpsat(problem, kind, time_limit, seed, t0, params=None):
    from robocell.sequencing.cpsat import solve_cpsat
    from robocell.sequencing.lns import lns
    hint_time = min(2.0, 0.1 * time_limit)
    hint, hobj, _ = lns(problem, time_limit=hint_time, seed=seed,
                        params=pick(params, LNSParams))
    rest = max(0.1, time_limit - (time.perf_counter() - t0))
    tour, obj, bound, proven, infeasible = solve_cpsat(problem, time_limit=rest, seed=seed,
                                                       hint=hint)
    if infeasible:
        return _result(kind, Status.INFEASIBLE, None, None, None, t0, "cpsat")
    if tour is None or obj > hobj:
        tour, obj = hint, hobj
    if bound is not None and obj - bound <= 1e-6 * max(1.0, abs(obj)):
        return _result(kind, Status.OPTIMAL, tour, obj, bound, t0, "cpsat")
    return _result(kind, Status.FEASIBLE, tour, obj, bound, t0, "cpsat",
                   None if proven else Limit.TIME)


def _m_milp(problem, kind, time_limit, seed, t0, params=None):
    if problem.precedences or not problem.closed:
        return _m_cpsat(problem, kind, time_limit, seed, t0, params)
    if problem.num_clusters <= 3:
        return _m_held_karp(problem, kind, time_limit, seed, t0, params)
    if bounded_held_karp_small(problem):
        from robocell.sequencing.held_karp import held_karp_bounded
        tour, obj, stats = held_karp_bounded(problem)
        return _result(kind, Status.OPTIMAL, tour, obj, obj, t0, "held_karp", stats=stats)
    from robocell.sequencing.lns import lns
    from robocell.sequencing.milp import gtsp_milp
    hint, hobj, _ = lns(problem, time_limit=min(2.0, 0.1 * time_limit), seed=seed,
                        params=pick(params, LNSParams))
    rest = max(0.1, time_limit - (time.perf_counter() - t0))
    tour, obj, bound, proven, stats = gtsp_milp(problem, time_limit=rest, seed=seed,
                                                hint_objective=hobj, hint_tour=hint,
                                                params=pick(params, GTSPMilpParams))
    if proven:
        return _result(kind, Status.OPTIMAL, tour, obj, obj, t0, "milp", stats=stats)
    if bound is not None and hobj - bound <= 1e-6 * max(1.0, abs(hobj)):
        return _result(kind, Status.OPTIMAL, hint, hobj, bound, t0, "milp", stats=stats)
    if tour is None or obj > hobj:
        tour, obj = hint, hobj
    return _result(kind, Status.FEASIBLE, tour, obj, bound, t0, "milp", Limit.TIME, stats)


def held_karp_small(problem) -> bool:
    """Whether Held-Karp solves the instance fast (about < 0.5 s): the `auto` rule."""
    from robocell.sequencing.held_karp import held_karp_size
    states, work = held_karp_size(problem)
    return states <= AUTO_MAX_STATES and work <= AUTO_MAX_WORK


def _m_ils(problem, kind, time_limit, seed, t0, params=None, **kw):
    from robocell.sequencing.ils import applicable, ils
    if not applicable(problem):
        return _m_lns(problem, kind, time_limit, seed, t0, params, **kw)
    tour, obj, stats = ils(problem, time_limit=max(0.0, time_limit - (time.perf_counter() - t0)),
                           seed=seed, params=pick(params, ILSParams), **kw)
    limit = Limit.TIME if stats.get("time_limit_hit") else None
    return _result(kind, Status.FEASIBLE, tour, obj, None, t0, "ils", limit, stats)


def bounded_held_karp_small(problem) -> bool:
    """Whether the pruned per-start-node Held-Karp (held_karp_bounded) is the faster proof for a
    closed tour without precedences: few clusters, many nodes (one start node's DP <= about 1 s;
    the pruning usually skips most of the others). Used by the milp method."""
    from robocell.sequencing.held_karp import MAX_STATES, held_karp_size
    if problem.precedences or not problem.closed or problem.num_clusters < 2:
        return False
    states, work = held_karp_size(problem)
    s = problem.start_cluster
    reps = min(len(c) for c in problem.clusters) if s is None else len(problem.clusters[s])
    return states <= MAX_STATES and work / reps <= BOUNDED_HK_MAX_WORK


def _m_sop(problem, kind, time_limit, seed, t0, params=None, **kw):
    if held_karp_small(problem):
        return _m_held_karp(problem, kind, time_limit, seed, t0, params)
    from robocell.sequencing.sop import sop_ils
    out = sop_ils(problem, time_limit=max(0.0, time_limit - (time.perf_counter() - t0)),
                  seed=seed, params=pick(params, SOPParams), **kw)
    if out is None:
        return _m_lns(problem, kind, time_limit, seed, t0, params, **kw)
    tour, obj, stats = out
    limit = Limit.TIME if stats.get("time_limit_hit") else None
    return _result(kind, Status.FEASIBLE, tour, obj, None, t0, "sop", limit, stats)


def _large_ok(problem):
    from robocell.sequencing.large import symmetric
    return problem.closed and not problem.precedences and symmetric(problem.cost)


def _m_large(problem, kind, time_limit, seed, t0, params=None):
    if not _large_ok(problem):
        return _m_lns(problem, kind, time_limit, seed, t0, params)
    from robocell.sequencing.large import solve_large
    tour, obj, bound, stats = solve_large(
        problem, time_limit=max(0.0, time_limit - (time.perf_counter() - t0)), seed=seed,
        params=pick(params, LargeParams))
    if bound is not None and obj - bound <= 1e-9 * max(1.0, abs(obj)):
        return _result(kind, Status.OPTIMAL, tour, obj, bound, t0, "large", stats=stats)
    return _result(kind, Status.FEASIBLE, tour, obj, bound, t0, "large", Limit.TIME, stats)


def solve_coords(problem, *, method: str = "auto", time_limit: float = 10.0, seed: int = 0,
                 kind: str = "gtsp", params=None) -> SolveResult:
    """Solve a ``large.CoordProblem`` (a coordinate file above formats.MAX_NODES nodes, no
    matrix): only the ``large`` method applies (``auto`` = ``large``); ``params``: LargeParams."""
    from robocell.sequencing.large import solve_large
    if method not in ("auto", "large"):
        raise StationError(f"method {method} needs the dense matrix, which is not built above "
                           "the node limit", key="--method", value=method,
                           fix="use --method auto or large")
    if time_limit is None or not time_limit > 0:
        raise StationError("time_limit must be positive", key="time_limit", value=time_limit,
                           fix="give seconds > 0")
    t0 = time.perf_counter()
    tour, obj, bound, stats = solve_large(problem, time_limit=time_limit, seed=seed,
                                          params=pick(params, LargeParams))
    errs = check_tour(problem, tour)
    if errs:   # an internal bug, never a user error
        raise RuntimeError(f"sequencing method large produced an invalid tour: {errs}")
    if bound is not None and obj - bound <= 1e-9 * max(1.0, abs(obj)):
        return _result(kind, Status.OPTIMAL, tour, obj, bound, t0, "large", stats=stats)
    return _result(kind, Status.FEASIBLE, tour, obj, bound, t0, "large", Limit.TIME, stats)


def _m_auto(problem, kind, time_limit, seed, t0, params=None, **kw):
    from robocell.sequencing.large import prefer_large
    if held_karp_small(problem):
        return _m_held_karp(problem, kind, time_limit, seed, t0, params)
    # large is stopped by the clock only: with an iteration budget (kw) lns keeps it deterministic
    if (not kw and prefer_large(problem.num_nodes, problem.num_clusters, time_limit)
            and _large_ok(problem)):
        return _m_large(problem, kind, time_limit, seed, t0, params)
    if problem.precedences and all(len(c) == 1 for c in problem.clusters):
        return _m_sop(problem, kind, time_limit, seed, t0, params, **kw)
    from robocell.sequencing.ils import applicable
    if applicable(problem):
        return _m_ils(problem, kind, time_limit, seed, t0, params, **kw)
    return _m_lns(problem, kind, time_limit, seed, t0, params, **kw)


METHODS: dict[str, Callable] = {
    "auto": _m_auto,
    "held_karp": _m_held_karp,
    "cpsat": _m_cpsat,
    "milp": _m_milp,
    "lns": _m_lns,
    "sop": _m_sop,
    "ils": _m_ils,
    "large": _m_large,
}


def solve_gtsp(problem: GTSPProblem, *, method: str | Callable = "auto", time_limit: float = 10.0,
               seed: int = 0, kind: str = "gtsp", iterations: int | None = None,
               params=None) -> SolveResult:
    """Solve a GTSPProblem. solution = {"tour": [node index per cluster, in visiting order]}.

    ``time_limit`` in seconds; ``seed`` makes the heuristic reproducible (up to where the time limit
    cuts it). ``iterations`` (methods lns, sop, ils and auto): stop the heuristic after that many
    iterations, so a seed gives the same tour whatever the machine load; the time limit stays an
    upper cap. ``params``: the Params of the backends, one or a tuple (LNSParams, ILSParams,
    SOPParams, LargeParams, GTSPMilpParams); each backend takes its own type, the defaults
    otherwise.
    Infeasible precedences give status infeasible.
    """
    if not isinstance(problem, GTSPProblem):
        raise TypeError("solve_gtsp expects a GTSPProblem")
    if time_limit is None or not time_limit > 0:
        raise StationError("time_limit must be positive", key="time_limit", value=time_limit,
                           fix="give seconds > 0")
    pick(params, LNSParams)               # StationError unless Params objects
    t0 = time.perf_counter()
    name, func = resolve_method(method, METHODS, "sequencing")
    problem.precedence_closure()          # StationError on a precedence cycle
    if _trivially_infeasible(problem):
        return _result(kind, Status.INFEASIBLE, None, None, None, t0, name)
    if func in (_m_lns, _m_auto, _m_sop, _m_ils) and iterations is not None:
        res = func(problem, kind, time_limit, seed, t0, params, max_iterations=int(iterations))
    elif func in METHODS.values():
        res = func(problem, kind, time_limit, seed, t0, params)
    else:
        tour = func(problem, time_limit=time_limit, seed=seed)
        errs = check_tour(problem, tour)
        if errs:
            raise ValueError(f"method {name} returned an invalid tour: {errs[0]}")
        res = _result(kind, Status.FEASIBLE, tour, problem.tour_cost(tour), None, t0, name)
    if res.solution["tour"]:
        errs = check_tour(problem, res.solution["tour"])
        if errs:   # an internal bug, never a user error
            raise RuntimeError(f"sequencing method {name} produced an invalid tour: {errs}")
    return res


def solve_tsp(cost, *, closed: bool = True, start: int | None = None,
              method: str | Callable = "auto", time_limit: float = 10.0, seed: int = 0,
              kind: str | None = None, params=None) -> SolveResult:
    """TSP/ATSP on an (n, n) cost matrix; tour = node indices. ``start`` fixes the first node.
    ``params`` as in solve_gtsp."""
    cost = np.asarray(cost, dtype=float)
    p = GTSPProblem(cost, [[i] for i in range(len(cost))], start_cluster=start, closed=closed)
    if kind is None:
        kind = "tsp" if p.is_symmetric() else "atsp"
    return solve_gtsp(p, method=method, time_limit=time_limit, seed=seed, kind=kind,
                      params=params)


def solve_sop(cost, precedences, *, start: int = 0, end: int | None = None,
              method: str | Callable = "auto", time_limit: float = 10.0, seed: int = 0,
              params=None) -> SolveResult:
    """Sequential ordering: open Hamiltonian path from ``start`` (and ending at ``end`` if given)
    with node precedences ``(a, b)`` = a before b. Objective = sum of the arc costs on the path."""
    cost = np.asarray(cost, dtype=float)
    n = len(cost)
    precs = set((int(a), int(b)) for a, b in precedences)
    if end is not None:
        precs |= {(v, end) for v in range(n) if v != end}
    p = GTSPProblem(cost, [[i] for i in range(n)], precedences=sorted(precs), start_cluster=start,
                    closed=False)
    return solve_gtsp(p, method=method, time_limit=time_limit, seed=seed, kind="sop",
                      params=params)
