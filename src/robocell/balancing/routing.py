"""Min-max heterogeneous generalized VRP: assign tasks to robots and order each robot's route.

Every robot r has its own motion-time matrix ``cost[r]`` (n_r x n_r, seconds) over its own nodes
(robot configurations), a start node ``start_node[r]``; each task i can be done by robot r at any
node of ``alternatives[i][r]`` (empty = robot r may not do task i) and takes ``process_time[i, r]``
seconds there. The load of a robot = motion time along its route (from its start node through the
chosen nodes, back to the start when ``closed``) + the process times of its tasks. The objective is
the makespan = max over robots of the loads (motion waits between robots are not modelled here).

Precedences (a, b) are enforced in the route order when a and b are on the same robot; between
different robots they are left to the coordination stage (no timing is modelled here).

Solution layout: ``{"routes": {robot name: [[task, node], ...]}, "loads": {robot: seconds}}``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robocell.errors import StationError
from robocell.files import read_input
from robocell.balancing.params import RoutingLPParams
from robocell.params import pick
from robocell.result import Limit, SolveResult, Status, resolve_method


@dataclass(frozen=True, eq=False)
class RoutingProblem:
    """Immutable min-max heterogeneous GVRP instance (see the module docstring)."""

    robots: list
    start_node: list
    cost: list
    alternatives: list
    process_time: np.ndarray
    precedences: list = field(default_factory=list)
    closed: bool = True
    task_names: list | None = None
    name: str = "routing"

    def __post_init__(self):
        robots = [str(r) for r in self.robots]
        R = len(robots)
        if R == 0 or len(set(robots)) != R:
            raise StationError("robots must be a non-empty list of distinct names", key="robots",
                               value=robots, fix="e.g. [\"R1\", \"R2\"]")
        if len(self.cost) != R or len(self.start_node) != R:
            raise StationError("need one cost matrix and one start node per robot", key="cost",
                               value=(len(self.cost), len(self.start_node)), fix=f"give {R} of each")
        costs = []
        for r, c in enumerate(self.cost):
            try:
                c = np.array(c, dtype=float)
            except (TypeError, ValueError):
                raise StationError("cost matrix must hold numbers (seconds)", key=f"cost[{r}]",
                                   value=_first_bad(c), fix="give an (n_r, n_r) matrix of numbers >= 0") from None
            if c.ndim != 2 or c.shape[0] != c.shape[1] or c.shape[0] == 0:
                raise StationError("cost matrix must be square", key=f"cost[{r}]",
                                   value=getattr(c, "shape", None), fix="give an (n_r, n_r) matrix")
            if not np.all(np.isfinite(c)) or np.any(c < 0):
                raise StationError("motion times must be finite and >= 0", key=f"cost[{r}]",
                                   fix="use a large finite time for impossible motions")
            c.setflags(write=False)
            costs.append(c)
        try:
            starts = [int(s) for s in self.start_node]
        except (TypeError, ValueError):
            raise StationError("start node must be an integer", key="start_node",
                               value=list(self.start_node), fix="give a node index per robot") from None
        for r, s in enumerate(starts):
            if not 0 <= s < len(costs[r]):
                raise StationError("start node out of range", key=f"start_node[{r}]", value=s,
                                   fix=f"use 0..{len(costs[r]) - 1}")
        n = len(self.alternatives)
        alts = []
        for i, row in enumerate(self.alternatives):
            if len(row) != R:
                raise StationError("alternatives need one list per robot", key=f"alternatives[{i}]",
                                   value=len(row), fix=f"give {R} lists (empty = not allowed)")
            arow = []
            for r, nodes in enumerate(row):
                try:
                    if isinstance(nodes, (str, bytes)) or any(isinstance(v, bool) or (
                            isinstance(v, float) and v != int(v)) for v in nodes):
                        raise ValueError
                    nodes = [int(v) for v in nodes]
                except (TypeError, ValueError, OverflowError):
                    raise StationError("alternatives must be lists of node indices",
                                       key=f"alternatives[{i}][{r}]", value=nodes,
                                       fix="e.g. [3, 4]") from None
                for v in nodes:
                    if not 0 <= v < len(costs[r]):
                        raise StationError("node index out of range", key=f"alternatives[{i}][{r}]",
                                           value=v, fix=f"use 0..{len(costs[r]) - 1}")
                arow.append(nodes)
            if not any(arow):
                raise StationError("task has no allowed robot", key=f"alternatives[{i}]",
                                   fix="give at least one robot a node for the task")
            alts.append(arow)
        try:
            p = np.array(self.process_time, dtype=float).reshape(n, R) if n else np.zeros((0, R))
        except (TypeError, ValueError):
            raise StationError("process times must be numbers, one per task and robot",
                               key="process_time", fix="seconds >= 0") from None
        if np.any(~np.isfinite(p) & np.array([[bool(alts[i][r]) for r in range(R)] for i in range(n)]).reshape(n, R)) \
                or np.any(p[np.isfinite(p)] < 0):
            raise StationError("process times must be finite and >= 0 for allowed (task, robot)",
                               key="process_time", fix="use seconds >= 0")
        precs = []
        for pr in self.precedences:
            try:
                a, b = pr
                a, b = int(a), int(b)
            except (TypeError, ValueError):
                raise StationError("a precedence is a pair of tasks", key="precedences", value=pr,
                                   fix='e.g. ["S01", "S02"]') from None
            if not (0 <= a < n and 0 <= b < n) or a == b:
                raise StationError("precedence must name two different tasks", key="precedences",
                                   value=(a, b), fix=f"task indices are 0..{n - 1}")
            precs.append((a, b))
        cycle = _precedence_cycle(n, precs)
        if cycle:
            names = self.task_names if self.task_names is not None and len(self.task_names) == n else None
            shown = " -> ".join(str(names[t]) if names else str(t) for t in cycle + cycle[:1])
            raise StationError(f"precedences form a cycle ({shown})", key="precedences",
                               fix="remove one precedence of the cycle")
        p.setflags(write=False)
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "start_node", starts)
        object.__setattr__(self, "cost", costs)
        object.__setattr__(self, "alternatives", alts)
        object.__setattr__(self, "process_time", p)
        object.__setattr__(self, "precedences", precs)
        object.__setattr__(self, "closed", bool(self.closed))
        names = [str(t) for t in self.task_names] if self.task_names is not None else None
        object.__setattr__(self, "task_names", names)

    @property
    def num_tasks(self) -> int:
        return len(self.alternatives)

    @property
    def num_robots(self) -> int:
        return len(self.robots)

    def allowed(self, task: int, robot: int) -> bool:
        return bool(self.alternatives[task][robot])

    def route_load(self, robot: int, route) -> float:
        """Load of robot (index) for route [[task, node], ...]: motion + process times (s)."""
        c = self.cost[robot]
        s = self.start_node[robot]
        prev, total = s, 0.0
        for task, node in route:
            total += c[prev, node] + self.process_time[task, robot]
            prev = node
        if self.closed and route:
            total += c[prev, s]
        return float(total)


def _first_bad(obj):
    """The first entry of a nested list that is not a number (for error messages)."""
    stack = [obj]
    while stack:
        x = stack.pop(0)
        if isinstance(x, (list, tuple)):
            stack = list(x) + stack
        elif isinstance(x, bool) or not isinstance(x, (int, float)):
            return x
    return None


def _precedence_cycle(n: int, precs) -> list[int]:
    """The tasks of one precedence cycle, in order ([] when the precedences are acyclic)."""
    succ = [[] for _ in range(n)]
    for a, b in precs:
        succ[a].append(b)
    color = [0] * n
    parent = [-1] * n
    for s in range(n):
        if color[s]:
            continue
        stack = [(s, 0)]
        color[s] = 1
        while stack:
            u, k = stack[-1]
            if k < len(succ[u]):
                stack[-1] = (u, k + 1)
                v = succ[u][k]
                if color[v] == 0:
                    color[v] = 1
                    parent[v] = u
                    stack.append((v, 0))
                elif color[v] == 1:          # back arc u -> v closes a cycle v ... u
                    cyc = [u]
                    while cyc[-1] != v:
                        cyc.append(parent[cyc[-1]])
                    return cyc[::-1]
            else:
                color[u] = 2
                stack.pop()
    return []


# ----------------------------------------------------------------------------------- JSON format
def read_routing(path: str | Path) -> RoutingProblem:
    """Read the routing JSON format (docs/balancing.md)::

        {"robots": [{"name": "R1", "start": 0, "cost": [[...], ...]}, ...],
         "tasks": [{"name": "S01", "alternatives": {"R1": [3, 4]}, "process_time": {"R1": 1.5}}],
         "precedences": [["S01", "S02"]], "closed": true}
    """
    path = Path(path)
    try:
        data = json.loads(read_input(path))
    except json.JSONDecodeError as exc:
        raise StationError(f"invalid JSON at line {exc.lineno}", file=str(path), fix=exc.msg) from None
    try:
        return routing_from_dict(data)
    except StationError as exc:
        raise StationError(exc.args[0], file=str(path)) from None
    except (TypeError, ValueError, AttributeError, KeyError, IndexError) as exc:
        raise StationError(f"malformed routing file ({type(exc).__name__}: {str(exc)[:120]})",
                           file=str(path), fix="see the format in docs/balancing.md") from None


def routing_from_dict(data: dict) -> RoutingProblem:
    """Build a RoutingProblem from the JSON layout of read_routing."""
    def need(obj, key, where):
        if not isinstance(obj, dict) or key not in obj:
            raise StationError("missing key", key=f"{where}.{key}" if where else key,
                               fix=f"add \"{key}\" (see docs/balancing.md)")
        return obj[key]
    robots = need(data, "robots", "")
    tasks = need(data, "tasks", "")
    if not isinstance(robots, list) or not robots:
        raise StationError("robots must be a non-empty list", key="robots", fix="see docs/balancing.md")
    if not isinstance(tasks, list):
        raise StationError("tasks must be a list", key="tasks", fix="see docs/balancing.md")
    names = [str(need(r, "name", f"robots[{k}]")) for k, r in enumerate(robots)]
    idx = {nm: k for k, nm in enumerate(names)}
    costs = [need(r, "cost", f"robots[{k}]") for k, r in enumerate(robots)]
    for k, c in enumerate(costs):
        try:
            np.array(c, dtype=float)
        except (TypeError, ValueError):
            raise StationError("cost matrix must hold numbers (seconds)", key=f"robots[{k}].cost",
                               value=_first_bad(c), fix="give an (n, n) matrix of numbers >= 0") from None
    starts = [r.get("start", 0) for r in robots]
    tnames, alts, proc = [], [], []
    for i, t in enumerate(tasks):
        tnames.append(str(t.get("name", i)) if isinstance(t, dict) else str(i))
        a = need(t, "alternatives", f"tasks[{i}]")
        if not isinstance(a, dict):
            raise StationError("alternatives must map robot names to node lists",
                               key=f"tasks[{i}].alternatives", value=a, fix='e.g. {"R1": [3, 4]}')
        pt = t.get("process_time", 0.0)
        row, prow = [[] for _ in names], [0.0] * len(names)
        for rn, nodes in a.items():
            if rn not in idx:
                raise StationError("unknown robot", key=f"tasks[{i}].alternatives", value=rn,
                                   fix=f"use one of {names}")
            if not isinstance(nodes, list):
                raise StationError("nodes must be a list of node indices",
                                   key=f"tasks[{i}].alternatives.{rn}", value=nodes, fix="e.g. [3, 4]")
            row[idx[rn]] = list(nodes)
        for rn in names:
            v = pt.get(rn, 0.0) if isinstance(pt, dict) else pt
            try:
                prow[idx[rn]] = float(v)
            except (TypeError, ValueError):
                raise StationError("process time must be a number", key=f"tasks[{i}].process_time",
                                   value=v, fix="seconds >= 0") from None
        alts.append(row)
        proc.append(prow)
    tidx = {nm: k for k, nm in enumerate(tnames)}
    precs = []
    for k, pr in enumerate(data.get("precedences", [])):
        try:
            precs.append(tuple(tidx[x] if isinstance(x, str) else int(x) for x in pr))
        except KeyError as exc:
            raise StationError("unknown task in precedence", key=f"precedences[{k}]",
                               value=exc.args[0], fix="use task names or indices") from None
    return RoutingProblem(names, starts, costs, alts, np.array(proc).reshape(len(tasks), len(names)),
                          precs, bool(data.get("closed", True)), tnames, data.get("name", "routing"))


# ----------------------------------------------------------------------------------- checking
def check_routing(problem: RoutingProblem, solution: dict) -> list[str]:
    """Independent check of a routing solution; returns the violations (empty = valid)."""
    out = []
    routes = solution.get("routes")
    if not isinstance(routes, dict):
        return ["solution has no routes"]
    seen = {}
    for rname, route in routes.items():
        if rname not in problem.robots:
            out.append(f"unknown robot {rname}")
            continue
        r = problem.robots.index(rname)
        for pos, (task, node) in enumerate(route):
            if not 0 <= task < problem.num_tasks:
                out.append(f"{rname}: unknown task {task}")
                continue
            if task in seen:
                out.append(f"task {task} visited twice")
            seen[task] = (r, pos)
            if node not in problem.alternatives[task][r]:
                out.append(f"{rname}: node {node} is not an alternative of task {task}")
    for i in range(problem.num_tasks):
        if i not in seen:
            out.append(f"task {i} not visited")
    for a, b in problem.precedences:
        if a in seen and b in seen and seen[a][0] == seen[b][0] and seen[a][1] > seen[b][1]:
            out.append(f"precedence {a} -> {b} violated on robot {problem.robots[seen[a][0]]}")
    return out


def routing_makespan(problem: RoutingProblem, solution: dict) -> float:
    """Makespan recomputed from the routes (max over robots of motion + process time)."""
    routes = solution["routes"]
    return max(problem.route_load(r, routes.get(nm, [])) for r, nm in enumerate(problem.robots))


# ----------------------------------------------------------------------------------- helpers
def _closure(c: np.ndarray) -> np.ndarray:
    """Shortest-path closure (Floyd-Warshall): a metric lower bound of the motion times."""
    d = c.copy()
    np.fill_diagonal(d, 0.0)
    for k in range(len(d)):
        d = np.minimum(d, d[:, k:k + 1] + d[k:k + 1, :])
    return d


class _RouteOracle:
    """Per-robot optimal route over a task subset via robocell.sequencing.solve_gtsp (memoized).

    metric=True uses the shortest-path closure of the motion times, which makes the optimal route
    time monotone in the task set (a valid bound in branch and bound)."""

    def __init__(self, problem: RoutingProblem, metric: bool, method: str = "held_karp",
                 time_limit: float = 5.0, seed: int = 0):
        self.p = problem
        self.cost = ([_closure_cache(problem, r) for r in range(problem.num_robots)] if metric
                     else problem.cost)
        self.method, self.time_limit, self.seed = method, time_limit, seed
        self.memo: dict = {}
        self.exact = True
        self.calls = 0

    def route(self, r: int, tasks: frozenset):
        """(motion time, [[task, node], ...]) of the best route of robot r over `tasks`."""
        key = (r, tasks)
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        p = self.p
        if not tasks:
            res = (0.0, [])
        else:
            from robocell.sequencing import GTSPProblem, solve_gtsp
            order = sorted(tasks)
            idx = [p.start_node[r]]
            clusters = [[0]]
            owner = [None]
            for t in order:
                nodes = p.alternatives[t][r]
                clusters.append(list(range(len(idx), len(idx) + len(nodes))))
                idx.extend(nodes)
                owner.extend([t] * len(nodes))
            pos = {t: k + 1 for k, t in enumerate(order)}
            precs = [(pos[a], pos[b]) for a, b in p.precedences if a in pos and b in pos]
            sub = self.cost[r][np.ix_(idx, idx)]
            g = GTSPProblem(sub, clusters, precs, start_cluster=0, closed=p.closed)
            sr = solve_gtsp(g, method=self.method, time_limit=self.time_limit, seed=self.seed)
            self.calls += 1
            if sr.status == Status.INFEASIBLE:
                res = (math.inf, None)
            else:
                if sr.status != Status.OPTIMAL:
                    self.exact = False
                tour = sr.solution["tour"]
                k0 = tour.index(0)
                tour = tour[k0:] + tour[:k0]
                route = [[owner[v], idx[v]] for v in tour[1:]]
                res = (float(sr.objective), route)
        self.memo[key] = res
        return res


def _solution(problem: RoutingProblem, routes: list) -> dict:
    return {"routes": {nm: [[int(t), int(v)] for t, v in routes[r]] for r, nm in enumerate(problem.robots)},
            "loads": {nm: problem.route_load(r, routes[r]) for r, nm in enumerate(problem.robots)}}


def _result(problem, method, t0, routes, bound, proven, limit, stats):
    secs = time.perf_counter() - t0
    if routes is None:
        return SolveResult("routing", Status.NO_SOLUTION, None, bound, secs, {}, method, limit, stats)
    sol = _solution(problem, routes)
    obj = max(sol["loads"].values())
    if bound is not None:
        bound = min(bound, obj)
    optimal = proven or (bound is not None and obj - bound <= 1e-9 * max(1.0, obj))
    return SolveResult("routing", Status.OPTIMAL if optimal else Status.FEASIBLE, obj,
                       obj if optimal else bound, secs, sol, method, None if optimal else limit, stats)


def _simple_bound(problem: RoutingProblem, time_limit: float = 0.0) -> float:
    """Lower bound on the makespan (s).

    Every task i done by robot r at node v costs at least c[i, r] = process_time[i, r] +
    min over v in alternatives[i][r] of the cheapest arc into v (from the start node or another
    task node of r), since each visited node is entered by its own arc. Hence any
    solution induces an R||Cmax assignment whose loads are >= sum c[i, r]: the R||Cmax bound on c
    (HiGHS, `time_limit` s; or the trivial R||Cmax bound when time_limit is 0) is a bound. Also >=
    the cheapest single-task route of each task."""
    p = problem
    n, R = p.num_tasks, p.num_robots
    if n == 0:
        return 0.0
    cmat = np.full((n, R), np.inf)
    single = np.full(n, np.inf)
    for r in range(R):
        d = _closure_cache(p, r)
        s = p.start_node[r]
        for i, best_in in cheapest_in_arcs(p, r).items():
            cmat[i, r] = p.process_time[i, r] + best_in
            for v in p.alternatives[i][r]:
                single[i] = min(single[i], d[s, v] + (d[v, s] if p.closed else 0.0) + p.process_time[i, r])
    bound = float(single.max())
    mins = cmat.min(axis=1)
    bound = max(bound, float(mins.sum() / R))
    if time_limit > 0:
        from robocell.balancing.rcmax import RcmaxProblem, solve_milp
        res = solve_milp(RcmaxProblem(cmat), time_limit=time_limit)
        if res.bound is not None:
            bound = max(bound, float(res.bound) - 1e-9 * max(1.0, abs(res.bound)))
    return bound


def cheapest_in_arcs(p: RoutingProblem, r: int) -> dict:
    """Per task robot r may do: the cheapest arc into one of its nodes from the start node or a
    node of another task (a real arc from the previous stop: no closure needed)."""
    c = np.asarray(p.cost[r])
    s = p.start_node[r]
    used = sorted({s} | {v for row in p.alternatives for v in row[r]})
    out = {}
    for i, row in enumerate(p.alternatives):
        nodes = row[r]
        if nodes:
            src = [u for u in used if u not in set(nodes)] or [s]
            out[i] = float(c[np.ix_(src, list(nodes))].min())
    return out


def _closure_cache(p: RoutingProblem, r: int) -> np.ndarray:
    """Metric closure of robot r's matrix, cached on the (immutable) problem object."""
    cache = p.__dict__.get("_closures")
    if cache is None:
        cache = {}
        object.__setattr__(p, "_closures", cache)
    if r not in cache:
        cache[r] = _closure(p.cost[r])
    return cache[r]


