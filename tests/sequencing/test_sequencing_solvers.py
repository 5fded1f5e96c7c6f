"""Solvers vs brute force on small random instances; tours checked independently."""
import numpy as np
import pytest

from robocell.errors import StationError
from robocell.result import Status
from robocell.sequencing import GTSPProblem, check_tour, solve_gtsp, solve_sop, solve_tsp
from _seq_helpers import brute_force, random_clusters


def recompute(cost, tour, closed):
    c = sum(cost[tour[i], tour[i + 1]] for i in range(len(tour) - 1))
    return c + (cost[tour[-1], tour[0]] if closed else 0.0)


def random_instance(rng):
    m = int(rng.integers(2, 6))
    sizes = rng.integers(1, 3, size=m)
    n = int(sizes.sum())
    clusters = random_clusters(rng, sizes)
    cost = rng.uniform(0, 10, (n, n))
    if rng.random() < 0.3:
        cost = np.round(cost)
    closed = bool(rng.integers(2))
    start = int(rng.integers(m)) if rng.random() < 0.6 else None
    precs = []
    if (start is not None or not closed) and rng.random() < 0.5:
        order = rng.permutation(m)
        for _ in range(2):
            i, j = sorted(rng.choice(m, 2, replace=False))
            precs.append((int(order[i]), int(order[j])))
    return cost, clusters, precs, start, closed


@pytest.mark.parametrize("method", ["held_karp", "lns", "cpsat", "milp", "auto"])
def test_exact_and_heuristic_match_brute_force(method):
    rng = np.random.default_rng(7)
    for _ in range(25):
        cost, clusters, precs, start, closed = random_instance(rng)
        p = GTSPProblem(cost, clusters, precs, start, closed)
        opt = brute_force(cost, clusters, precs, start, closed)
        r = solve_gtsp(p, method=method, time_limit=2.0, seed=1)
        if not np.isfinite(opt):
            assert r.status == Status.INFEASIBLE
            continue
        tour = r.solution["tour"]
        assert check_tour(p, tour) == []
        assert recompute(cost, tour, closed) == pytest.approx(r.objective)
        # small instances: the heuristic must also find the optimum
        assert r.objective == pytest.approx(opt, abs=1e-9)
        if method in ("held_karp", "auto") or r.status == Status.OPTIMAL:
            assert r.status == Status.OPTIMAL
            # a valid lower bound, tight up to the CP-SAT integer scaling of float costs (1e-6)
            assert opt - 1e-5 * max(1.0, opt) <= r.bound <= opt + 1e-9


def test_held_karp_vs_cpsat_on_medium_random():
    rng = np.random.default_rng(3)
    for _ in range(3):
        m, per = 9, 3
        n = m * per
        cost = np.round(rng.uniform(0, 100, (n, n)))
        clusters = [list(range(k * per, (k + 1) * per)) for k in range(m)]
        p = GTSPProblem(cost, clusters, [(1, 4), (4, 7)], start_cluster=0, closed=False)
        a = solve_gtsp(p, method="held_karp")
        b = solve_gtsp(p, method="cpsat", time_limit=10)
        assert a.status == b.status == Status.OPTIMAL
        assert a.objective == pytest.approx(b.objective)


def test_station_sized_instance_is_fast_and_valid():
    """The pipeline's case: 20 clusters x 5 configurations, home cluster, open path."""
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, (101, 6))
    cost = np.abs(pts[:, None, :] - pts[None, :, :]).max(axis=2)      # PTP-like max-joint times
    clusters = [[0]] + [list(range(1 + 5 * k, 6 + 5 * k)) for k in range(20)]
    p = GTSPProblem(cost, clusters, [(3, 5), (5, 9)], start_cluster=0, closed=False)
    r = solve_gtsp(p, time_limit=5.0)
    assert r.seconds < 1.0
    assert check_tour(p, r.solution["tour"]) == []
    assert r.solution["tour"][0] == 0


def test_seed_determinism_with_iteration_limit():
    from robocell.sequencing.lns import lns
    rng = np.random.default_rng(5)
    cost = rng.uniform(0, 10, (60, 60))
    p = GTSPProblem(cost, [list(range(k, k + 3)) for k in range(0, 60, 3)])
    a = lns(p, time_limit=30, seed=4, max_iterations=300, max_stall=0)
    b = lns(p, time_limit=30, seed=4, max_iterations=300, max_stall=0)
    assert a[0] == b[0] and a[1] == b[1]


