"""TSP iterated local search (sequencing/ils.py): tours checked and costed independently, vs
Held-Karp on small random instances, determinism, the move bookkeeping, auto's choice, and a
TSPLIB file through the CLI with the tour costed from the raw coordinates."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robocell.sequencing import GTSPProblem, check_tour, solve_gtsp, solve_tsp
from robocell.sequencing import ils as I
from robocell.sequencing.held_karp import held_karp

DATA = Path(os.environ.get("ROBOCELL_DATA", Path(__file__).parents[2] / "../shared/data"))


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """Compile the kernels first (numba, ~10 s on a fresh machine, then cached on disk)."""
    I.compile_kernels()


def recompute(cost, tour):
    return sum(cost[tour[k], tour[(k + 1) % len(tour)]] for k in range(len(tour)))


def euclid(rng, n):
    xy = rng.uniform(0, 100, (n, 2))
    return np.floor(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + 0.5)


def random_symmetric(rng, n):
    a = np.round(rng.uniform(1, 50, (n, n)))
    a = np.triu(a, 1)
    return a + a.T


def test_ils_equals_held_karp_on_small_random_instances():
    rng = np.random.default_rng(5)
    for trial in range(24):
        n = int(rng.integers(4, 12))
        cost = euclid(rng, n) if trial % 2 else random_symmetric(rng, n)
        start = None if trial % 3 else int(rng.integers(n))
        p = GTSPProblem(cost, [[v] for v in range(n)], start_cluster=start)
        tour, obj, stats = I.ils(p, time_limit=30, seed=trial, max_iterations=300)
        assert check_tour(p, tour) == []
        assert obj == pytest.approx(recompute(cost, tour))
        _, opt = held_karp(p)
        assert obj == pytest.approx(opt), (trial, n)
        assert stats["iterations"] <= 300


def test_ils_on_permuted_singleton_clusters_and_tiny_instances():
    rng = np.random.default_rng(2)
    cost = euclid(rng, 9)
    perm = [int(v) for v in rng.permutation(9)]        # cluster k = node perm[k]
    p = GTSPProblem(cost, [[v] for v in perm], start_cluster=3)
    tour, obj, _ = I.ils(p, time_limit=30, seed=1, max_iterations=200)
    assert check_tour(p, tour) == [] and tour[0] == perm[3]
    assert obj == pytest.approx(held_karp(p)[1])
    for n in (1, 2, 3):
        q = GTSPProblem(cost[:n, :n], [[v] for v in range(n)], start_cluster=n - 1)
        tour, obj, _ = I.ils(q, time_limit=1, seed=0)
        assert check_tour(q, tour) == [] and obj == pytest.approx(recompute(cost[:n, :n], tour))


def test_ils_deterministic_for_a_seed_and_stops_at_target():
    rng = np.random.default_rng(9)
    p = GTSPProblem(euclid(rng, 120), [[v] for v in range(120)])
    a = I.ils(p, time_limit=60, seed=4, max_iterations=1500)
    b = I.ils(p, time_limit=60, seed=4, max_iterations=1500)
    assert a[0] == b[0] and a[1] == b[1] and a[2]["iterations"] == 1500
    c = I.ils(p, time_limit=60, seed=4, target=a[1] + 50)
    assert c[1] <= a[1] + 50 and c[2]["iterations"] <= 1500 and not c[2]["time_limit_hit"]


def test_local_search_gain_matches_the_tour_change():
    rng = np.random.default_rng(1)
    breadth = np.asarray(I.ILSParams().lk_breadth, dtype=np.int64)
    for trial in range(40):
        n = int(rng.integers(5, 90))
        C = euclid(rng, n) if trial % 2 else random_symmetric(rng, n)
        nbr = I.neighbours(C, I.ILSParams().k_neighbours)
        t = rng.permutation(n).astype(np.int64)
        pos = np.empty(n, dtype=np.int64)
        pos[t] = np.arange(n)
        c0 = recompute(C, t)
        g = I._full_ls(t, pos, C, nbr, breadth)
        assert sorted(t) == list(range(n)) and np.all(pos[t] == np.arange(n))
        assert c0 + g == pytest.approx(recompute(C, t)) and g <= 0


def test_solve_auto_picks_ils_for_symmetric_tsp_only():
    rng = np.random.default_rng(3)
    cost = euclid(rng, 40)
    r = solve_tsp(cost, time_limit=0.5)
    # auto with an iteration budget (deterministic) and explicit ils agree
    r1 = solve_gtsp(GTSPProblem(cost, [[v] for v in range(40)]), iterations=500)
    r2 = solve_gtsp(GTSPProblem(cost, [[v] for v in range(40)]), method="ils", iterations=500)
    assert r1.method == r2.method == "ils" and r1.solution == r2.solution
    assert r.method == "ils" and r.status.value == "feasible" and r.bound is None
    assert r.objective == pytest.approx(recompute(cost, r.solution["tour"]))
    asym = cost + np.triu(np.ones((40, 40)), 1)
    ra = solve_gtsp(GTSPProblem(asym, [[v] for v in range(40)]), method="ils", iterations=50)
    assert ra.method == "lns" and check_tour(GTSPProblem(asym, [[v] for v in range(40)]),
                                              ra.solution["tour"]) == []
    pc = GTSPProblem(cost, [[v] for v in range(40)], precedences=[(1, 2)], start_cluster=0)
    assert solve_gtsp(pc, iterations=50).method == "sop"


def _raw_euc2d(path):
    """Coordinates of a TSPLIB EUC_2D file parsed here (independently of robocell's reader)."""
    lines = path.read_text().splitlines()
    k = next(i for i, s in enumerate(lines) if s.strip().startswith("NODE_COORD_SECTION"))
    xy = []
    for s in lines[k + 1:]:
        if s.strip() in ("EOF", ""):
            break
        xy.append([float(x) for x in s.split()[1:3]])
    return np.asarray(xy)


@pytest.mark.skipif(not (DATA / "tsplib/tsp/berlin52.tsp").is_file(),
                    reason="benchmark data not found")
def test_cli_ils_reaches_berlin52_optimum():
    f = DATA / "tsplib/tsp/berlin52.tsp"
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "tsp", str(f),
                          "--method", "ils", "--iterations", "3000", "--time-limit", "20",
                          "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    xy = _raw_euc2d(f)
    tour = [v - 1 for v in res["solution"]["tour"]]
    assert sorted(tour) == list(range(len(xy)))
    d = sum(np.floor(np.hypot(*(xy[tour[k]] - xy[tour[(k + 1) % len(tour)]])) + 0.5)
            for k in range(len(tour)))
    assert d == res["objective"] == 7542          # the TSPLIB optimum
    assert res["method"] == "ils" and res["status"] == "feasible"


def test_batch_kernel_independent_of_the_batch_sizes():
    """The driver's batch sizes follow the clock; the result of an iteration budget must not."""
    rng = np.random.default_rng(4)
    n = 80
    C = euclid(rng, n)
    nbr = I.neighbours(C, I.ILSParams().k_neighbours)
    breadth = np.asarray(I.ILSParams().lk_breadth, dtype=np.int64)
    out = []
    for sizes in ([600], [1, 99, 200, 300], [50] * 12):
        rs = I._seed_state(7)
        t = I._nearest_neighbour(C, 0)
        pos = np.empty(n, dtype=np.int64)
        pos[t] = np.arange(n)
        I._full_ls(t, pos, C, nbr, breadth)
        c = recompute(C, t)
        best = t.copy()
        state = np.array([c, c, 0.0, 0.0, c, 0.0])
        for nb in sizes:
            I._ils_batch(C, nbr, t, pos, best, state, nb, rs, 20, -np.inf, 100, 0.5, breadth)
        assert state[2] == 600 and state[1] == pytest.approx(recompute(C, best))
        out.append((best.tolist(), t.tolist(), state.tolist()))
    assert out[0] == out[1] == out[2]