# ----------------------------------------------------------------------------------- heuristic
def _insertion(problem, r, route, task, cost):
    """Best (delta motion, position, node) to insert `task` into robot r's route (precedences kept,
    read from the problem's cached precedence set)."""
    p = problem
    s = p.start_node[r]
    nodes = p.alternatives[task][r]
    if not nodes:
        return math.inf, -1, -1
    lo, hi = 0, len(route)
    prec = _prec_set(p)
    for k, (t, _) in enumerate(route):
        if (t, task) in prec:
            lo = max(lo, k + 1)
        if (task, t) in prec:
            hi = min(hi, k)
    if lo > hi:
        return math.inf, -1, -1
    seq = [s] + [v for _, v in route]
    best = (math.inf, -1, -1)
    cv = np.array(nodes)
    for pos in range(lo, hi + 1):
        a = seq[pos]
        if pos < len(route):
            b = seq[pos + 1]
            d = cost[a, cv] + cost[cv, b] - cost[a, b]
        elif p.closed:
            d = cost[a, cv] + cost[cv, s] - (cost[a, s] if route else 0.0)
        else:
            d = cost[a, cv]
        k = int(np.argmin(d))
        if d[k] < best[0]:
            best = (float(d[k]), pos, int(cv[k]))
    return best


def _prec_set(p: RoutingProblem) -> frozenset:
    """Precedence pairs as a set, cached on the (immutable) problem object."""
    s = p.__dict__.get("_prec_set")
    if s is None:
        s = frozenset(p.precedences)
        object.__setattr__(p, "_prec_set", s)
    return s