def test_tsp_and_sop_wrappers():
    rng = np.random.default_rng(2)
    cost = rng.uniform(0, 10, (7, 7))
    r = solve_tsp(cost)
    assert r.problem == "atsp" and r.status == Status.OPTIMAL
    assert r.objective == pytest.approx(brute_force(cost, [[i] for i in range(7)], [], 0, True))
    r = solve_sop(cost, [(3, 1), (5, 2)], start=0, end=6)
    precs = [(3, 1), (5, 2)] + [(v, 6) for v in range(6)]
    assert r.objective == pytest.approx(brute_force(cost, [[i] for i in range(7)], precs, 0, False))
    t = r.solution["tour"]
    assert t[0] == 0 and t[-1] == 6 and t.index(3) < t.index(1)


def test_infeasible_and_bad_input():
    cost = np.ones((3, 3))
    r = solve_gtsp(GTSPProblem(cost, [[0], [1], [2]], [(1, 0)], start_cluster=0, closed=False))
    assert r.status == Status.INFEASIBLE
    with pytest.raises(StationError, match="cycle"):
        solve_gtsp(GTSPProblem(cost, [[0], [1], [2]], [(1, 2), (2, 1)], closed=False))
    with pytest.raises(StationError, match="partition"):
        GTSPProblem(cost, [[0, 1], [1, 2]])
    with pytest.raises(StationError, match="start_cluster"):
        GTSPProblem(cost, [[0], [1], [2]], [(1, 2)])
    with pytest.raises(ValueError, match="choose one of"):
        solve_gtsp(GTSPProblem(cost, [[0], [1], [2]]), method="nope")

def test_auto_on_many_clusters_uses_heuristic():
    """Regression: the Held-Karp size estimate must not overflow for large instances."""
    rng = np.random.default_rng(11)
    pts = rng.uniform(0, 100, (120, 2))
    cost = np.rint(np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)))
    r = solve_tsp(cost, time_limit=2.0)
    assert r.method == "ils" and r.status == Status.FEASIBLE      # symmetric TSP: ils
    assert sorted(r.solution["tour"]) == list(range(120))


def _clustered(rng, m, sym, integral):
    sizes = rng.integers(1, 5, size=m)
    n = int(sizes.sum())
    clusters = random_clusters(rng, sizes)
    if sym:
        pts = rng.uniform(0, 100, (n, 2))
        cost = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    else:
        cost = rng.uniform(0, 100, (n, n))
    if integral:
        cost = np.round(cost)
    return GTSPProblem(cost, clusters)


def test_milp_cuts_valid_and_exact_vs_held_karp():
    """The MILP on its own (no heuristic hint): the root LP bound with the cluster-pair subtour
    cuts never exceeds the Held-Karp optimum, and the MILP proves the same optimum."""
    from robocell.sequencing.held_karp import held_karp
    from robocell.sequencing.milp import gtsp_milp
    rng = np.random.default_rng(11)
    ncuts = 0
    for trial in range(12):
        p = _clustered(rng, int(rng.integers(6, 10)), sym=trial % 2 == 0, integral=trial % 3 != 0)
        _, opt = held_karp(p)
        _, _, lp, _, st = gtsp_milp(p, time_limit=10, lp_only=True)
        ncuts += st["cuts"]
        assert lp <= opt + 1e-6 * max(1.0, opt)
        tour, obj, bound, proven, _ = gtsp_milp(p, time_limit=10)
        assert proven
        assert check_tour(p, tour) == []
        assert obj == pytest.approx(opt, abs=1e-6)
        assert bound == pytest.approx(opt, abs=1e-6)
    assert ncuts > 0



