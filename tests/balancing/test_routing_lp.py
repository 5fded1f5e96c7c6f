"""The LP routing bound (robocell.balancing.routing_lp): never above the exact min-max routing
optimum (Paper E branch and bound), equal to an independently built LP without cuts, the same
with and without column generation, and its Lagrangian value equals the LP optimum at the end
(the reduced costs are computed with the right signs)."""
import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.sparse import lil_matrix

from robocell.balancing import solve_routing
from robocell.balancing.routing import RoutingProblem, random_station_routing
from robocell.balancing.routing_lp import additive_rcmax_bound, routing_lp, routing_lp_bound
from robocell.pipeline.balance import routing_lower_bound


def _instances():
    for seed in range(8):
        yield random_station_routing(2 + seed % 3, 6 + seed % 2, seed=seed, alt_max=3,
                                     closed=seed % 4 != 3)


@pytest.mark.parametrize("p", list(_instances()), ids=lambda p: p.name)
def test_bound_below_exact_optimum(p):
    exact = solve_routing(p, method="bnb", time_limit=60, seed=0)
    assert exact.status.value == "optimal"
    stats = {}
    lb = routing_lp_bound(p, time_limit=30, stats=stats)
    assert lb <= exact.objective + 1e-9
    assert lb == pytest.approx(stats["lp_value"], abs=1e-6)   # converged: L(pi) = LP optimum
    assert not stats["time_limit_hit"]
    no_cuts = routing_lp_bound(p, cuts=False)
    assert lb >= no_cuts - 1e-9
    if p.closed:           # not trivially weak
        assert lb > 0.6 * exact.objective


def test_subtour_cuts_and_pricing_raise_the_bound_over_rcmax_on_a_station_like_instance():
    p = random_station_routing(3, 14, seed=3, alt_max=3)
    lb = routing_lp_bound(p)
    rc, _ = routing_lower_bound(p, time_limit=10)
    assert lb > rc


@pytest.mark.parametrize("seed", range(3))
def test_column_generation_equals_all_arcs(seed):
    p = random_station_routing(3, 9, seed=seed, alt_max=3)
    priced = routing_lp_bound(p, init_arcs=1)
    full = routing_lp_bound(p, init_arcs=10_000)
    assert priced == pytest.approx(full, abs=1e-6)


def _assignment_lp(p: RoutingProblem) -> float:
    """The model without subtour cuts, built independently, solved by scipy's linprog."""
    n, R = p.num_tasks, p.num_robots
    cols = {"C": 0}

    def col(key):
        if key not in cols:
            cols[key] = len(cols)
        return cols[key]

    rows = []            # (coeffs dict, lo, hi)
    for t in range(n):
        rows.append(({col(("y", t, r)): 1.0 for r in range(R) if p.alternatives[t][r]}, 1, 1))
    for r in range(R):
        c = np.asarray(p.cost[r])
        verts = [("h", p.start_node[r])] + [(t, v) for t in range(n) for v in p.alternatives[t][r]]
        load = {col("C"): -1.0}
        flow_in = {k: {} for k in range(len(verts))}
        flow_out = {k: {} for k in range(len(verts))}
        for a, (ta, va) in enumerate(verts):
            for b, (tb, vb) in enumerate(verts):
                if a == b or ta == tb:
                    continue
                j = col(("x", r, a, b))
                flow_out[a][j] = 1.0
                flow_in[b][j] = 1.0
                load[j] = 0.0 if (b == 0 and not p.closed) else float(c[va, vb])
        for a, (ta, _) in enumerate(verts):
            z = col(("w", r)) if a == 0 else col(("z", r, a))
            rows.append(({**flow_in[a], z: -1.0}, 0, 0))
            rows.append(({**flow_out[a], z: -1.0}, 0, 0))
        for t in range(n):
            if p.alternatives[t][r]:
                ks = [a for a, (ta, _) in enumerate(verts) if ta == t]
                rows.append(({**{col(("z", r, a)): 1.0 for a in ks}, col(("y", t, r)): -1.0}, 0, 0))
                rows.append(({col(("y", t, r)): 1.0, col(("w", r)): -1.0}, -np.inf, 0))
                load[col(("y", t, r))] = float(p.process_time[t, r])
        rows.append((load, -np.inf, 0))
    N = len(cols)
    A_eq, b_eq, A_ub, b_ub = [], [], [], []
    for coeffs, lo, hi in rows:
        (A_eq if lo == hi else A_ub).append(coeffs)
        (b_eq if lo == hi else b_ub).append(hi)

    def mat(rs):
        M = lil_matrix((len(rs), N))
        for i, coeffs in enumerate(rs):
            for j, v in coeffs.items():
                M[i, j] = v
        return M.tocsr()

    cost = np.zeros(N)
    cost[0] = 1.0
    bounds = [(0, None)] + [(0, 1)] * (N - 1)
    res = linprog(cost, A_ub=mat(A_ub), b_ub=b_ub, A_eq=mat(A_eq), b_eq=b_eq, bounds=bounds,
                  method="highs")
    assert res.status == 0
    return float(res.fun)