def solve_heuristic(problem: RoutingProblem, *, time_limit: float = 10.0, seed: int = 0,
                    max_rounds: int | None = None, gtsp_method="auto",
                    bound: str = "lp", params: RoutingLPParams = RoutingLPParams()
                    ) -> SolveResult:
    """Local search over assignments with solve_gtsp inside (``params``: the LP bound's
    RoutingLPParams).

    Greedy insertion start; then relocate / swap tasks between the longest route and the others
    (cheapest-insertion evaluation), re-optimizing the changed routes with solve_gtsp; random
    relocations (iterated local search) when stuck. Bound = _simple_bound (R||Cmax bound on
    process + cheapest entering arc), and with bound="lp" (default) also the LP bounds of
    robocell.balancing.routing_lp (the LP with subtour cuts and R||Cmax on its additive route
    bounds), computed first within a quarter of the time limit; not proven optimal unless the
    bound meets the objective.

    Stops at `time_limit` or after `max_rounds` local-search rounds. With max_rounds and a
    deterministic `gtsp_method` (e.g. one with an iteration budget) the result depends only on the
    seed as long as the time limit does not cut it first (then `limit` is "time")."""
    t0 = time.perf_counter()
    if bound not in ("lp", "simple"):
        raise ValueError(f"unknown bound {bound!r}; choose lp or simple")
    lp_lb = _lp_bounds(problem, 0.25 * time_limit, seed, params) if bound == "lp" else None
    deadline = t0 + 0.95 * time_limit
    p = problem
    R, n = p.num_robots, p.num_tasks
    rng = np.random.default_rng(seed)
    oracle = _RouteOracle(p, metric=False, method=gtsp_method,
                          time_limit=0.2 if gtsp_method == "auto" else time_limit, seed=seed)
    proc = p.process_time
    # greedy insertion, largest minimal process time first
    order = sorted(range(n), key=lambda i: -min(proc[i, r] + 0 for r in range(R) if p.allowed(i, r)))
    if p.precedences:
        order = _topo(n, p.precedences, order)
    routes = [[] for _ in range(R)]
    loads = [p.route_load(r, []) for r in range(R)]
    for i in order:
        best = None
        for r in range(R):
            d, pos, v = _insertion(p, r, routes[r], i, p.cost[r])
            if pos < 0:
                continue
            new = loads[r] + d + proc[i, r]
            key = (max(new, max(loads)), new)
            if best is None or key < best[0]:
                best = (key, r, pos, v, new)
        if best is None:
            return _result(p, "heuristic", t0, None, None, False, None, {"error": "no insertion"})
        _, r, pos, v, new = best
        routes[r].insert(pos, [i, v])
        loads[r] = p.route_load(r, routes[r])

    def reopt(r):
        mt, route = oracle.route(r, frozenset(t for t, _ in routes[r]))
        if route is not None and mt + sum(proc[t, r] for t, _ in route) < loads[r] - 1e-12:
            routes[r] = [list(x) for x in route]
            loads[r] = p.route_load(r, routes[r])

    for r in range(R):
        reopt(r)
    best_routes = [list(map(list, x)) for x in routes]
    best_val = max(loads)
    it = 0
    while time.perf_counter() < deadline and (max_rounds is None or it < max_rounds):
        it += 1
        improved = _improve(p, routes, loads, reopt, deadline)
        val = max(loads)
        if val < best_val - 1e-12:
            best_val = val
            best_routes = [list(map(list, x)) for x in routes]
        if not improved:
            # perturb: move a few random tasks of the best solution to random robots
            routes = [list(map(list, x)) for x in best_routes]
            for _ in range(int(rng.integers(1, 4))):
                r = int(rng.integers(R))
                if not routes[r]:
                    continue
                k = int(rng.integers(len(routes[r])))
                t, _ = routes[r].pop(k)
                cands = [q for q in range(R) if p.allowed(t, q)]
                q = int(cands[int(rng.integers(len(cands)))])
                d, pos, v = _insertion(p, q, routes[q], t, p.cost[q])
                if pos < 0:
                    routes[r].insert(k, [t, _])
                    continue
                routes[q].insert(pos, [t, v])
            loads = [p.route_load(r, routes[r]) for r in range(R)]
        if n == 0:
            break
    cut = time.perf_counter() >= deadline
    lb = _simple_bound(p, time_limit=min(1.0, 0.05 * time_limit))
    stats = {"iterations": it, "gtsp_calls": oracle.calls, "simple_bound": lb}
    if lp_lb is not None:
        stats["lp_bounds"] = lp_lb
        lb = max([lb] + [b for b in lp_lb.values() if b is not None])
    return _result(p, "heuristic", t0, best_routes, lb, False, Limit.TIME if cut else Limit.WORK,
                   stats)