def test_held_karp_bounded_matches_held_karp():
    """The pruned per-start-node Held-Karp (relaxation completion bounds) gives the plain DP's
    optimum, with and without an incumbent tour, symmetric and asymmetric, integral or not."""
    from robocell.sequencing.held_karp import held_karp, held_karp_bounded
    from robocell.sequencing.lns import lns
    rng = np.random.default_rng(5)
    for trial in range(16):
        m = int(rng.integers(3, 8))
        sizes = rng.integers(2, 6, size=m)
        clusters = random_clusters(rng, sizes)
        n = int(sizes.sum())
        if trial % 2 == 0:
            pts = rng.uniform(0, 100, (n, 2))
            cost = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        else:
            cost = rng.uniform(0, 100, (n, n))
        if trial % 3 == 0:
            cost = np.round(cost)
        p = GTSPProblem(cost, clusters)
        _, opt = held_karp(p)
        tour, obj, _ = held_karp_bounded(p)
        assert check_tour(p, tour) == []
        assert obj == pytest.approx(opt, abs=1e-6)
        assert recompute(cost, tour, True) == pytest.approx(opt, abs=1e-6)
        hint, _, _ = lns(p, time_limit=1.0, max_iterations=3, seed=trial)
        tour, obj, _ = held_karp_bounded(p, hint)
        assert check_tour(p, tour) == []
        assert obj == pytest.approx(opt, abs=1e-6)
    r = solve_gtsp(GTSPProblem(cost, clusters), method="milp", time_limit=5)
    assert r.status == Status.OPTIMAL and r.objective == pytest.approx(opt, abs=1e-6)


def test_milp_sparse_pricing_exact():
    """The sparse MILP (1 candidate edge per node and per cluster pair plus the hint tour, the rest
    priced with the LP duals, then reduced-cost fixing against the hint) gives a bound <= the
    Held-Karp optimum, the same root LP bound as the full model, and proves the same optimum."""
    from robocell.sequencing import milp
    from robocell.sequencing.params import GTSPMilpParams
    from robocell.sequencing.held_karp import held_karp
    from robocell.sequencing.lns import lns
    prm = GTSPMilpParams(sparse_k=1, sparse_per_pair=1)
    rng = np.random.default_rng(3)
    npriced = 0
    for trial in range(8):
        p = _clustered(rng, int(rng.integers(6, 10)), sym=True, integral=trial % 2 == 0)
        _, opt = held_karp(p)
        hint, hobj, _ = lns(p, time_limit=1.0, max_iterations=2, seed=trial)
        _, _, lp, _, st = milp.gtsp_milp(p, time_limit=10, params=prm, lp_only=True,
                                         sparse=True, hint_tour=hint)
        _, _, lpd, _, _ = milp.gtsp_milp(p, time_limit=10, params=prm, lp_only=True,
                                         sparse=False)
        npriced += st["priced"]
        assert lp <= opt + 1e-6 * max(1.0, opt)
        assert lp == pytest.approx(lpd, rel=1e-6)
        tour, obj, bound, proven, _ = milp.gtsp_milp(p, time_limit=10, params=prm, sparse=True,
                                                     hint_objective=hobj, hint_tour=hint)
        assert bound <= opt + 1e-6 * max(1.0, opt)
        if tour is None:            # root bound reached the hint: the hint is optimal
            assert hobj == pytest.approx(opt, abs=1e-6)
            continue
        assert proven and check_tour(p, tour) == []
        assert obj == pytest.approx(opt, abs=1e-6)
    assert npriced > 0


def test_blossom_separation_prism_and_validity():
    """The odd-component blossom heuristic finds the classic violated 2-matching inequality
    (two triangles at 1/2 joined by three edges at 1), and on random clustered instances every
    root LP with blossoms stays <= the Held-Karp optimum."""
    from robocell.sequencing.held_karp import held_karp
    from robocell.sequencing.milp import _blossom_cuts, gtsp_milp
    iu = np.array([0, 1, 0, 3, 4, 3, 0, 1, 2])
    ju = np.array([1, 2, 2, 4, 5, 5, 3, 4, 5])
    xs = np.array([.5, .5, .5, .5, .5, .5, 1, 1, 1])
    cuts = _blossom_cuts(iu, ju, xs, 6)
    assert len(cuts) == 2 and {frozenset({0, 1, 2}), frozenset({3, 4, 5})} == {H for H, _ in cuts}
    assert all(T == frozenset({6, 7, 8}) for _, T in cuts)
    rng = np.random.default_rng(21)
    nb = 0
    for trial in range(10):
        m = int(rng.integers(10, 14))
        sizes = rng.integers(1, 3, size=m)
        n = int(sizes.sum())
        pts = rng.uniform(0, 100, (n, 2))
        cost = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        if trial % 2 == 0:
            cost = np.round(cost)
        p = GTSPProblem(cost, random_clusters(rng, sizes))
        _, opt = held_karp(p)
        _, _, lp, _, st = gtsp_milp(p, time_limit=10, lp_only=True)
        nb += st["blossoms"]
        assert lp <= opt + 1e-6 * max(1.0, opt)
        tour, obj, bound, proven, _ = gtsp_milp(p, time_limit=10)
        assert proven and obj == pytest.approx(opt, abs=1e-6)
    assert nb > 0


