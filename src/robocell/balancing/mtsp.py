"""Min-max multiple TSP: m robots leave a common depot (node 0), every other node is visited once,
minimize the longest closed tour. Dedicated ruin-and-recreate heuristic (numba) with a lower bound;
OR-Tools routing (through the RoutingProblem of the same instance) as the reference.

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


def held_karp_bound(cost: np.ndarray, *, upper: float | None = None, iterations: int = 1000) -> float:
    """Held-Karp 1-tree lower bound of the TSP on min(cost, cost.T) (valid for ATSP too), by
    subgradient ascent on node penalties; every evaluated 1-tree value is a valid bound."""
    from robocell.balancing._mtsp_fast import one_tree
    c = np.minimum(np.asarray(cost, dtype=float), np.asarray(cost, dtype=float).T)
    n = len(c)
    if n <= 2:
        return float(2 * c[0, 1]) if n == 2 else 0.0
    pi = np.zeros(n)
    best = -np.inf
    step_scale = 2.0
    stall = 0
    for _ in range(iterations):
        w = c + pi[:, None] + pi[None, :]
        val, deg = one_tree(w)
        lb = val - 2.0 * pi.sum()
        if lb > best + 1e-9:
            best, stall = lb, 0
        else:
            stall += 1
            if stall >= 10:
                step_scale /= 2
                stall = 0
        g = deg - 2.0
        gg = float(g @ g)
        if gg == 0 or step_scale < 1e-4:
            break
        target = upper if upper is not None and upper > lb else lb * 1.01 + 1e-9
        pi += step_scale * (target - lb) / gg * g
    return float(best)


def mtsp_lower_bound(cost: np.ndarray, num_robots: int, depot: int = 0, upper_sum: float | None = None) -> float:
    """Lower bound on the longest tour, valid without the triangle inequality: on the shortest-path
    closure d of the costs (every tour costs at least its closure cost), max of (a) the farthest
    round trip max_v d[depot, v] + d[v, depot], and (b) the Held-Karp bound of the TSP on d / m
    (the m tours form one closed walk through all cities, which shortcuts on d to a tour)."""
    from robocell.balancing.routing import _closure
    c = _closure(np.asarray(cost, dtype=float))
    others = [v for v in range(len(c)) if v != depot]
    if not others:
        return 0.0
    far = float(max(c[depot, v] + c[v, depot] for v in others))
    order = [depot] + others
    hk = held_karp_bound(c[np.ix_(order, order)], upper=upper_sum)
    return max(far, hk / num_robots)


def solve_mtsp(cost: np.ndarray, num_robots: int, *, depot: int = 0, time_limit: float = 10.0,
               seed: int = 0, method: str = "heuristic") -> SolveResult:
    """Min-max mTSP: ruin-and-recreate search with min-max insertion and 2-opt/or-opt per tour
    (numba; "heuristic"), or OR-Tools routing through solve_routing ("ortools"); plus a lower bound
    (see mtsp_lower_bound)."""
    t0 = time.perf_counter()
    c = np.ascontiguousarray(np.asarray(cost, dtype=float))
    n = len(c)
    if method not in ("heuristic", "ortools", "auto"):
        raise ValueError(f"unknown mtsp method {method!r}; choose one of: heuristic, ortools")
    if num_robots < 1:
        raise StationError("need at least one robot", key="--robots", value=num_robots, fix="use M >= 1")
    stats = {}
    if method == "ortools":
        from robocell.balancing.routing import solve_routing
        rp, cities = mtsp_routing(c, num_robots, depot)
        res = solve_routing(rp, method="ortools", time_limit=time_limit, seed=seed)
        if res.objective is None:
            return SolveResult("mtsp", Status.NO_SOLUTION, None, None, time.perf_counter() - t0, {},
                               "ortools", "time")
        tours = [[int(v) for _, v in res.solution["routes"][nm]] for nm in rp.robots]
    else:
        from robocell.balancing import _mtsp_fast as fast
        cities = np.array([v for v in range(n) if v != depot], dtype=np.int64)
        m = num_robots
        routes = np.zeros((m, max(1, len(cities))), dtype=np.int64)
        cnt = np.zeros(m, dtype=np.int64)
        lens = np.zeros(m)
        rng = np.random.default_rng(seed)
        for v in rng.permutation(cities):
            fast._insert_best(c, depot, routes, cnt, lens, int(v), lens.max())
        near = np.argsort(c + c.T, axis=1)[:, :min(n, 40)].astype(np.int64)
        sym = bool(np.allclose(c, c.T))
        lens0 = np.array([fast._route_len(c, depot, routes[r], cnt[r]) for r in range(m)])
        T0 = 0.01 * (lens0.max() + lens0.sum() / (10.0 * m))
        # the bound first: the search stops as soon as it proves the tours optimal (gap 0)
        lb0 = mtsp_lower_bound(c, num_robots, depot, upper_sum=float(lens0.sum()))
        budget = 0.8 * time_limit - (time.perf_counter() - t0)
        t1 = time.perf_counter()
        chunk, done, frac = 100, 0, 0.0
        stats["stopped"] = "time"
        while True:
            best = max(fast._route_len(c, depot, routes[r], cnt[r]) for r in range(m))
            if best - lb0 <= 1e-9 * max(1.0, best):
                stats["stopped"] = "bound"       # proven optimal: nothing left to search
                break
            el = time.perf_counter() - t1
            if el >= budget:
                break
            frac = el / budget
            ts = time.perf_counter()
            fast.rr_search(c, depot, routes, cnt, chunk, seed + done, sym, near, T0, frac,
                           min(1.0, frac + 0.01))
            done += chunk
            dt = time.perf_counter() - ts
            chunk = int(min(max(10, chunk * (0.02 / max(dt, 1e-6))), 10 ** 6))  # ~20 ms chunks
        stats["iterations"] = done
        tours = [routes[r, :cnt[r]].tolist() for r in range(m)]
    lengths = [_tour_len(c, depot, t) for t in tours]
    obj = max(lengths)
    lb = mtsp_lower_bound(c, num_robots, depot, upper_sum=sum(lengths))
    if method != "ortools":
        lb = max(lb, lb0)
    optimal = obj - lb <= 1e-9 * max(1.0, obj)
    routes_out = {str(k + 1): [int(v) for v in t] for k, t in enumerate(tours)}
    return SolveResult("mtsp", Status.OPTIMAL if optimal else Status.FEASIBLE, obj,
                       obj if optimal else lb, time.perf_counter() - t0,
                       {"routes": routes_out, "lengths": {str(k + 1): l for k, l in enumerate(lengths)}},
                       method if method != "auto" else "heuristic", None if optimal else "time", stats)


def _tour_len(c, depot, tour):
    if not tour:
        return 0.0
    seq = [depot] + list(tour) + [depot]
    return float(sum(c[a, b] for a, b in zip(seq[:-1], seq[1:])))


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