def _lp_bounds(problem: RoutingProblem, time_limit: float, seed: int,
               params: RoutingLPParams = RoutingLPParams()) -> dict:
    """The LP bound and the R||Cmax bound on its additive route bounds (routing_lp), within
    about `time_limit` s (both hold wherever their time limit stops them)."""
    from robocell.balancing.routing_lp import additive_rcmax_bound, routing_lp
    t0 = time.perf_counter()
    if problem.num_tasks == 0:
        return {}
    lp = routing_lp(problem, time_limit=max(0.1, 0.7 * time_limit), params=params)
    rest = time_limit - (time.perf_counter() - t0)
    add = None
    if lp.bound is not None and rest > 0.05:
        add, _ = additive_rcmax_bound(problem, lp, time_limit=rest, seed=seed, beat=lp.bound)
    return {"lp": lp.bound, "lp_rcmax": add}


def _topo(n, precs, order):
    """Stable topological order of `order` under precedences."""
    indeg = [0] * n
    succ = [[] for _ in range(n)]
    for a, b in precs:
        succ[a].append(b)
        indeg[b] += 1
    rank = {t: k for k, t in enumerate(order)}
    ready = sorted([t for t in range(n) if indeg[t] == 0], key=rank.get)
    out = []
    while ready:
        t = ready.pop(0)
        out.append(t)
        for b in succ[t]:
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
                ready.sort(key=rank.get)
    if len(out) != n:
        raise StationError("precedences form a cycle", key="precedences", fix="remove one precedence")
    return out