@pytest.mark.parametrize("sym", [True, False])
def test_milp_with_flow_exact(sym):
    """The single-commodity flow added to the MILP (from the start, flow_from_start) keeps the proven optimum equal to Held-Karp, with and without a hint."""
    from robocell.sequencing import milp
    from robocell.sequencing.params import GTSPMilpParams
    from robocell.sequencing.held_karp import held_karp
    from robocell.sequencing.lns import lns
    prm = GTSPMilpParams(flow_from_start=True)
    rng = np.random.default_rng(9)
    for trial in range(6):
        p = _clustered(rng, int(rng.integers(6, 10)), sym=sym, integral=trial % 2 == 0)
        _, opt = held_karp(p)
        hint, hobj, _ = lns(p, time_limit=1.0, max_iterations=2, seed=trial)
        for kw in ({}, {"hint_objective": hobj + 1e-3, "hint_tour": hint}):
            tour, obj, bound, proven, _ = milp.gtsp_milp(p, time_limit=10, params=prm, **kw)
            assert bound <= opt + 1e-6 * max(1.0, opt)
            if tour is None:
                continue
            assert proven and check_tour(p, tour) == []
            assert obj == pytest.approx(opt, abs=1e-6)


def _all_tours(p):
    """Every closed tour of a small GTSP as (node list), first cluster fixed (rotation)."""
    import itertools
    m = p.num_clusters
    for perm in itertools.permutations(range(1, m)):
        order = (0,) + perm
        for nodes in itertools.product(*[p.clusters[c] for c in order]):
            yield list(nodes)


def test_pair_rows_and_lazy_vk_rows_valid_on_every_tour():
    """The compiled cluster-pair cut rows (_pair_rows) equal the one-by-one rows (_add_pair_cut)
    and hold on every tour of small instances; the lazy x(v : K) <= y_v separation finds nothing
    on any tour and finds a violated row on a point that uses two edges from v into K."""
    from robocell.sequencing.milp import _add_pair_cut, _add_pair_cuts, _RowBuffer, _vk_cuts
    rng = np.random.default_rng(3)
    for trial in range(6):
        p = _clustered(rng, int(rng.integers(4, 6)), sym=True, integral=True)
        n, m = p.num_nodes, p.num_clusters
        cl = p.node_cluster()
        iu, ju = np.triu_indices(n, 1)
        keep = cl[iu] != cl[ju]
        iu, ju = iu[keep], ju[keep]
        ne = len(iu)
        xcol, yoff = np.arange(ne), ne
        keys = []
        for _ in range(30):
            S = frozenset(np.flatnonzero(rng.random(n) < 0.5).tolist())
            ka, kb = rng.choice(m, 2, replace=False)
            if S:
                keys.append((S, int(ka), int(kb)))
        one, bulk = _RowBuffer(), _RowBuffer()
        for S, ka, kb in keys:
            _add_pair_cut(one, p, S, ka, kb, iu, ju, True, n, yoff, -np.inf, xcol)
        _add_pair_cuts(bulk, p, keys, iu, ju, n, yoff, xcol)
        rows = []
        for b in (one, bulk):
            st = b.starts + [b.nnz]
            idx, val = np.concatenate(b.idx), np.concatenate(b.val)
            rows.append([dict(zip(idx[st[i]:st[i + 1]].tolist(), val[st[i]:st[i + 1]].tolist()))
                         for i in range(len(keys))])
            assert b.up == [1.0] * len(keys)
        assert rows[0] == rows[1]
        pos = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(iu, ju))}
        ntours = 0
        for t in _all_tours(p):
            col = np.zeros(ne + n)
            for a, b in zip(t, t[1:] + t[:1]):
                col[pos[(min(a, b), max(a, b))]] += 1.0
            col[yoff + np.array(t)] = 1.0
            for r in rows[1]:
                assert sum(col[j] * v for j, v in r.items()) <= 1.0 + 1e-9
            if m >= 3:
                assert _vk_cuts(iu, ju, col[:ne], col[yoff:], cl, n, m) == []
            ntours += 1
        assert ntours > 0
    # a node with both edges into one cluster (y_v = 1) violates x(v : K) <= y_v
    cost = np.ones((5, 5))
    p = GTSPProblem(cost, [[0], [1, 2], [3], [4]])
    iu, ju = np.array([0, 0, 1, 3]), np.array([1, 2, 3, 4])
    xs, ys = np.array([1.0, 1.0, 0.0, 0.0]), np.array([1.0, 0.5, 0.5, 0.0, 0.0])
    assert (0, 1) in _vk_cuts(iu, ju, xs, ys, p.node_cluster(), 5, 4)


