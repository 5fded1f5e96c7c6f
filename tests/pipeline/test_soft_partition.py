"""Soft partitioning conflicts (thesis model 3.3 with conflicts made soft): the MILP keeps the
most conflicts under the load cap, and then the smallest makespan, checked against enumerating
every assignment on small random instances."""
import itertools

import numpy as np
import pytest

from robocell.pipeline.balance import soft_partition


def _brute(times, soft, hard, cap):
    n, R = times.shape
    best = None
    for assign in itertools.product(range(R), repeat=n):
        if any(not np.isfinite(times[i, r]) for i, r in enumerate(assign)):
            continue
        loads = np.zeros(R)
        for i, r in enumerate(assign):
            loads[r] += times[i, r]
        if loads.max() > cap + 1e-9:
            continue
        if any(assign[i] == r and assign[j] == s for i, r, j, s in hard):
            continue
        broken = sum(1 for i, r, j, s in soft if assign[i] == r and assign[j] == s)
        key = (broken, loads.max())
        if best is None or key < best:
            best = key
    return best


@pytest.mark.parametrize("seed", range(12))
def test_soft_partition_matches_enumeration(seed):
    rng = np.random.default_rng(seed)
    n, R = 6 + seed % 2, 2 + seed % 3
    times = rng.integers(1, 20, size=(n, R)).astype(float)
    times[rng.random((n, R)) < 0.2] = np.inf
    times[np.arange(n), rng.integers(0, R, n)] = rng.integers(1, 20, n)   # every task has a robot
    opts = [(i, r) for i in range(n) for r in range(R) if np.isfinite(times[i, r])]
    soft = []
    for _ in range(3 * n):
        (i, r), (j, s) = (opts[k] for k in rng.choice(len(opts), 2, replace=False))
        if i != j and r != s:
            soft.append((i, r, j, s))
    hard = soft[:2] if seed % 4 == 0 else []
    soft = soft[2:] if hard else soft
    total = np.where(np.isfinite(times), times, 0).max(axis=1).sum()
    cap = float(np.floor(total / R * (1.0 + 0.3 * (seed % 3))))
    want = _brute(times, soft, hard, cap)
    machine, kept = soft_partition(times, soft, hard, cap, seed=0)
    if want is None:
        assert machine is None
        return
    assert machine is not None
    # the solution is checked on its own: allowed robots, load cap, hard conflicts, the counts
    loads = np.zeros(R)
    for i, r in enumerate(machine):
        assert np.isfinite(times[i, r])
        loads[r] += times[i, r]
    assert loads.max() <= cap + 1e-9
    assert not any(machine[i] == r and machine[j] == s for i, r, j, s in hard)
    broken = sum(1 for i, r, j, s in soft if machine[i] == r and machine[j] == s)
    assert (broken, loads.max()) == want
    assert kept == len(soft) - broken