def _removal(p, r, route, k):
    """Motion time saved by removing position k of robot r's route."""
    s = p.start_node[r]
    c = p.cost[r]
    seq = [s] + [v for _, v in route]
    a, v = seq[k], seq[k + 1]
    if k + 1 < len(seq) - 1:
        b = seq[k + 2]
        return c[a, v] + c[v, b] - c[a, b]
    if p.closed:
        return c[a, v] + c[v, s] - (c[a, s] if len(route) > 1 else 0.0)
    return c[a, v]


def _improve(p, routes, loads, reopt, deadline) -> bool:
    """One round of relocate/swap moves out of the longest route; True if something improved."""
    R = p.num_robots
    proc = p.process_time
    any_imp = False
    while time.perf_counter() < deadline:
        k = int(np.argmax(loads))
        cmax = loads[k]
        best = None
        for pos, (t, v) in enumerate(routes[k]):
            save = _removal(p, k, routes[k], pos) + proc[t, k]
            newk = cmax - save
            rest = routes[k][:pos] + routes[k][pos + 1:]
            for q in range(R):
                if q == k or not p.allowed(t, q):
                    continue
                d, ipos, nv = _insertion(p, q, routes[q], t, p.cost[q])
                if ipos < 0:
                    continue
                newq = loads[q] + d + proc[t, q]
                val = max(newk, newq)
                if val < cmax - 1e-9 and (best is None or val < best[0]):
                    best = (val, "move", pos, q, ipos, nv, None)
            # swap with a task of another robot
            for q in range(R):
                if q == k:
                    continue
                for pos2, (t2, v2) in enumerate(routes[q]):
                    if not (p.allowed(t, q) and p.allowed(t2, k)):
                        continue
                    rq = routes[q][:pos2] + routes[q][pos2 + 1:]
                    lq = loads[q] - _removal(p, q, routes[q], pos2) - proc[t2, q]
                    d1, i1, n1 = _insertion(p, k, rest, t2, p.cost[k])
                    if i1 < 0 or max(newk + d1 + proc[t2, k], lq) >= cmax - 1e-9:
                        continue
                    d2, i2, n2 = _insertion(p, q, rq, t, p.cost[q])
                    if i2 < 0:
                        continue
                    val = max(newk + d1 + proc[t2, k], lq + d2 + proc[t, q])
                    if val < cmax - 1e-9 and (best is None or val < best[0]):
                        best = (val, "swap", pos, q, (pos2, i1, n1, i2, n2), None, None)
        if best is None:
            return any_imp
        _, kind, pos, q, a, b, _ = best
        t, _v = routes[k].pop(pos)
        if kind == "move":
            routes[q].insert(a, [t, b])
        else:
            pos2, i1, n1, i2, n2 = a
            t2, _ = routes[q].pop(pos2)
            routes[k].insert(i1, [t2, n1])
            routes[q].insert(i2, [t, n2])
        loads[k] = p.route_load(k, routes[k])
        loads[q] = p.route_load(q, routes[q])
        reopt(k)
        reopt(q)
        any_imp = True
    return any_imp


