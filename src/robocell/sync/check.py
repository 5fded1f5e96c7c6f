"""Independent checks of synchronization plans (shares no code with the covering solvers).

:func:`check_sync` rebuilds the precedence graph from scratch, with plain breadth-first search,
and reports every zone whose order is not implied, every point the schedule does not satisfy
and any cycle.  :func:`sync_cycle_time` recomputes the delayed execution by fixed-point
relaxation instead of a topological sweep.
"""
from __future__ import annotations

from collections import deque

from robocell.sync.problem import TIME_TOL, normalize


def _points(points):
    out = []
    for p in getattr(points, "points", points):
        if isinstance(p, dict):
            out.append((p["set_by"], p["after_segment"], p["waited_by"], p["before_segment"]))
        elif hasattr(p, "set_by"):
            out.append((p.set_by, p.after_segment, p.waited_by, p.before_segment))
        else:
            out.append(tuple(p))
    return out


def check_sync(durations, zones, orders, starts, points) -> list[str]:
    """Violations of a synchronization plan (empty list = valid).

    ``points``: a SyncPlan, plan.json ``sync_points`` dicts or ``(set_by, after_segment,
    waited_by, before_segment)`` tuples.  Checks: each point refers to existing segments; the
    schedule satisfies it (signal set no later than the wait ends); the graph is acyclic; every
    zone order is implied by a path end(first, last) -> start(second, first).
    """
    inp = normalize(durations, zones, orders, starts)
    names = inp.names
    out = []
    adj: dict = {}

    def add(u, v):
        adj.setdefault(u, []).append(v)

    for r, d in enumerate(inp.durations):
        for k in range(d.size):
            add(("s", r, k), ("e", r, k))
            if k + 1 < d.size:
                add(("e", r, k), ("s", r, k + 1))
    for n, (a, i, b, j) in enumerate(_points(points)):
        try:
            ia, ib = inp.index(a), inp.index(b)
        except ValueError:
            out.append(f"sync point {n}: unknown robot {a!r} or {b!r}")
            continue
        if not (0 <= i < inp.durations[ia].size and 0 <= j < inp.durations[ib].size):
            out.append(f"sync point {n}: segment out of range ({a} {i}, {b} {j})")
            continue
        end_a = inp.starts[ia][i] + inp.durations[ia][i]
        if end_a > inp.starts[ib][j] + TIME_TOL:
            out.append(f"sync point {n}: {a} sets it at {end_a:.6g} s after segment {i}, but {b} "
                       f"starts segment {j} at {inp.starts[ib][j]:.6g} s in the schedule")
        add(("e", ia, i), ("s", ib, j))

    # cycle detection (iterative DFS colouring)
    color: dict = {}
    for root in list(adj):
        if color.get(root):
            continue
        stack = [(root, iter(adj.get(root, [])))]
        color[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                color[node] = 2
                stack.pop()
            elif color.get(nxt) == 1:
                out.append(f"the synchronization makes a cycle through {nxt} (deadlock)")
                stack = []
                break
            elif not color.get(nxt):
                color[nxt] = 1
                stack.append((nxt, iter(adj.get(nxt, []))))

    for z, (a, af, al, b, bf, bl) in enumerate(inp.zones):
        p, pl, q, qf = (a, al, b, bf) if inp.first[z] == a else (b, bl, a, af)
        src, dst = ("e", p, pl), ("s", q, qf)
        seen = {src}
        queue = deque([src])
        while queue and dst not in seen:
            u = queue.popleft()
            for v in adj.get(u, []):
                if v not in seen:
                    seen.add(v)
                    queue.append(v)
        if dst not in seen:
            out.append(f"zone {z}: no chain of signals makes {names[q]} wait before segment {qf} "
                       f"until {names[p]} has finished segment {pl}")
    return out


def sync_cycle_time(durations, points, *, stop_time=0.0, comm_time=0.0, names=None):
    """Start times and cycle time of synchronized programs, by Bellman-Ford-like relaxation.

    ``durations``: as accepted by :func:`robocell.sync.problem.normalize`.  Returns ``(starts
    per robot as lists, cycle time)``; RuntimeError when the waits never settle (cycle).
    """
    inp = normalize(durations, [])
    pts = [(inp.index(a), i, inp.index(b), j) for a, i, b, j in _points(points)]
    waits: dict = {}
    for a, i, b, j in pts:
        waits.setdefault((b, j), []).append((a, i))
    st = [[0.0] * d.size for d in inp.durations]
    total = sum(d.size for d in inp.durations)
    for _ in range(total + 2):
        changed = False
        for r, d in enumerate(inp.durations):
            for k in range(d.size):
                t = st[r][k - 1] + d[k - 1] if k > 0 else 0.0
                w = waits.get((r, k), [])
                if w:
                    t += (stop_time if k > 0 else 0.0) + comm_time * len(w)
                    for a, i in w:
                        t = max(t, st[a][i] + inp.durations[a][i] + comm_time)
                if t > st[r][k] + 1e-12:
                    st[r][k] = t
                    changed = True
        if not changed:
            cycle = max((st[r][-1] + d[-1] for r, d in enumerate(inp.durations) if d.size),
                        default=0.0)
            return st, float(cycle)
    raise RuntimeError("waits never settle: the synchronization has a cycle")
