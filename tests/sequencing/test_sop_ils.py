"""SOP iterated local search (sequencing/sop.py): vs brute force and Held-Karp on small random
instances, determinism, and a SOP file solved through the CLI with the tour checked against the raw
file (precedences and objective parsed here, independently of the reader)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robocell.result import Status
from robocell.sequencing import GTSPProblem, check_tour, solve_gtsp
from robocell.sequencing.held_karp import held_karp
from robocell.sequencing.sop import sop_ils

from _seq_helpers import brute_force

DATA = Path(os.environ.get("ROBOCELL_DATA", Path(__file__).parents[2] / "../shared/data"))


def random_sop(rng, n):
    cost = np.round(rng.uniform(0, 20, (n, n)))
    cost[rng.random((n, n)) < 0.2] = 0.0            # many zero-cost arcs, as in SOPLIB
    order = rng.permutation(n)
    start = None if rng.random() < 0.3 else int(order[0])
    closed = start is not None and rng.random() < 0.3
    precs = set()
    for _ in range(int(rng.integers(0, n))):
        i, j = sorted(rng.choice(np.arange(1 if start is not None else 0, n), 2, replace=False))
        precs.add((int(order[i]), int(order[j])))
    return cost, sorted(precs), start, closed


def test_sop_ils_matches_brute_force_on_random_instances():
    rng = np.random.default_rng(12)
    for _ in range(30):
        n = int(rng.integers(3, 9))
        cost, precs, start, closed = random_sop(rng, n)
        p = GTSPProblem(cost, [[v] for v in range(n)], precs, start, closed)
        tour, obj, _ = sop_ils(p, time_limit=30, seed=3, max_iterations=400)
        assert check_tour(p, tour) == []
        pos = {v: i for i, v in enumerate(tour)}
        assert all(pos[a] < pos[b] for a, b in precs)
        c = sum(cost[tour[i], tour[i + 1]] for i in range(n - 1)) + (
            cost[tour[-1], tour[0]] if closed else 0.0)
        assert c == pytest.approx(obj)
        assert obj == pytest.approx(brute_force(cost, [[v] for v in range(len(cost))], precs, start, closed))


def test_sop_ils_vs_held_karp_medium():
    """14-node instances with precedences: the ILS reaches the Held-Karp optimum."""
    rng = np.random.default_rng(4)
    for _ in range(4):
        n = 14
        cost = np.round(rng.uniform(0, 100, (n, n)))
        order = [0] + list(rng.permutation(np.arange(1, n)))
        precs = set()
        for _ in range(10):
            i, j = sorted(rng.choice(np.arange(1, n), 2, replace=False))
            precs.add((int(order[i]), int(order[j])))
        p = GTSPProblem(cost, [[v] for v in range(n)], sorted(precs), 0, False)
        hk_tour, hk_obj = held_karp(p)
        tour, obj, _ = sop_ils(p, time_limit=30, seed=0, max_iterations=3000)
        assert check_tour(p, tour) == []
        assert obj == pytest.approx(hk_obj)


def test_sop_ils_deterministic_and_registered():
    rng = np.random.default_rng(9)
    n = 60
    cost = np.round(rng.uniform(0, 50, (n, n)))
    precs = sorted({(int(a), int(b)) for a, b in rng.integers(1, n, (40, 2)) if a < b})
    p = GTSPProblem(cost, [[v] for v in range(n)], precs, 0, False)
    a = sop_ils(p, time_limit=60, seed=5, max_iterations=500)
    b = sop_ils(p, time_limit=60, seed=5, max_iterations=500)
    assert a[0] == b[0] and a[1] == b[1]
    r = solve_gtsp(p, time_limit=0.5, seed=1)          # auto -> sop on this size
    assert r.method == "sop" and r.status == Status.FEASIBLE
    assert check_tour(p, r.solution["tour"]) == []
    # non-singleton clusters: the sop method falls back to lns
    q = GTSPProblem(cost, [[0], [1, 2]] + [[v] for v in range(3, n)], start_cluster=0,
                    closed=False)
    r = solve_gtsp(q, method="sop", time_limit=0.3)
    assert r.method == "lns" and check_tour(q, r.solution["tour"]) == []


def _raw_sop(path):
    """Matrix of a TSPLIB SOP file parsed here (independently of robocell's reader)."""
    txt = path.read_text().split("EDGE_WEIGHT_SECTION")[1]
    toks = [float(t) for t in txt.replace("EOF", " ").split()]
    n = int(toks[0])
    return np.asarray(toks[1:1 + n * n]).reshape(n, n)


@pytest.mark.skipif(not (DATA / "soplib").is_dir(), reason="benchmark data not found")
@pytest.mark.parametrize("name", ["ESC47.sop", "ft53.1.sop"])
def test_cli_sop_tour_checked_against_raw_file(name):
    f = DATA / "soplib/tsplib_sop" / name
    out = subprocess.run([sys.executable, "-m", "robocell.cli", "solve", "sop", str(f),
                          "--time-limit", "2", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    W = _raw_sop(f)
    n = len(W)
    tour = [v - 1 for v in res["solution"]["tour"]]
    assert sorted(tour) == list(range(n)) and tour[0] == 0 and tour[-1] == n - 1
    pos = {v: i for i, v in enumerate(tour)}
    for i in range(n):
        for j in range(n):
            if i != j and W[i, j] == -1:
                assert pos[j] < pos[i]                      # -1 at (i, j): j before i
    assert sum(W[tour[k], tour[k + 1]] for k in range(n - 1)) == res["objective"]
    assert res["method"] == "sop"
