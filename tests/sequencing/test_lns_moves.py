"""The compiled local-search moves of lns on random tours: valid tours, never a worse objective,
positions kept consistent, and a local optimum of the full-scan moves is reached (no-precedence
neighbour-list moves vs brute-force single moves)."""
import numpy as np
import pytest

from robocell.sequencing import GTSPProblem, check_tour
from robocell.sequencing import lns as L
from _seq_helpers import random_clusters


def _instance(rng, m, sym):
    sizes = rng.integers(1, 4, size=m)
    n = int(sizes.sum())
    clusters = random_clusters(rng, sizes)
    pts = rng.uniform(0, 100, (n, 2))
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    if not sym:
        cost = cost + rng.uniform(0, 30, (n, n))
    return cost, clusters


@pytest.mark.parametrize("sym", [True, False])
@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("start", [None, 0])
def test_neighbour_moves_keep_tours_valid_and_improve(sym, closed, start):
    rng = np.random.default_rng(3 + 2 * sym + closed)
    for trial in range(6):
        m = int(rng.integers(4, 40))
        cost, clusters = _instance(rng, m, sym)
        p = GTSPProblem(cost, clusters, start_cluster=start, closed=closed)
        C = np.ascontiguousarray(p.cost)
        cptr, cnodes, P, has_prec, _ = L._arrays(p)
        nbr, nbd = L._cluster_neighbours(C, cptr, cnodes, int(rng.integers(2, 12)))
        order = list(rng.permutation(m))
        if start is not None:
            order.remove(start)
            order = [start] + order
        seq_c = np.array(order, dtype=np.int64)
        seq_v = np.array([p.clusters[c][rng.integers(len(p.clusters[c]))] for c in order],
                         dtype=np.int64)
        before = p.tour_cost(seq_v)
        pos = np.empty(m, dtype=np.int64)
        for move in ("reopt", "oropt", "twoopt"):
            L._set_pos(seq_c, pos, 0, m)
            st = -1 if start is None else start
            if move == "reopt":
                L._reopt_nb(seq_c, seq_v, pos, m, C, cptr, cnodes, nbr, st, closed, 50)
            elif move == "oropt":
                L._or_opt_nb(seq_c, seq_v, pos, m, C, nbr, closed, 3, 50)
            elif sym:
                L._two_opt_nb(seq_c, seq_v, pos, m, C, nbr, nbd, closed, 50)
            tour = [int(v) for v in seq_v]
            assert check_tour(p, tour) == []
            assert list(pos[seq_c]) == list(range(m))
            after = p.tour_cost(tour)
            assert after <= before + 1e-9
            before = after


def test_full_neighbour_lists_give_a_reopt_local_optimum():
    """With K = m - 1 neighbours, re-opt ends where no single cluster move (any place, any node)
    improves: checked by brute force over every such move."""
    rng = np.random.default_rng(8)
    for closed in (True, False):
        m = 12
        cost, clusters = _instance(rng, m, False)
        p = GTSPProblem(cost, clusters, closed=closed)
        C = np.ascontiguousarray(p.cost)
        cptr, cnodes, _, _, _ = L._arrays(p)
        nbr, _ = L._cluster_neighbours(C, cptr, cnodes, m - 1)
        seq_c = np.array(rng.permutation(m), dtype=np.int64)
        seq_v = np.array([p.clusters[c][0] for c in seq_c], dtype=np.int64)
        pos = np.empty(m, dtype=np.int64)
        L._set_pos(seq_c, pos, 0, m)
        L._reopt_nb(seq_c, seq_v, pos, m, C, cptr, cnodes, nbr, -1, closed, 1000)
        tour = [int(v) for v in seq_v]
        base = p.tour_cost(tour)
        lo = 1 if closed else 0          # closed: index 0 is the anchor of the rotation
        for i in range(lo, m):
            rest = tour[:i] + tour[i + 1:]
            for g in range(lo, m):
                for v in p.clusters[int(seq_c[i])]:
                    t = rest[:g] + [v] + rest[g:]
                    assert p.tour_cost(t) >= base - 1e-7 * (1 + base)


def test_iteration_budget_gives_the_same_tour_whatever_the_time_limit():
    """solve_gtsp(iterations=N): the run depends on the seed only, not on the time limit or on how
    the driver cuts the iterations into timed batches."""
    from robocell.sequencing import solve_gtsp
    rng = np.random.default_rng(12)
    cost, clusters = _instance(rng, 45, True)
    p = GTSPProblem(cost, clusters)
    a = solve_gtsp(p, method="lns", time_limit=60, seed=3, iterations=700)
    b = solve_gtsp(p, method="lns", time_limit=600, seed=3, iterations=700)
    assert a.solution["tour"] == b.solution["tour"] and a.objective == b.objective
    assert a.stats["iterations"] == 700 and not a.limit
    assert check_tour(p, a.solution["tour"]) == []
    c = solve_gtsp(p, method="lns", time_limit=60, seed=4, iterations=700)
    assert check_tour(p, c.solution["tour"]) == []
