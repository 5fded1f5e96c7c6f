"""Execution times of synchronized programs: the event graph with the delay model.

Delay model (thesis 2.3.1, Paper C): a robot that passes a synchronization point (a wait
instruction) loses ``stop_time`` (it must stop exactly at the via-point instead of flying by;
not counted before its first segment, where it stands still anyway) plus ``comm_time`` per
signal it asks the PLC for.  A signal reaches the waiting robot ``comm_time`` after the setting
robot has finished its segment.  So for every segment ``(r, k)`` with ``w`` waits before it::

    start(r, k) = max(end(r, k-1) + [w > 0] * (stop_time * [k > 0] + w * comm_time),
                      max over its waits (end(a, i) + comm_time))

and the cycle time is the latest end of a last segment.  With ``stop_time = comm_time = 0`` this
is the earliest (as soon as possible) execution of the precedence graph.
"""
from __future__ import annotations

import numpy as np


def topological_segments(sizes, arcs):
    """Segments ``(r, k)`` in an order where every predecessor comes first (Kahn).

    ``arcs``: ``(a, i, b, j)`` = end(a, i) before start(b, j).  RuntimeError on a cycle.
    """
    indeg = {}
    succ = {}
    for r, m in enumerate(sizes):
        for k in range(m):
            indeg[(r, k)] = 1 if k > 0 else 0
            if k + 1 < m:
                succ.setdefault((r, k), []).append((r, k + 1))
    for a, i, b, j in arcs:
        succ.setdefault((a, i), []).append((b, j))
        indeg[(b, j)] += 1
    stack = sorted((n for n, d in indeg.items() if d == 0), reverse=True)
    order = []
    while stack:
        n = stack.pop()
        order.append(n)
        for m in succ.get(n, []):
            indeg[m] -= 1
            if indeg[m] == 0:
                stack.append(m)
    if len(order) != len(indeg):
        raise RuntimeError("the precedence arcs form a cycle (deadlock)")
    return order


class EventGraph:
    """Precomputed event graph of programs with waits; evaluates start times for many duration
    draws at once (vectorized over runs)."""

    def __init__(self, sizes, arcs, *, stop_time=0.0, comm_time=0.0):
        self.sizes = list(sizes)
        self.arcs = [tuple(int(x) for x in a) for a in arcs]
        self.order = topological_segments(self.sizes, self.arcs)
        self.offsets = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int)
        incoming: dict = {}
        for a, i, b, j in self.arcs:
            incoming.setdefault((b, j), []).append(int(self.offsets[a] + i))
        self.incoming = incoming
        self.delay = {}
        for (r, k), src in incoming.items():
            self.delay[(r, k)] = (stop_time if k > 0 else 0.0) + comm_time * len(src)
        self.comm_time = float(comm_time)

    def starts(self, durations: np.ndarray) -> np.ndarray:
        """``durations``: (num_segments,) or (num_segments, runs) in the flat order of robots and
        segments.  Returns start times of the same shape."""
        d = np.asarray(durations, dtype=float)
        st = np.zeros_like(d)
        en = np.zeros_like(d)
        off = self.offsets
        for r, k in self.order:
            g = off[r] + k
            t = en[g - 1] if k > 0 else np.zeros_like(d[g])
            src = self.incoming.get((r, k))
            if src is not None:
                t = t + self.delay[(r, k)]
                for s in src:
                    t = np.maximum(t, en[s] + self.comm_time)
            st[g] = t
            en[g] = t + d[g]
        return st

    def cycle_time(self, durations) -> np.ndarray | float:
        d = np.asarray(durations, dtype=float)
        st = self.starts(d)
        en = st + d
        last = [self.offsets[r + 1] - 1 for r in range(len(self.sizes)) if self.sizes[r]]
        if not last:
            return np.zeros(d.shape[1:]) if d.ndim > 1 else 0.0
        return en[last].max(axis=0)

    def split(self, flat):
        """Flat per-segment array -> list of per-robot arrays."""
        return [np.asarray(flat[self.offsets[r]:self.offsets[r + 1]]) for r in range(len(self.sizes))]