# ----------------------------------------------------------------------------------- Paper E B&B
def solve_bnb(problem: RoutingProblem, *, time_limit: float = 10.0, seed: int = 0,
              upper=None) -> SolveResult:
    """Paper E branch and bound: one task per level, one child per allowed robot.

    Node bound = max(max_r [optimal route time of r's assigned tasks on the metric closure of its
    motion times (solve_gtsp, Held-Karp) + their process times],
    (sum of those + sum over unassigned tasks of the smallest process time) / num_robots).
    Leaves are evaluated with the true motion times (Held-Karp again). Exhausting the tree proves
    optimality. Start incumbent: the local-search heuristic (short run)."""
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    p = problem
    R, n = p.num_robots, p.num_tasks
    if upper is None:
        upper = solve_heuristic(p, time_limit=min(1.0, 0.1 * time_limit, 0.05 + 0.005 * n * R), seed=seed)
    best_val = upper.objective if upper.objective is not None else math.inf
    best_routes = [upper.solution["routes"][nm] for nm in p.robots] if upper.objective is not None else None
    bound_or = _RouteOracle(p, metric=True)
    exact_or = _RouteOracle(p, metric=False)
    proc = p.process_time
    pmin = np.array([min(proc[i, r] for r in range(R) if p.allowed(i, r)) for i in range(n)])
    # branching order: tasks with few allowed robots and large process time first
    order = sorted(range(n), key=lambda i: (sum(p.allowed(i, r) for r in range(R)), -pmin[i]))
    rest_after = np.concatenate([np.cumsum(pmin[order][::-1])[::-1], [0.0]])
    nodes = 0
    timed_out = False
    sets = [frozenset() for _ in range(R)]
    loads = [0.0] * R
    root_lb = _simple_bound(p, time_limit=min(0.5, 0.05 * time_limit))

    def rload(r, s):
        mt, route = bound_or.route(r, s)
        return mt + sum(proc[t, r] for t in s)

    def dfs(level):
        nonlocal best_val, best_routes, nodes, timed_out
        nodes += 1
        if nodes % 256 == 0 and time.perf_counter() > deadline:
            timed_out = True
            return
        if level == n:
            routes, val = [], 0.0
            for r in range(R):
                mt, route = exact_or.route(r, sets[r])
                if route is None:
                    return
                routes.append(route)
                val = max(val, mt + sum(proc[t, r] for t in sets[r]))
            if val < best_val - 1e-12:
                best_val, best_routes = val, routes
            return
        t = order[level]
        kids = []
        for r in range(R):
            if not p.allowed(t, r):
                continue
            s = sets[r] | {t}
            lr = rload(r, s)
            if not math.isfinite(lr):
                continue
            mx = max(lr, max(loads[q] for q in range(R) if q != r) if R > 1 else 0.0)
            avg = (sum(loads) - loads[r] + lr + rest_after[level + 1]) / R
            lb = max(mx, avg)
            if lb < best_val - 1e-9 * max(1.0, best_val):
                kids.append((lb, lr, r, s))
            # symmetric empty robots are not merged: robots are heterogeneous
        kids.sort(key=lambda x: (x[0], x[1]))
        for lb, lr, r, s in kids:
            if lb >= best_val - 1e-9 * max(1.0, best_val):
                break
            old_s, old_l = sets[r], loads[r]
            sets[r], loads[r] = s, lr
            dfs(level + 1)
            sets[r], loads[r] = old_s, old_l
            if timed_out:
                return

    dfs(0)
    stats = {"nodes": nodes, "gtsp_calls": bound_or.calls + exact_or.calls}
    exact = bound_or.exact and exact_or.exact
    if best_routes is None:
        return _result(p, "bnb", t0, None, root_lb, False, "time" if timed_out else None, stats)
    proven = not timed_out and exact
    return _result(p, "bnb", t0, best_routes, root_lb, proven, "time", stats)