@pytest.mark.parametrize("lazy", [True, False])
def test_milp_root_fixing_with_hint_exact(lazy):
    """With a heuristic tour as hint (optimal or worse), reduced-cost fixing inside the root loop
    (and the lazy x(v : K) <= y_v rows, or all of them from the start) keeps the proof exact: the
    MILP proves the Held-Karp optimum, or the root bound reaches an optimal hint."""
    from robocell.sequencing import milp
    from robocell.sequencing.params import GTSPMilpParams
    from robocell.sequencing.held_karp import held_karp
    from robocell.sequencing.lns import lns
    prm = GTSPMilpParams(vk_lazy=lazy, root_fixing=True, root_fix_min_drop=1, root_fix_from=1)
    rng = np.random.default_rng(21)
    nfixed = 0
    for trial in range(10):
        p = _clustered(rng, int(rng.integers(7, 11)), sym=trial % 3 != 2, integral=trial % 2 == 0)
        topt, opt = held_karp(p)
        if trial % 2 == 0:
            hint = [int(v) for v in topt]
        else:
            hint, _, _ = lns(p, time_limit=1.0, max_iterations=1, seed=trial)
            hint = [int(v) for v in hint]
            # a worse hint: swap two clusters' positions
            hint[1], hint[2] = hint[2], hint[1]
        hobj = p.tour_cost(hint)
        _, _, lp, _, st = milp.gtsp_milp(p, time_limit=10, params=prm, lp_only=True,
                                         hint_objective=hobj, hint_tour=hint)
        assert lp <= opt + 1e-6 * max(1.0, opt)
        tour, obj, bound, proven, st = milp.gtsp_milp(p, time_limit=10, params=prm,
                                                      hint_objective=hobj, hint_tour=hint)
        nfixed += st["root_fixed"]
        if tour is None:           # the root bound reached the hint
            assert bound >= hobj - 1e-6 and hobj == pytest.approx(opt, abs=1e-6)
        else:
            assert proven and check_tour(p, tour) == []
            assert obj == pytest.approx(opt, abs=1e-6)
            assert bound == pytest.approx(opt, abs=1e-6)
    assert nfixed > 0


def test_milp_zero_dual_drop_and_early_fixing_exact():
    """Dropping tight cut rows with a zero dual (drop_zero_dual, a re-separated cut stays) and
    root fixing from an early round keep the method exact: the root bound stays <= the Held-Karp
    optimum and the MILP proves it, with and without a hint, symmetric and asymmetric."""
    from robocell.sequencing import milp
    from robocell.sequencing.params import GTSPMilpParams
    from robocell.sequencing.held_karp import held_karp
    prm = GTSPMilpParams(drop_zero_dual=True, drop_min_cuts=0, root_fix_early=1,
                         root_fix_early_nnz=0, root_fix_min_drop=1)
    rng = np.random.default_rng(5)
    dropped = 0
    for trial in range(12):
        p = _clustered(rng, int(rng.integers(8, 12)), sym=trial % 3 != 2, integral=trial % 2 == 0)
        topt, opt = held_karp(p)
        kw = {}
        if trial % 2 == 0:
            kw = {"hint_objective": opt, "hint_tour": [int(v) for v in topt]}
        _, _, lp, _, st = milp.gtsp_milp(p, time_limit=10, params=prm, lp_only=True, **kw)
        assert lp <= opt + 1e-6 * max(1.0, opt)
        dropped += st["zero_dropped"]
        tour, obj, bound, proven, st = milp.gtsp_milp(p, time_limit=10, params=prm, **kw)
        if tour is None:           # the root bound reached the (optimal) hint
            assert kw and bound >= opt - 1e-6
        else:
            assert proven and check_tour(p, tour) == []
            assert obj == pytest.approx(opt, abs=1e-6)
            assert bound == pytest.approx(opt, abs=1e-6)
    assert dropped > 0
