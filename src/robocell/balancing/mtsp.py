"""Min-max multiple TSP: m robots leave a common depot (node 0), every other node is visited once,
minimize the longest closed tour. Solved as a RoutingProblem (identical matrices, one alternative,
no process time) with the routing heuristic; plus a lower bound.

Solution layout: ``{"routes": {"1": [node, ...], ...}, "lengths": {...}}`` with node indices of the
file (0-based matrix indices, depot excluded), and ``labels`` = the file's node numbers.
"""
from __future__ import annotations

import time

import numpy as np

from robocell.errors import StationError
from robocell.result import SolveResult, Status


def mtsp_routing(cost: np.ndarray, num_robots: int, depot: int = 0):
    """The RoutingProblem of a min-max mTSP (robot k = salesman k+1)."""
    from robocell.balancing.routing import RoutingProblem
    cost = np.asarray(cost, dtype=float)
    n = len(cost)
    if num_robots < 1:
        raise StationError("need at least one robot", key="--robots", value=num_robots, fix="use M >= 1")
    cities = [v for v in range(n) if v != depot]
    alts = [[[v] for _ in range(num_robots)] for v in cities]
    return RoutingProblem([str(k + 1) for k in range(num_robots)], [depot] * num_robots,
                          [cost] * num_robots, alts, np.zeros((len(cities), num_robots)), [], True,
                          [str(v) for v in cities]), cities


def mtsp_lower_bound(cost: np.ndarray, num_robots: int, depot: int = 0) -> float:
    """max(farthest round trip from the depot, (1-tree bound of the TSP) / m ... not used) =
    max over cities v of cost[depot, v] + cost[v, depot] (each city is on some closed tour, and a
    tour through v is at least that long with the triangle inequality)."""
    c = np.asarray(cost, dtype=float)
    others = [v for v in range(len(c)) if v != depot]
    if not others:
        return 0.0
    return float(max(c[depot, v] + c[v, depot] for v in others))


def solve_mtsp(cost: np.ndarray, num_robots: int, *, depot: int = 0, time_limit: float = 10.0,
               seed: int = 0, method: str = "heuristic") -> SolveResult:
    """Min-max mTSP heuristic (routing local search with solve_gtsp inside) and its lower bound.

    The lower bound needs the triangle inequality (true for TSPLIB distances up to rounding)."""
    from robocell.balancing.routing import solve_routing
    t0 = time.perf_counter()
    if method not in ("heuristic", "ortools", "auto"):
        raise ValueError(f"unknown mtsp method {method!r}; choose one of: heuristic, ortools")
    rp, cities = mtsp_routing(cost, num_robots, depot)
    res = solve_routing(rp, method="ortools" if method == "ortools" else "heuristic",
                        time_limit=time_limit, seed=seed)
    lb = mtsp_lower_bound(cost, num_robots, depot)
    if res.objective is None:
        return SolveResult("mtsp", Status.NO_SOLUTION, None, lb, time.perf_counter() - t0, {},
                           res.method, "time")
    routes = {nm: [int(v) for _, v in rt] for nm, rt in res.solution["routes"].items()}
    obj = res.objective
    optimal = obj - lb <= 1e-9 * max(1.0, obj)
    return SolveResult("mtsp", Status.OPTIMAL if optimal else Status.FEASIBLE, obj,
                       obj if optimal else lb, time.perf_counter() - t0,
                       {"routes": routes, "lengths": res.solution["loads"]}, res.method,
                       None if optimal else "time", res.stats)


def check_mtsp(cost: np.ndarray, num_robots: int, solution: dict, depot: int = 0) -> tuple[list[str], float]:
    """Independent check: every non-depot node once, at most m tours; returns (violations, makespan)."""
    c = np.asarray(cost, dtype=float)
    routes = solution.get("routes", {})
    errs = []
    if len(routes) > num_robots:
        errs.append(f"{len(routes)} tours for {num_robots} robots")
    seen = [v for r in routes.values() for v in r]
    want = sorted(v for v in range(len(c)) if v != depot)
    if sorted(seen) != want:
        errs.append("nodes not visited exactly once")
    lengths = []
    for r in routes.values():
        seq = [depot] + list(r) + [depot]
        lengths.append(float(sum(c[a, b] for a, b in zip(seq[:-1], seq[1:]))) if r else 0.0)
    return errs, max(lengths) if lengths else 0.0