# ----------------------------------------------------------------------------------- OR-Tools
def solve_ortools(problem: RoutingProblem, *, time_limit: float = 10.0, seed: int = 0) -> SolveResult:
    """Reference backend: OR-Tools routing. One node per (task, robot, alternative), allowed only
    for that robot; one disjunction per task; per-vehicle transit (motion + process time, scaled
    to integer ms); global span cost on the time dimension (= makespan); guided local search with
    the swap-active operators. First solution: PARALLEL_CHEAPEST_INSERTION up to 80 task nodes,
    LOCAL_CHEAPEST_COST_INSERTION above (parallel insertion left most robots idle on large
    instances; the cost-based one was worse on small ones in our tests). Precedences are not
    modelled (ValueError). OR-Tools gives no lower bound."""
    nodes = sum(len(a) for row in problem.alternatives for a in row)
    strat = "PARALLEL_CHEAPEST_INSERTION" if nodes <= 80 else "LOCAL_CHEAPEST_COST_INSERTION"
    return _ortools_run(problem, time_limit=time_limit, strategy=strat)


def _ortools_run(problem: RoutingProblem, *, time_limit: float, strategy: str) -> SolveResult:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    t0 = time.perf_counter()
    p = problem
    if p.precedences:
        raise ValueError("the ortools backend does not model precedences; use 'heuristic' or 'bnb'")
    R = p.num_robots
    scale = 1000.0
    # node 0..R-1: starts; R..2R-1: ends; then task nodes
    info = []  # (task, robot, node)
    for i in range(p.num_tasks):
        for r in range(R):
            for v in p.alternatives[i][r]:
                info.append((i, r, v))
    N = 2 * R + len(info)
    starts, ends = list(range(R)), list(range(R, 2 * R))
    manager = pywrapcp.RoutingIndexManager(N, R, starts, ends)
    routing = pywrapcp.RoutingModel(manager)
    big = 10 ** 9

    def make_cb(r):
        c = p.cost[r]
        s = p.start_node[r]

        def where(node):
            if node < R:
                return ("s", node)
            if node < 2 * R:
                return ("e", node - R)
            return ("t",) + info[node - 2 * R]

        table = [where(k) for k in range(N)]

        def cb(fi, ti):
            a = table[manager.IndexToNode(fi)]
            b = table[manager.IndexToNode(ti)]
            if a[0] == "t":
                if a[2] != r:
                    return big
                va, pa = a[3], p.process_time[a[1], r]
            elif a[0] == "s":
                if a[1] != r:
                    return big
                va, pa = s, 0.0
            else:
                return 0
            if b[0] == "t":
                if b[2] != r:
                    return big
                return int(round((c[va, b[3]] + pa) * scale))
            if b[0] == "e":
                if b[1] != r:
                    return big
                return int(round(((c[va, s] if p.closed and a[0] == "t" else 0.0) + pa) * scale))
            return big
        return cb

    cbs = [routing.RegisterTransitCallback(make_cb(r)) for r in range(R)]
    for r in range(R):
        routing.SetArcCostEvaluatorOfVehicle(cbs[r], r)
    routing.AddDimensionWithVehicleTransits(cbs, 0, big, True, "time")
    dim = routing.GetDimensionOrDie("time")
    dim.SetGlobalSpanCostCoefficient(100)
    by_task = {}
    for k, (i, r, v) in enumerate(info):
        idx = manager.NodeToIndex(2 * R + k)
        routing.VehicleVar(idx).SetValues([-1, r])
        by_task.setdefault(i, []).append(idx)
    for i, idxs in by_task.items():
        routing.AddDisjunction(idxs, 10 ** 12, 1)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, strategy)
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    # task nodes are robot-specific: moving a task between robots = swapping active nodes
    from ortools.util import optional_boolean_pb2 as ob
    ops = params.local_search_operators
    ops.use_extended_swap_active = ob.BOOL_TRUE
    ops.use_relocate_and_make_active = ob.BOOL_TRUE
    params.time_limit.FromMilliseconds(int(max(time_limit, 0.05) * 1000))
    sol = routing.SolveWithParameters(params)
    stats = {"first_solution": strategy}
    if sol is None:
        return _result(p, "ortools", t0, None, None, False, "time", stats)
    routes = []
    for r in range(R):
        idx = routing.Start(r)
        route = []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if node >= 2 * R:
                i, rr, v = info[node - 2 * R]
                route.append([i, v])
            idx = sol.Value(routing.NextVar(idx))
        routes.append(route)
    if sum(len(x) for x in routes) != p.num_tasks:
        return _result(p, "ortools", t0, None, None, False, "time", {"error": "tasks dropped"})
    return _result(p, "ortools", t0, routes, None, False, "time", stats)