@pytest.mark.parametrize("seed", range(4))
def test_without_cuts_equals_an_independent_lp(seed):
    p = random_station_routing(2 + seed % 2, 5, seed=seed, alt_max=2, closed=seed != 2)
    assert routing_lp_bound(p, cuts=False) == pytest.approx(_assignment_lp(p), abs=1e-6)


def test_bound_valid_when_a_robot_stays_idle():
    C0 = np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]], float)
    C1 = np.array([[0, 50, 50], [50, 0, 1], [50, 1, 0]], float)
    p = RoutingProblem(["A", "B"], [0, 0], [C0, C1], [[[1], [1]], [[2], [2]]],
                       np.array([[1.0, 1.0], [1.0, 1.0]]), [], True, ["t0", "t1"], "idle")
    exact = solve_routing(p, method="bnb", time_limit=10)
    assert exact.objective == pytest.approx(5.0)
    assert routing_lp_bound(p) <= exact.objective + 1e-9


def _route_time(p, r, tasks):
    """Brute force: the shortest route of robot r through `tasks` (one node each), any order."""
    import itertools
    c = np.asarray(p.cost[r])
    s = p.start_node[r]
    best = np.inf
    for order in itertools.permutations(tasks):
        for nodes in itertools.product(*[p.alternatives[t][r] for t in order]):
            walk = [s, *nodes] + ([s] if p.closed else [])
            best = min(best, sum(c[a, b] for a, b in zip(walk[:-1], walk[1:])))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_additive_route_bounds_hold_for_every_task_set(seed):
    """route(S) >= K_r + sum alpha_r[t] for random task sets S of every robot (brute force)."""
    p = random_station_routing(2 + seed % 2, 7, seed=seed, alt_max=2, closed=seed != 3)
    lp = routing_lp(p)
    rng = np.random.default_rng(seed)
    checked = 0
    for r, fn in enumerate(lp.additive):
        if fn is None:
            continue
        alpha, K = fn
        mine = sorted(alpha)
        for _ in range(12):
            k = int(rng.integers(1, min(4, len(mine)) + 1))
            S = list(rng.choice(mine, size=k, replace=False))
            assert K + sum(alpha[t] for t in S) <= _route_time(p, r, S) + 1e-9
            checked += 1
    assert checked >= 12


@pytest.mark.parametrize("p", list(_instances()), ids=lambda p: p.name)
def test_additive_rcmax_bound_below_exact_optimum(p):
    exact = solve_routing(p, method="bnb", time_limit=60, seed=0)
    lp = routing_lp(p)
    bound, res = additive_rcmax_bound(p, lp, time_limit=20)
    assert res.status.value == "optimal"
    assert bound <= exact.objective + 1e-9
