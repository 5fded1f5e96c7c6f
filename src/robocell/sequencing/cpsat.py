"""Exact GTSP (with precedences) on CP-SAT: AddCircuit with optional nodes.

Model: one literal per arc between nodes of different clusters; a self-loop literal per node marks
it as skipped (AddCircuit semantics); exactly one visited node per cluster. An open path adds a
dummy depot node with zero-cost arcs (dummy -> nodes of the start cluster, any node -> dummy).
Precedences use an integer position per cluster: an arc u -> v (v not in the start cluster) forces
pos[cl(v)] = pos[cl(u)] + 1, and pos[a] < pos[b] for every precedence.

Costs must be integers for CP-SAT: integral matrices are used as they are; others are scaled by
``scale`` and rounded *down*, so the CP-SAT bound divided by ``scale`` is a valid lower bound on the
true optimum. The returned objective is always recomputed in float on the original matrix.
"""
from __future__ import annotations

import math

import numpy as np

from robocell.sequencing.problem import GTSPProblem


def _scaled(cost: np.ndarray):
    off = cost[~np.eye(len(cost), dtype=bool)]
    if np.all(off == np.round(off)) and np.abs(off).max(initial=0) < 2**40:
        return cost.astype(np.int64), 1.0
    mx = float(np.abs(off).max(initial=1.0)) or 1.0
    scale = min(1e6, 1e9 / mx)
    return np.floor(cost * scale).astype(np.int64), scale


def solve_cpsat(problem: GTSPProblem, *, time_limit: float = 10.0, seed: int = 0,
                hint: list[int] | None = None, num_workers: int = 2):
    """Returns (tour | None, objective | None, bound | None, proven: bool, infeasible: bool)."""
    from ortools.sat.python import cp_model

    m, n = problem.num_clusters, problem.num_nodes
    if m == 1:
        return [problem.clusters[0][0]], 0.0, 0.0, True, False
    node_cl = problem.node_cluster()
    icost, scale = _scaled(problem.cost)
    model = cp_model.CpModel()
    start = problem.start_cluster
    arcs = []
    lit = {}
    obj = []
    for u in range(n):
        for v in range(n):
            if node_cl[u] == node_cl[v]:
                continue
            if not problem.closed and start is not None and node_cl[v] == start:
                continue          # open path: nothing enters the start cluster
            x = model.NewBoolVar("")
            lit[u, v] = x
            arcs.append((u, v, x))
            if icost[u, v]:
                obj.append(int(icost[u, v]) * x)
    visit = []
    for v in range(n):
        y = model.NewBoolVar("")        # y = node v visited
        visit.append(y)
        arcs.append((v, v, y.Not()))
    for c in problem.clusters:
        model.AddExactlyOne(visit[v] for v in c)
    if not problem.closed:
        d = n
        for v in range(n):
            if start is None or node_cl[v] == start:
                x = model.NewBoolVar("")
                arcs.append((d, v, x))
            x = model.NewBoolVar("")
            arcs.append((v, d, x))
    model.AddCircuit(arcs)
    if problem.precedences:
        pos = [model.NewIntVar(0, m - 1, "") for _ in range(m)]
        if start is not None:
            model.Add(pos[start] == 0)
        for (u, v), x in lit.items():
            if start is not None and node_cl[v] == start:
                continue
            model.Add(pos[node_cl[v]] == pos[node_cl[u]] + 1).OnlyEnforceIf(x)
        for a, b in problem.precedences:
            model.Add(pos[a] < pos[b])
        model.AddAllDifferent(pos)
    model.Minimize(sum(obj))
    if hint is not None:
        used = set()
        seq = list(hint) + ([hint[0]] if problem.closed else [])
        for a, b in zip(seq[:-1], seq[1:]):
            used.add((a, b))
        for (u, v), x in lit.items():
            model.AddHint(x, (u, v) in used)
        hv = set(hint)
        for v in range(n):
            model.AddHint(visit[v], v in hv)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.random_seed = int(seed)
    solver.parameters.num_workers = int(num_workers)
    st = solver.Solve(model)
    if st == cp_model.INFEASIBLE:
        return None, None, None, True, True
    if st not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return None, None, None, False, False
    succ = {}
    for (u, v), x in lit.items():
        if solver.BooleanValue(x):
            succ[u] = v
    vis = [v for v in range(n) if solver.BooleanValue(visit[v])]
    if problem.closed:
        first = vis[0] if start is None else next(v for v in vis if node_cl[v] == start)
    else:
        preds = set(succ.values())
        first = next(v for v in vis if v not in preds)
    tour = [first]
    while len(tour) < m:
        tour.append(succ[tour[-1]])
    bound = solver.BestObjectiveBound() / scale
    if scale != 1.0:
        bound = math.floor(bound * 1e9) / 1e9
    return tour, problem.tour_cost(tour), bound, st == cp_model.OPTIMAL, False