METHODS = {"bnb": solve_bnb, "heuristic": solve_heuristic, "ortools": solve_ortools}


def bnb_practical(problem: RoutingProblem) -> bool:
    """Whether the exact branch and bound is the method of choice ("auto"): up to 4 robots x 12
    tasks it proves optimality in seconds."""
    return problem.num_robots <= 4 and problem.num_tasks <= 12


def solve_routing(problem: RoutingProblem, *, method="auto", time_limit: float = 10.0,
                  seed: int = 0, params=None, **options) -> SolveResult:
    """Solve the min-max heterogeneous GVRP.

    method: "auto" (bnb up to 4 robots x 12 tasks, else heuristic), "bnb" (Paper E branch and
    bound, exact when it finishes), "heuristic" (local search with solve_gtsp inside), "ortools"
    (OR-Tools routing reference), or a callable. Objective = makespan (s); bound = proven lower
    bound (s) when there is one. `options` go to the method (e.g. max_rounds for heuristic).
    params: RoutingLPParams for the heuristic's LP bound (the other methods have no tuning
    parameters), alone or in a tuple."""
    lp_params = pick(params, RoutingLPParams)      # StationError unless Params objects
    if method == "auto":
        method = "bnb" if bnb_practical(problem) else "heuristic"
    name, fn = resolve_method(method, METHODS, "routing")
    if fn is solve_heuristic:
        options = {"params": lp_params, **options}
    res = fn(problem, time_limit=time_limit, seed=seed, **options)
    return res


def random_station_routing(num_robots: int, num_tasks: int, *, seed: int = 0, alt_max: int = 2,
                           allowed_frac: float = 0.7, closed: bool = True) -> RoutingProblem:
    """Station-like random instance: robots at positions around a car body, tasks = weld points in
    a box; each robot reaches tasks near its side (about `allowed_frac` of them) with 1..alt_max
    configurations; motion time = Euclidean distance / speed with a per-configuration offset
    (different joint configurations of the same point), process time 0.5..1.5 s."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-2, -0.8, 0.5], [2, 0.8, 1.5], size=(num_tasks, 3))
    ang = np.linspace(0, 2 * np.pi, num_robots, endpoint=False)
    bases = np.stack([2.5 * np.cos(ang), 1.5 * np.sin(ang), np.zeros(num_robots)], axis=1)
    costs, starts, alts = [], [], [[[] for _ in range(num_robots)] for _ in range(num_tasks)]
    proc = rng.uniform(0.5, 1.5, size=(num_tasks, num_robots))
    for r in range(num_robots):
        d = np.linalg.norm(pts - bases[r], axis=1)
        allowed = d <= np.quantile(d, allowed_frac)
        nodes = [bases[r] + np.array([0.0, 0.0, 1.2])]
        offs = [0.0]
        for i in range(num_tasks):
            if not allowed[i]:
                continue
            for _ in range(int(rng.integers(1, alt_max + 1))):
                alts[i][r].append(len(nodes))
                nodes.append(pts[i])
                offs.append(float(rng.uniform(0.0, 0.3)))
        X = np.array(nodes)
        speed = rng.uniform(0.8, 1.2)
        D = np.linalg.norm(X[:, None] - X[None], axis=2) / speed
        o = np.array(offs)
        C = D + 0.2 + np.abs(o[:, None] - o[None])  # config change costs, keeps triangle inequality
        np.fill_diagonal(C, 0.0)
        costs.append(C)
        starts.append(0)
    for i in range(num_tasks):  # every task needs some robot: give it to the nearest one
        if not any(alts[i]):
            r = int(np.argmin(np.linalg.norm(bases - pts[i], axis=1)))
            # add the point as an extra node of robot r (motion time = from home + 1 s)
            X_old = costs[r]
            k = len(X_old)
            C = np.zeros((k + 1, k + 1))
            C[:k, :k] = X_old
            C[k, :k] = C[:k, k] = X_old[0] + 1.0
            costs[r] = C
            alts[i][r].append(k)
    return RoutingProblem([f"R{r + 1}" for r in range(num_robots)], starts, costs, alts, proc,
                          [], closed, [f"T{i:02d}" for i in range(num_tasks)],
                          f"station_r{num_robots}_t{num_tasks}_s{seed}")
