"""The robustness completion's concurrency relation against an independent reachability search
and against simulated executions with random durations."""
import numpy as np
import pytest

from robocell.pipeline.coordinate import _never, concurrent_pairs


def random_programs(rng, num_robots=3, max_segments=6, num_arcs=5):
    names = [f"R{k}" for k in range(num_robots)]
    sizes = [int(rng.integers(1, max_segments + 1)) for _ in names]
    arcs = []
    # arcs forward in a random global order of segments keep the graph acyclic
    order = [(r, k) for r in range(num_robots) for k in range(sizes[r])]
    rank = {n: x for x, n in enumerate(sorted(order, key=lambda n: (n[1] + rng.random(), n[0])))}
    for _ in range(num_arcs):
        a, b = rng.choice(num_robots, 2, replace=False)
        i, j = int(rng.integers(sizes[a])), int(rng.integers(sizes[b]))
        if rank[(a, i)] < rank[(b, j)]:
            arcs.append((names[a], i, names[b], j))
    return names, sizes, arcs


def forced_after(names, sizes, arcs):
    """BFS on the event graph: set of (b, j) whose start is forced after end of (a, i)."""
    idx = {n: x for x, n in enumerate(names)}
    succ = {}
    for r, m in enumerate(sizes):
        for k in range(m - 1):
            succ.setdefault((r, k), []).append((r, k + 1))
    for a, i, b, j in arcs:
        succ.setdefault((idx[a], i), []).append((idx[b], j))
    out = {}
    for r, m in enumerate(sizes):
        for k in range(m):
            seen, stack = set(), list(succ.get((r, k), []))
            while stack:
                n = stack.pop()
                if n in seen:
                    continue
                seen.add(n)
                stack.extend(succ.get(n, []))
            out[(r, k)] = seen
    return out


@pytest.mark.parametrize("seed", range(40))
def test_concurrency_matches_reachability_and_simulation(seed):
    rng = np.random.default_rng(seed)
    names, sizes, arcs = random_programs(rng)
    F = concurrent_pairs(names, sizes, arcs)
    reach = forced_after(names, sizes, arcs)
    idx = {n: x for x, n in enumerate(names)}
    # simulate as-soon-as-possible executions with random durations
    sims = []
    for _ in range(30):
        d = [rng.uniform(0.1, 2.0, m) for m in sizes]
        start = [np.zeros(m) for m in sizes]
        for _ in range(sum(sizes) + 1):   # fixed point of the longest-path recursion
            for r in range(len(names)):
                for k in range(sizes[r]):
                    s = start[r][k - 1] + d[r][k - 1] if k else 0.0
                    for a, i, b, j in arcs:
                        if idx[b] == r and j == k:
                            s = max(s, start[idx[a]][i] + d[idx[a]][i])
                    start[r][k] = s
        sims.append((start, d))
    for a in names:
        for b in names:
            if a >= b:
                continue
            for i in range(sizes[idx[a]]):
                for j in range(sizes[idx[b]]):
                    never = _never(F, names, a, i, b, j)
                    expect = (idx[b], j) in reach[(idx[a], i)] or (idx[a], i) in reach[(idx[b], j)]
                    assert never == expect
                    if never:
                        for start, d in sims:
                            s1, e1 = start[idx[a]][i], start[idx[a]][i] + d[idx[a]][i]
                            s2, e2 = start[idx[b]][j], start[idx[b]][j] + d[idx[b]][j]
                            assert e1 <= s2 + 1e-9 or e2 <= s1 + 1e-9
