"""The generalized TSP problem object shared by every sequencing solver.

Conventions
-----------
* ``cost[i, j]`` is the cost (e.g. motion time in s, or a TSPLIB integer distance) of going from
  node ``i`` to node ``j``; it may be asymmetric. The diagonal is never used.
* ``clusters`` partition the node indices ``0..n-1``; a tour visits exactly one node per cluster.
  TSP/ATSP is the special case of singleton clusters.
* ``precedences`` are pairs ``(a, b)`` of *cluster* indices: cluster ``a`` is visited before
  cluster ``b`` along the tour, counted from its first element.
* ``start_cluster`` fixes the first cluster of the tour (e.g. a robot's home configuration).
* ``closed=True``: a cycle, the objective includes the arc from the last node back to the first;
  ``closed=False``: an open path, no return arc.
* A tour is the list of node indices, one per cluster, in visiting order (starting with a node of
  ``start_cluster`` when it is given).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robocell.errors import StationError


@dataclass(frozen=True, eq=False)
class GTSPProblem:
    """Immutable GTSP/ATSP/SOP instance (see the module docstring for the conventions)."""

    cost: np.ndarray
    clusters: list[list[int]]
    precedences: list[tuple[int, int]] = field(default_factory=list)
    start_cluster: int | None = None
    closed: bool = True
    name: str = ""

    def __post_init__(self):
        cost = np.array(self.cost, dtype=np.float64)
        if cost.ndim != 2 or cost.shape[0] != cost.shape[1] or cost.shape[0] == 0:
            raise StationError("cost must be a non-empty square matrix", key="cost",
                               value=getattr(cost, "shape", None),
                               fix="pass an (n, n) array of arc costs")
        if not np.all(np.isfinite(cost[~np.eye(len(cost), dtype=bool)])):
            raise StationError("cost contains NaN or infinite entries off the diagonal", key="cost",
                               fix="use a large finite value for forbidden arcs")
        n = cost.shape[0]
        clusters = [sorted(int(v) for v in c) for c in self.clusters]
        seen = np.zeros(n, dtype=np.int64)
        for k, c in enumerate(clusters):
            if not c:
                raise StationError("empty cluster", key=f"clusters[{k}]",
                                   fix="every cluster needs at least one node")
            for v in c:
                if not 0 <= v < n:
                    raise StationError("node index out of range", key=f"clusters[{k}]", value=v,
                                       fix=f"node indices are 0..{n - 1}")
                seen[v] += 1
        if np.any(seen != 1):
            bad = int(np.flatnonzero(seen != 1)[0])
            raise StationError("clusters must partition the nodes (each node in exactly one "
                               "cluster)", key="clusters", value=f"node {bad} in {seen[bad]} clusters",
                               fix="list every node index once")
        m = len(clusters)
        precs = []
        for a, b in self.precedences:
            a, b = int(a), int(b)
            if not (0 <= a < m and 0 <= b < m) or a == b:
                raise StationError("precedence must name two different clusters", key="precedences",
                                   value=(a, b), fix=f"cluster indices are 0..{m - 1}")
            precs.append((a, b))
        start = self.start_cluster
        if start is not None:
            start = int(start)
            if not 0 <= start < m:
                raise StationError("start_cluster out of range", key="start_cluster", value=start,
                                   fix=f"cluster indices are 0..{m - 1}")
        if precs and self.closed and start is None:
            raise StationError("precedences on a closed tour need a start_cluster (the order is "
                               "counted from the start)", key="start_cluster", value=None,
                               fix="give start_cluster, or closed=False")
        cost.setflags(write=False)
        object.__setattr__(self, "cost", cost)
        object.__setattr__(self, "clusters", clusters)
        object.__setattr__(self, "precedences", sorted(set(precs)))
        object.__setattr__(self, "start_cluster", start)
        object.__setattr__(self, "closed", bool(self.closed))

    @property
    def num_nodes(self) -> int:
        return self.cost.shape[0]

    @property
    def num_clusters(self) -> int:
        return len(self.clusters)

    def node_cluster(self) -> np.ndarray:
        """(n,) int array: cluster index of each node."""
        out = np.empty(self.num_nodes, dtype=np.int64)
        for k, c in enumerate(self.clusters):
            out[c] = k
        return out

    def is_symmetric(self) -> bool:
        return bool(np.array_equal(self.cost, self.cost.T))

    def precedence_closure(self) -> np.ndarray | None:
        """(m, m) bool matrix ``P[a, b]`` = cluster a must come before b (transitive closure).

        None when there are no precedences. Raises StationError on a precedence cycle.
        """
        if not self.precedences:
            return None
        m = self.num_clusters
        P = np.zeros((m, m), dtype=bool)
        for a, b in self.precedences:
            P[a, b] = True
        # Warshall on boolean rows (vectorized per pivot)
        for k in range(m):
            rows = P[:, k]
            if rows.any():
                P[rows] |= P[k]
        if np.any(np.diag(P)):
            k = int(np.flatnonzero(np.diag(P))[0])
            raise StationError("precedences form a cycle", key="precedences",
                               value=f"cluster {k} must precede itself",
                               fix="remove one precedence of the cycle")
        return P

    def tour_cost(self, tour) -> float:
        """Objective of a tour (node indices in order), by the problem's closed/open convention."""
        t = np.asarray(tour, dtype=np.int64)
        if len(t) <= 1:
            return 0.0
        c = float(self.cost[t[:-1], t[1:]].sum())
        if self.closed:
            c += float(self.cost[t[-1], t[0]])
        return c


def check_tour(problem: GTSPProblem, tour) -> list[str]:
    """Independent validity check of a tour; returns a list of violations (empty = valid)."""
    errs = []
    node_cl = {}
    for k, c in enumerate(problem.clusters):
        for v in c:
            node_cl[v] = k
    tour = [int(v) for v in tour]
    if len(tour) != problem.num_clusters:
        errs.append(f"tour has {len(tour)} nodes, expected one per cluster ({problem.num_clusters})")
    pos = {}
    for i, v in enumerate(tour):
        if v not in node_cl:
            errs.append(f"node {v} does not exist")
            continue
        k = node_cl[v]
        if k in pos:
            errs.append(f"cluster {k} visited twice")
        pos[k] = i
    for k in range(problem.num_clusters):
        if k not in pos:
            errs.append(f"cluster {k} not visited")
    if problem.start_cluster is not None and tour and node_cl.get(tour[0]) != problem.start_cluster:
        errs.append(f"tour does not start in cluster {problem.start_cluster}")
    for a, b in problem.precedences:
        if a in pos and b in pos and not pos[a] < pos[b]:
            errs.append(f"precedence {a} -> {b} violated")
    return errs
